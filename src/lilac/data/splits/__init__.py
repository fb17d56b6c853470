"""The phrasing splits' tables (pure data): ``tune`` may be looked at while building, ``test`` never."""
