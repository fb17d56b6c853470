"""The paper's three models: LILAC, LILA and language-conditioned imitation (pure PyTorch, no I/O)."""
