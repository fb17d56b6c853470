"""The safety envelope for an arm commanded by end-effector velocity (a real Franka).

The desk's controller applies ``SafetyLimits`` while it plans joint targets; a real arm takes a
Cartesian velocity and does its own inverse kinematics, so the same limits are applied here, on
the measured state, before the velocity is sent:

1. cap the per-tick translation and rotation;
2. keep the next TCP position inside the workspace box (a hand outside it may only move back in);
3. predict the joint velocity with the robot's own Jacobian (damped pseudo-inverse) and scale the
   whole twist so no joint comes within ``joint_margin`` of its limit within one tick...
4. ...and so the joint-velocity norm stays under ``max_joint_speed`` (the paper's 1 rad/s bound,
   with a margin for tracking).

Scaling the whole twist keeps its direction: the hand slows down along the axis the person asked
for instead of drifting sideways.
"""

from __future__ import annotations

import numpy as np

from lilac.world.safety import ClipReport, SafetyLimits, cap_norm

DAMPING = 0.02  # of the pseudo-inverse near singular poses


def joint_velocity(jacobian: np.ndarray, twist: np.ndarray) -> np.ndarray:
    """qdot = J^T (J J^T + lambda^2 I)^-1 twist: the damped least-squares joint velocity of a twist."""
    jjt = jacobian @ jacobian.T + DAMPING**2 * np.eye(6)
    return jacobian.T @ np.linalg.solve(jjt, twist)


def enveloped_twist(
    delta: np.ndarray,
    position: np.ndarray,
    q: np.ndarray,
    jacobian: np.ndarray,
    joint_low: np.ndarray,
    joint_high: np.ndarray,
    limits: SafetyLimits,
    hz: float,
) -> tuple[np.ndarray, ClipReport]:
    """The twist (v, w) in the base frame (m/s, rad/s) to command for a 6-DoF per-tick delta."""
    report = ClipReport()
    dpos, report.translation = cap_norm(np.asarray(delta[:3], float), limits.max_translation)
    drot, report.rotation = cap_norm(np.asarray(delta[3:6], float), limits.max_rotation)
    # A hand already outside the box (a pose it did not foresee) may only move back in, not further out.
    low = np.minimum(limits.workspace_low, position)
    high = np.maximum(limits.workspace_high, position)
    wanted = position + dpos
    target = np.clip(wanted, low, high)
    report.workspace = bool(np.any(target != wanted))
    twist = np.concatenate([target - position, drot]) * hz
    if not np.any(twist):
        return twist, report
    qdot = joint_velocity(jacobian, twist)
    step = qdot / hz
    with np.errstate(divide="ignore", invalid="ignore"):
        room = np.where(step > 0, joint_high - limits.joint_margin - q, joint_low + limits.joint_margin - q) / step
    fits = float(np.clip(np.min(np.where(step != 0, room, np.inf)), 0.0, 1.0))  # share of the step that fits
    scale = 1.0
    if fits < 1.0:
        scale, report.joint_limits = fits, True
    speed = float(np.linalg.norm(qdot)) * scale
    if speed > limits.max_joint_speed:
        scale *= limits.max_joint_speed / speed
        report.joint_speed = True
    return twist * scale, report
