"""One configuration for the three models; stored in a run's config.json."""

from __future__ import annotations

from dataclasses import dataclass

MODEL_KINDS = ("lilac", "lila", "imitation")
OBJECTS_FROM = 14  # the state's object positions start here, xyz each (``lilac.world.sim.state_names``)


@dataclass(frozen=True)
class ModelConfig:
    kind: str = "lilac"  # lilac | lila | imitation
    state_dim: int = 56  # length of the state vector the model is given (the desk's without orientations: 56)
    language_dim: int = 384  # frozen sentence-embedding size (MiniLM-L6)
    hidden: int = 128  # m in the paper: width of every MLP
    action_dim: int = 6  # k: the end-effector delta (dx, dy, dz, droll, dpitch, dyaw)
    latent_dim: int = 2  # d: joystick axes (latent models only)
    history: int = 10  # imitation only: 1 s of states at 10 Hz
    heads: int = 4  # imitation only: attention heads of its 2-layer Transformer
    gripper_classes: int = 3  # imitation only: none / close / open
    # Latent models: stick axes that move the hand while a correction is in force. Its
    # demonstrations move in one direction, which constrains one column of the space and leaves
    # the other arbitrary; 1 keeps that one and holds the other still. None: every axis (the paper).
    correction_axes: int | None = None
    hand_relative: bool = False  # append each object's position relative to the hand to the state (the paper: no)
    # Object xyz triples after the TCP and gripper entries (what hand_relative reads); the entries
    # after them are orientation axes. None: every entry after the gripper is a position (older runs).
    positions: int | None = None

    def __post_init__(self):
        if self.kind not in MODEL_KINDS:
            raise ValueError(f"model kind must be one of {MODEL_KINDS}, got {self.kind!r}")
        if not 1 <= self.latent_dim <= self.action_dim:
            raise ValueError(f"latent_dim must be in 1..{self.action_dim}, got {self.latent_dim}")
        if self.correction_axes is not None and not 1 <= self.correction_axes <= self.latent_dim:
            raise ValueError(f"correction_axes must be in 1..{self.latent_dim} or None, got {self.correction_axes}")
        if self.positions is not None and not 0 <= 3 * self.positions <= self.state_dim - OBJECTS_FROM:
            raise ValueError(f"{self.positions} object positions do not fit a {self.state_dim}-d state")
