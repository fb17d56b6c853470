"""Language: a frozen sentence encoder, exemplar retrieval that can refuse, alpha gating, dialogue acts."""
