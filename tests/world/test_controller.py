"""The 10 Hz Cartesian controller and the safety envelope around it."""

import mujoco
import numpy as np
import pytest

from lilac.world.rotations import rotvec_between
from lilac.world.safety import UnsafeActionError


def _act(delta, gripper=0.0):
    return np.concatenate([np.asarray(delta, dtype=float), [gripper]])


def test_free_space_tracking_within_2mm_and_1deg(sim):
    sim.reset(0)
    rng = np.random.default_rng(0)
    errors, angles, start = [], [], sim.tcp_pose()[0]
    for _ in range(60):
        delta = np.concatenate([rng.normal(0, 0.006, 3), rng.normal(0, 0.012, 3)])
        sim.step(_act(delta))
        pos, rot = sim.tcp_pose()
        errors.append(np.linalg.norm(pos - sim.controller.target_pos))
        angles.append(np.degrees(np.linalg.norm(rotvec_between(rot, sim.controller.target_rot))))
    assert max(errors) < 0.002
    assert max(angles) < 1.0
    assert np.linalg.norm(pos - start) > 0.02  # it did go somewhere


def test_joint_speed_norm_stays_under_1_rad_per_s(sim):
    sim.reset(0)
    peaks = []
    for i in range(30):
        sign = 1 if (i // 10) % 2 == 0 else -1
        info = sim.step(_act([0.03 * sign, -0.03 * sign, 0.0, 0.0, 0.0, 0.1 * sign]))
        peaks.append(info["joint_speed"])
    assert max(peaks) <= 1.0
    assert max(peaks) > 0.5  # the commands were fast enough for the bound to matter


def test_per_tick_caps_are_reported(sim):
    sim.reset(0)
    info = sim.step(_act([0.5, 0.0, 0.0, 0.0, 0.0, 0.0]))
    assert info["safety"]["translation"]
    info = sim.step(_act([0.0, 0.0, 0.0, 0.0, 0.0, 1.0]))
    assert info["safety"]["rotation"]


def test_workspace_box_holds_whatever_is_asked(sim):
    sim.reset(0)
    high = sim.config.safety.workspace_high[2]
    clipped = False
    for _ in range(40):
        info = sim.step(_act([0.0, 0.0, 0.03, 0.0, 0.0, 0.0]))
        clipped |= info["safety"]["workspace"]
    assert clipped
    assert sim.tcp_pose()[0][2] <= high + 0.002


def test_joint_limits_keep_their_margin(sim):
    sim.reset(0)
    c = sim.controller
    for _ in range(80):  # keep twisting the wrist: joint 7 runs into its limit
        sim.step(_act([0, 0, 0, 0, 0, 0.1]))
    q = sim.data.qpos[c.qpos_adr]
    margin = sim.config.safety.joint_margin
    assert np.all(q >= c.joint_low + margin - 0.01) and np.all(q <= c.joint_high - margin + 0.01)


@pytest.mark.parametrize(
    "bad",
    [[np.nan, 0, 0, 0, 0, 0, 0], [0, 0, np.inf, 0, 0, 0, 0], [0, 0, 0, 0, 0, 0, -np.inf], [0.0] * 6, "left"],
)
def test_non_finite_or_malformed_actions_are_refused_and_the_robot_holds(sim, bad):
    sim.reset(0)
    sim.step(_act([0.01, 0, 0, 0, 0, 0]))
    before = sim.tcp_pose()[0]
    with pytest.raises(UnsafeActionError):
        sim.step(bad)
    assert np.linalg.norm(sim.tcp_pose()[0] - before) < 0.001


def test_pushing_into_the_table_does_not_wind_up(sim):
    sim.reset(0)
    for _ in range(15):  # over a free patch of table
        sim.step(_act(np.clip([0.52, -0.14, 0.10] - sim.tcp_pose()[0], -0.03, 0.03).tolist() + [0, 0, 0]))
    blocked = False
    for _ in range(40):
        info = sim.step(_act([0.0, 0.0, -0.03, 0.0, 0.0, 0.0]))
        blocked |= info["safety"]["blocked"]
        lag = np.linalg.norm(sim.controller.target_pos - sim.tcp_pose()[0])
        assert lag < 0.03
    assert blocked
    # Backing off moves the hand at once: no target buried in the table to climb out of.
    z = sim.tcp_pose()[0][2]
    for _ in range(3):
        sim.step(_act([0.0, 0.0, 0.02, 0.0, 0.0, 0.0]))
    assert sim.tcp_pose()[0][2] > z + 0.03


def test_a_tick_runs_all_its_substeps_even_when_mujoco_warns(sim):
    sim.reset(0)
    start, dt = sim.data.time, sim.model.opt.timestep
    # A NaN control makes MuJoCo warn (and zero the control) on every substep; its rollout stops at
    # the first warning, so the controller must step the rest itself. (DeskSim.step never lets a
    # NaN through; the controller is driven directly here.)
    sim.controller.execute(sim.model, sim.data, sim.controller.q_target + np.nan)
    assert sim.data.warning[mujoco.mjtWarning.mjWARN_BADCTRL].number > 0
    assert sim.data.time == pytest.approx(start + sim.config.controller.substeps * dt)
    sim.reset(0)
