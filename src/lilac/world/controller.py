"""10 Hz Cartesian control of the Panda: end-effector deltas -> IK -> interpolated joint targets.

The controller keeps a target TCP pose. Each tick it adds the (safety-capped) delta to it, solves a
few damped-least-squares IK iterations on a scratch ``MjData`` (with a null-space pull towards the
home posture), and interpolates the joint position actuators from the previous joint target to the
new one over the physics substeps, holding the last few so the arm settles before the next tick.
Integrating the *target* rather than the measured pose means a still joystick gives a still robot.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import mujoco.rollout
import numpy as np

from lilac.world.rotations import apply_rotvec, rotvec_between
from lilac.world.safety import ClipReport, SafetyLimits, cap_norm, clip_joints, clip_workspace

ARM_JOINTS = tuple(f"panda/joint{i}" for i in range(1, 8))
FINGER_JOINTS = ("panda/finger_joint1", "panda/finger_joint2")
TCP_SITE = "panda/TCP"
HOME_QPOS = np.array([0.0, -np.pi / 4, 0.0, -3 * np.pi / 4, 0.0, np.pi / 2, np.pi / 4])
GRIPPER_OPEN, GRIPPER_CLOSED = 0.08, 0.0  # actuator targets: finger opening in metres
GRIPPER_CLOSE, GRIPPER_NONE, GRIPPER_OPEN_CMD = 1, 0, -1  # the action's gripper command


@dataclass(frozen=True)
class ControllerConfig:
    control_hz: float = 10.0
    substeps: int = 50  # physics steps per tick (2 ms each at 10 Hz)
    settle_substeps: int = 0  # last substeps that hold the new target (0: move through the whole tick)
    ik_iterations: int = 3
    ik_damping: float = 0.01  # lambda of damped least squares
    nullspace_gain: float = 0.2  # pull towards HOME_QPOS inside the task null space
    blocked_distance: float = 0.01  # metres: a hand held this far from its target by contact


def _contiguous(indices: np.ndarray) -> slice:
    if not np.array_equal(indices, np.arange(indices[0], indices[0] + len(indices))):
        raise ValueError(f"expected contiguous indices, got {indices}")
    return slice(int(indices[0]), int(indices[0]) + len(indices))


def gripper_command(value: float) -> int:
    """Map the action's last entry to open / none / close."""
    if value > 0.5:
        return GRIPPER_CLOSE
    if value < -0.5:
        return GRIPPER_OPEN_CMD
    return GRIPPER_NONE


class CartesianController:
    def __init__(
        self,
        model: mujoco.MjModel,
        config: ControllerConfig,
        limits: SafetyLimits,
        kinematics: mujoco.MjModel | None = None,
    ):
        """``kinematics``: a model holding the same arm (e.g. ``scene.build_arm_model()``) on which
        IK runs; the full ``model`` when not given. The arm alone computes the same poses and
        Jacobians for a fraction of the cost of updating every body and geom of the desk."""
        self.model, self.config, self.limits = model, config, limits
        self.kinematics = kinematics or model
        self._scratch = mujoco.MjData(self.kinematics)
        self.qpos_adr = np.array([model.joint(n).qposadr[0] for n in ARM_JOINTS])
        self.dof_adr = np.array([model.joint(n).dofadr[0] for n in ARM_JOINTS])
        self.finger_qpos_adr = np.array([model.joint(n).qposadr[0] for n in FINGER_JOINTS])
        self.arm_act = np.array([model.actuator(f"panda/actuator{i}").id for i in range(1, 8)])
        self.grip_act = model.actuator("panda/gripper").id
        # The arm's position servos are PD: force = kp (ctrl - q) - kv qdot. Commanding
        # ctrl = q_ref + (kv / kp) qdot_ref turns that into kp (q_ref - q) + kv (qdot_ref - qdot),
        # i.e. velocity feed-forward, which removes the servo's ~0.1 s lag behind a moving target.
        self._ff_gain = -model.actuator_biasprm[self.arm_act, 2] / model.actuator_gainprm[self.arm_act, 0]
        self.site = model.site(TCP_SITE).id
        self._act_slice = _contiguous(self.arm_act)
        self._dof_slice = _contiguous(self.dof_adr)
        # Preallocated buffers of the per-tick rollout: the substeps' controls, the state before
        # and after each substep (its layout: time, qpos, qvel, ...).
        nstate = mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_FULLPHYSICS)
        self._rollout = mujoco.rollout.Rollout(nthread=0)
        self._controls = np.zeros((config.substeps, model.nu))
        self._state0 = np.zeros(nstate)
        self._states = np.zeros((1, config.substeps, nstate))
        self._sensordata = np.zeros((1, config.substeps, model.nsensordata))
        self._qvel_columns = slice(1 + model.nq + self._dof_slice.start, 1 + model.nq + self._dof_slice.stop)
        kin = self.kinematics
        self._kin_qpos_adr = np.array([kin.joint(n).qposadr[0] for n in ARM_JOINTS])
        self._kin_dof_adr = np.array([kin.joint(n).dofadr[0] for n in ARM_JOINTS])
        self._kin_site = kin.site(TCP_SITE).id
        self._eye7 = np.eye(7)
        self._damping = config.ik_damping**2 * np.eye(6)
        self._jacp, self._jacr = np.zeros((3, kin.nv)), np.zeros((3, kin.nv))
        # The last few forward-kinematics results by joint vector: a tick asks for the pose at the
        # same joints several times (the IK's answer, the previous target).
        self._poses: dict[bytes, tuple[np.ndarray, np.ndarray]] = {}
        self.joint_low = np.array([model.joint(n).range[0] for n in ARM_JOINTS])
        self.joint_high = np.array([model.joint(n).range[1] for n in ARM_JOINTS])
        self.q_target = HOME_QPOS.copy()
        self.grip_target = GRIPPER_OPEN
        self.target_pos, self.target_rot = self.forward(self.q_target)

    # --- kinematics on the scratch data -----------------------------------------------------
    def _kinematics(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Put the scratch arm at q; the TCP pose there (views into the scratch data)."""
        d = self._scratch
        d.qpos[self._kin_qpos_adr] = q
        mujoco.mj_kinematics(self.kinematics, d)
        return d.site_xpos[self._kin_site], d.site_xmat[self._kin_site].reshape(3, 3)

    def forward(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The TCP position and rotation matrix at joint angles q (copies)."""
        key = np.asarray(q, dtype=np.float64).tobytes()
        pose = self._poses.get(key)
        if pose is None:
            pos, rot = self._kinematics(q)
            pose = self._poses[key] = (pos.copy(), rot.copy())
            if len(self._poses) > 4:
                del self._poses[next(iter(self._poses))]
        return pose[0].copy(), pose[1].copy()

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """The TCP's 6x7 Jacobian (linear rows, then angular) at joint angles q."""
        self._kinematics(q)
        return self._jacobian()

    def _jacobian(self) -> np.ndarray:
        """The Jacobian at the joints of the last ``_kinematics`` call."""
        d = self._scratch
        mujoco.mj_comPos(self.kinematics, d)
        mujoco.mj_jacSite(self.kinematics, d, self._jacp, self._jacr, self._kin_site)
        return np.vstack([self._jacp[:, self._kin_dof_adr], self._jacr[:, self._kin_dof_adr]])

    def solve_ik(self, q0: np.ndarray, pos: np.ndarray, rot: np.ndarray) -> tuple[np.ndarray, float]:
        """Joint angles reaching (pos, rot) from q0, and the remaining position error in metres."""
        q = q0.copy()
        for _ in range(self.config.ik_iterations):
            cur_pos, cur_rot = self._kinematics(q)
            err = np.concatenate([pos - cur_pos, rotvec_between(cur_rot, rot)])
            jac = self._jacobian()
            # One solve gives both the damped step and the damped pseudo-inverse for the null space.
            sol = np.linalg.solve(jac @ jac.T + self._damping, np.column_stack([err, jac]))
            dq = jac.T @ sol[:, 0]
            null = self._eye7 - jac.T @ sol[:, 1:]
            dq += null @ (self.config.nullspace_gain * (HOME_QPOS - q))
            q = np.clip(q + dq, self.joint_low, self.joint_high)
        cur_pos, _ = self.forward(q)
        return q, float(np.linalg.norm(pos - cur_pos))

    # --- the tick ---------------------------------------------------------------------------
    def reset(self, data: mujoco.MjData, q: np.ndarray | None = None) -> None:
        self.q_target = HOME_QPOS.copy() if q is None else np.asarray(q, dtype=float).copy()
        data.qpos[self.qpos_adr] = self.q_target
        data.qvel[self.dof_adr] = 0.0
        data.qpos[self.finger_qpos_adr] = GRIPPER_OPEN / 2
        data.ctrl[self.arm_act] = self.q_target
        self.grip_target = GRIPPER_OPEN
        data.ctrl[self.grip_act] = self.grip_target
        self.target_pos, self.target_rot = self.forward(self.q_target)

    def plan(self, delta: np.ndarray, gripper: int) -> tuple[np.ndarray, ClipReport]:
        """The next joint target for a 6-DoF delta, with everything the envelope changed."""
        lim, report = self.limits, ClipReport()
        dpos, report.translation = cap_norm(delta[:3], lim.max_translation)
        drot, report.rotation = cap_norm(delta[3:6], lim.max_rotation)
        pos, report.workspace = clip_workspace(self.target_pos + dpos, lim)
        rot = apply_rotvec(drot, self.target_rot)
        q, report.ik_residual_m = self.solve_ik(self.q_target, pos, rot)
        q, report.joint_limits = clip_joints(q, self.joint_low, self.joint_high, lim.joint_margin)
        moving_seconds = (self.config.substeps - self.config.settle_substeps) * self.model.opt.timestep
        max_step = lim.max_joint_speed * moving_seconds
        dq, report.joint_speed = cap_norm(q - self.q_target, max_step)
        q = self.q_target + dq
        reached, _ = self.forward(q)
        if clip_workspace(reached, lim)[1] and not clip_workspace(self.forward(self.q_target)[0], lim)[1]:
            # IK traded position for orientation and would leave the box: do not move the arm.
            q, report.workspace = self.q_target.copy(), True
        if gripper == GRIPPER_CLOSE:
            self.grip_target = GRIPPER_CLOSED
        elif gripper == GRIPPER_OPEN_CMD:
            self.grip_target = GRIPPER_OPEN
        if report.joint_limits or report.joint_speed or report.ik_residual_m > 1e-3:
            # The target could not be met: re-anchor it on what will be commanded, so an
            # unreachable request never winds up into a jump later.
            self.target_pos, self.target_rot = self.forward(q)
        else:
            self.target_pos, self.target_rot = pos, rot
        return q, report

    def reanchor_if_blocked(self, data: mujoco.MjData) -> bool:
        """After a tick: if contact holds the hand far from its target, pull the target back.

        Without this, pushing against a wall would keep integrating the target into the wall and
        the position servos would squeeze harder and harder.
        """
        tcp = data.site_xpos[self.site]
        lag = self.target_pos - tcp
        dist = float(np.linalg.norm(lag))
        if dist <= self.config.blocked_distance:
            return False
        self.target_pos, _ = clip_workspace(tcp + lag * (self.config.blocked_distance / dist), self.limits)
        return True

    def execute(self, model: mujoco.MjModel, data: mujoco.MjData, q_next: np.ndarray) -> float:
        """Run one tick of physics towards q_next; returns the peak joint-speed norm (rad/s).

        The substeps' controls are laid out up front and MuJoCo's rollout steps through them in C,
        so no Python runs between substeps; the physics is the same as stepping one at a time.
        The rollout zeroes ``qfrc_applied`` and ``xfrc_applied``: the desk applies no external forces.
        """
        q_prev, substeps = self.q_target, self.config.substeps
        moving = substeps - self.config.settle_substeps
        step = (q_next - q_prev) / moving
        data.ctrl[self.grip_act] = self.grip_target
        controls = self._controls
        controls[:] = data.ctrl
        arm = controls[:, self._act_slice]
        # A running sum, added in the same order as ``ctrl += step`` one substep at a time would.
        arm[0] = q_prev + self._ff_gain * (step / model.opt.timestep) + step
        arm[1:moving] = step
        np.add.accumulate(arm[:moving], axis=0, out=arm[:moving])
        arm[moving:] = q_next
        mujoco.mj_getState(model, data, self._state0, mujoco.mjtState.mjSTATE_FULLPHYSICS)
        self._rollout.rollout(
            [model],
            [data],
            self._state0[None],
            controls[None],
            control_spec=mujoco.mjtState.mjSTATE_CTRL.value,
            skip_checks=True,
            nstep=substeps,
            initial_warmstart=data.qacc_warmstart[None],
            state=self._states,
            sensordata=self._sensordata,
        )
        self.q_target = q_next
        arm_qvel = self._states[0, :, self._qvel_columns]
        peak = float(np.max(np.einsum("ij,ij->i", arm_qvel, arm_qvel)))
        if any(warning.number for warning in data.warning):
            # The rollout stops at a MuJoCo warning (it clears their counts first) and repeats the
            # last state: finish the tick's remaining substeps here, so a tick always runs them all.
            done = int(round((data.time - self._state0[0]) / model.opt.timestep))
            for i in range(max(done, 0), substeps):
                data.ctrl[:] = controls[i]
                mujoco.mj_step(model, data)
                peak = max(peak, float(data.qvel[self._dof_slice] @ data.qvel[self._dof_slice]))
        return float(np.sqrt(peak))

    def hold(self, model: mujoco.MjModel, data: mujoco.MjData) -> float:
        return self.execute(model, data, self.q_target)
