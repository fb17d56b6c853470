"""The velocity envelope of a real arm, with the Panda's own Jacobian (from the desk model)."""

import numpy as np
import pytest

from lilac.robot.envelope import enveloped_twist, joint_velocity
from lilac.world.controller import HOME_QPOS
from lilac.world.safety import SafetyLimits

HZ = 10.0


@pytest.fixture(scope="module")
def arm(sim):
    controller = sim.controller
    jacobian = controller.jacobian(HOME_QPOS)
    position, _ = controller.forward(HOME_QPOS)
    return position, jacobian, controller.joint_low, controller.joint_high


def twist_for(arm, delta, q=HOME_QPOS, limits: SafetyLimits | None = None):
    position, jacobian, low, high = arm
    limits = limits or SafetyLimits()
    return enveloped_twist(np.asarray(delta, float), position, q, jacobian, low, high, limits, HZ)


def test_a_small_delta_passes_unchanged(arm):
    twist, report = twist_for(arm, [0.005, 0, 0, 0, 0, 0.02])
    assert np.allclose(twist, [0.05, 0, 0, 0, 0, 0.2]) and not report.any


def test_per_tick_caps_keep_the_direction(arm):
    twist, report = twist_for(arm, [0.3, 0.4, 0, 0, 0, 0])
    assert report.translation and np.linalg.norm(twist[:3]) <= SafetyLimits().max_translation * HZ + 1e-9
    assert twist[0] / twist[1] == pytest.approx(0.75)


def test_the_workspace_box_stops_a_push_out_and_lets_the_hand_back_in(arm):
    position = arm[0]
    lid = SafetyLimits(workspace_high=(0.95, 0.60, position[2] + 0.001))
    twist, report = twist_for(arm, [0, 0, 0.02, 0, 0, 0], limits=lid)
    assert report.workspace and twist[2] == pytest.approx(0.01)  # only the millimetre left
    below = SafetyLimits(workspace_high=(0.95, 0.60, position[2] - 0.05))  # the hand is above the box already
    up, _ = twist_for(arm, [0, 0, 0.02, 0, 0, 0], limits=below)
    down, _ = twist_for(arm, [0, 0, -0.02, 0, 0, 0], limits=below)
    assert up[2] == 0 and down[2] == pytest.approx(-0.2)


def test_the_joint_speed_norm_stays_under_the_bound(arm):
    _, jacobian, _, _ = arm
    limits = SafetyLimits()
    for delta in ([0.03, 0, 0, 0, 0, 0], [0, 0, 0, 0, 0, 0.1], [0.02, -0.02, 0.01, 0.05, -0.05, 0.1]):
        twist, report = twist_for(arm, delta)
        speed = float(np.linalg.norm(joint_velocity(jacobian, twist)))
        assert speed <= limits.max_joint_speed + 1e-6
    fast, report = twist_for(arm, [0, 0, 0, 0, 0, 0.1])
    assert report.joint_speed  # a full-speed twist of the hand asks more than 0.85 rad/s of joint 7


def test_a_joint_at_its_limit_may_not_go_further(arm):
    _, jacobian, low, high = arm
    yaw = np.array([0, 0, 0, 0, 0, 0.05])
    outward = yaw if joint_velocity(jacobian, yaw * HZ)[6] > 0 else -yaw  # the yaw that turns joint 7 up
    q = HOME_QPOS.copy()
    q[6] = high[6] - SafetyLimits().joint_margin  # joint 7 at its margin
    blocked, report = twist_for(arm, outward, q=q)
    back, back_report = twist_for(arm, -outward, q=q)
    assert report.joint_limits and not np.any(blocked)
    assert not back_report.joint_limits and np.allclose(back, -outward * HZ)
