"""The orientation conventions used everywhere in lilac.

Orientation in the state: the end effector's rotation *relative to the neutral top-down grasp*
(the Panda's home orientation, fingers pointing down), ``R_rel = R_tcp @ R_NEUTRAL.T``, written as
three angles (roll, pitch, yaw) with ``R_rel = Rx(roll) @ Ry(pitch) @ Rz(yaw)`` (extrinsic rotations
about the base axes: yaw about z first, then pitch about y, then roll about x). The neutral pose is
(0, 0, 0). The convention's only gimbal lock, |pitch| = 90 deg, is the hand pointing horizontally
forward or backward, which the Panda cannot do at desk height (joint 6); the poses the tasks use
(yawing a top-down grasp by 90 deg, pitching 35 deg to the drawer knob, rolling 90 deg to the
book's spine and 115 deg to pour) all stay at least 30 deg away from it.

Rotation in an action: a rotation vector (droll, dpitch, dyaw) about the base x, y, z axes, applied
by left-multiplication, ``R_next = exp(d) @ R``. For the small per-tick rotations of a 10 Hz
controller this equals any Euler-angle difference to first order, and it has no convention at all.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

# Home TCP orientation of the Panda: fingers down, closing along the base y axis.
R_NEUTRAL = np.diag([1.0, -1.0, -1.0])


def relative_euler(rotation: np.ndarray) -> np.ndarray:
    """(roll, pitch, yaw) of a TCP rotation matrix, in the convention above."""
    yaw, pitch, roll = Rotation.from_matrix(rotation @ R_NEUTRAL.T).as_euler("zyx")
    return np.array([roll, pitch, yaw])


def from_relative_euler(angles) -> np.ndarray:
    """Inverse of ``relative_euler``: the TCP rotation matrix for (roll, pitch, yaw)."""
    roll, pitch, yaw = angles
    return Rotation.from_euler("zyx", [yaw, pitch, roll]).as_matrix() @ R_NEUTRAL


def exp_map(rotvec) -> np.ndarray:
    """Rotation matrix of a rotation vector (Rodrigues), without scipy's overhead on the hot path."""
    v = np.asarray(rotvec, dtype=float)
    angle = float(np.sqrt(v @ v))
    if angle < 1e-12:
        return np.eye(3)
    k = v / angle
    kx = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + np.sin(angle) * kx + (1.0 - np.cos(angle)) * (kx @ kx)


def log_map(rotation: np.ndarray) -> np.ndarray:
    """Rotation vector of a rotation matrix (inverse of ``exp_map``)."""
    cos = np.clip((np.trace(rotation) - 1.0) / 2.0, -1.0, 1.0)
    angle = float(np.arccos(cos))
    axis = np.array([rotation[2, 1] - rotation[1, 2], rotation[0, 2] - rotation[2, 0], rotation[1, 0] - rotation[0, 1]])
    if angle < 1e-6:
        return axis / 2.0
    if angle > np.pi - 1e-4:  # near a half turn the antisymmetric part vanishes: use the symmetric part
        sym = (rotation + np.eye(3)) / 2.0
        k = np.sqrt(np.clip(np.diag(sym), 0.0, None))
        i = int(np.argmax(k))
        k = sym[i] / k[i]
        k = k if k @ axis >= 0 else -k  # the antisymmetric part, tiny as it is, still gives the sign
        return angle * k / np.linalg.norm(k)
    return angle / (2.0 * np.sin(angle)) * axis


def rotvec_between(current: np.ndarray, target: np.ndarray) -> np.ndarray:
    """The base-frame rotation vector d with ``exp(d) @ current == target``."""
    return log_map(target @ current.T)


def apply_rotvec(rotvec, rotation: np.ndarray) -> np.ndarray:
    return exp_map(rotvec) @ rotation
