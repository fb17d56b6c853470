"""Running a trained policy: the language stack and the per-tick decision."""
