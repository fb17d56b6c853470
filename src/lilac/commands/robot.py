"""``lilac robot check | register``: reach a real Franka, and write down what is on its desk."""

from __future__ import annotations

import json
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np


@dataclass
class RobotArgs:
    """How to reach the robot."""

    robot_ip: str = "172.16.0.2"
    """The robot's FCI address (Franka's default shop-floor address; franky-sim prints its own)."""
    realtime: bool = True
    """Enforce real-time scheduling (needs a PREEMPT_RT kernel, as on hardware); --no-realtime for franky-sim."""
    connect_timeout: float = 5.0
    """Seconds to wait for the robot to answer."""
    dynamics_factor: float = 0.15
    """Share of Franka's own velocity/acceleration/jerk limits the arm may use."""


@dataclass
class CheckArgs(RobotArgs):
    """Connect, read the state, make a small safe motion and come back, open and close the gripper."""

    distance: float = 0.03
    """Metres of the test motion (up, or down when the hand is near the top of the workspace)."""
    json: bool = False
    """Print one JSON object."""


@dataclass
class RegisterArgs(RobotArgs):
    """Record where each object on the desk is: bring the hand to it and press Enter."""

    site: Path = Path("site.json")
    """Site file to fill (created if missing; written after every object)."""
    objects: tuple[str, ...] = ()
    """Objects to add to a new site, in state order (e.g. --objects blue_marker red_cup tray)."""
    robot_type: str = "fr3"
    """fr3 or panda, for a new site."""
    all: bool = False
    """Register every object again, not only those without a position."""
    guiding: bool = False
    """Hardware: move the arm by hand (guiding mode) instead of jogging it with keys."""
    step: float = 0.01
    """Metres per jog key press (+ and - change it)."""


def _robot(args: RobotArgs, site=None):
    from lilac.robot.franka import FrankaConfig, FrankaRobot

    config = FrankaConfig(
        realtime=args.realtime, connect_timeout=args.connect_timeout, dynamics_factor=args.dynamics_factor
    )
    return FrankaRobot(args.robot_ip, site, config)


def move_by(robot, offset: np.ndarray, max_seconds: float = 10.0) -> float:
    """Step the hand by ``offset`` (metres) at a gentle speed under the envelope; returns the distance left."""
    start = robot.tcp_pose()[0]
    goal = start + offset
    deadline = time.monotonic() + max_seconds
    speed = 0.03 / robot.control_hz  # 3 cm/s
    while time.monotonic() < deadline:
        began = time.monotonic()
        left = goal - robot.tcp_pose()[0]
        if np.linalg.norm(left) < 0.002:
            break
        step = left if np.linalg.norm(left) < speed else left * (speed / np.linalg.norm(left))
        report = robot.step(np.concatenate([step, [0, 0, 0, 0]]))
        if report.get("fault"):
            raise RuntimeError(f"the robot faulted during the test motion: {report['fault']}")
        time.sleep(max(0.0, 1.0 / robot.control_hz - (time.monotonic() - began)))
    robot.step(np.zeros(7))  # decelerate
    time.sleep(0.3)
    return float(np.linalg.norm(goal - robot.tcp_pose()[0]))


def _settled_width(robot, target: float, timeout: float = 8.0) -> float:
    """Wait until the fingers have moved towards ``target`` (m) and stopped; their width then."""
    start = robot.gripper_opening()
    deadline = time.monotonic() + timeout
    while abs(robot.gripper_opening() - start) < 0.002 and abs(start - target) > 0.002:
        if time.monotonic() > deadline:
            return robot.gripper_opening()  # it never moved
        time.sleep(0.05)
    last, still = robot.gripper_opening(), 0
    while time.monotonic() < deadline and still < 5:
        time.sleep(0.1)
        width = robot.gripper_opening()
        still = still + 1 if abs(width - last) < 5e-4 else 0
        last = width
    return last


def check(args: CheckArgs) -> int:
    from lilac.robot.base import RobotError

    report = {"robot_ip": args.robot_ip, "connected": False, "moved_m": 0.0, "returned_m": None, "gripper_ok": False}
    robot = None
    try:
        robot = _robot(args)
        report["connected"] = True
        state = robot.state()
        report["joints"] = state[:7].round(4).tolist()
        start = robot.tcp_pose()[0]
        report["tcp"] = start.round(4).tolist()
        room_up = robot.limits.workspace_high[2] - start[2]
        direction = 1.0 if room_up > args.distance + 0.02 else -1.0
        robot.step(np.zeros(7))
        move_by(robot, np.array([0, 0, direction * args.distance]))
        report["moved_m"] = round(float(np.linalg.norm(robot.tcp_pose()[0] - start)), 4)
        move_by(robot, start - robot.tcp_pose()[0])
        report["returned_m"] = round(float(np.linalg.norm(robot.tcp_pose()[0] - start)), 4)
        wide = robot.gripper_max_width
        robot.step(np.array([0, 0, 0, 0, 0, 0, -1.0]))
        opened = _settled_width(robot, wide)
        robot.step(np.array([0, 0, 0, 0, 0, 0, 1.0]))
        closed = _settled_width(robot, 0.0)
        robot.step(np.array([0, 0, 0, 0, 0, 0, -1.0]))
        _settled_width(robot, wide)
        report.update(gripper_open_m=round(opened, 4), gripper_closed_m=round(closed, 4))
        report["gripper_ok"] = bool(opened - closed > 0.02)
    except RobotError as exc:
        report["error"] = str(exc)
    finally:
        if robot is not None:
            robot.close()
    ok = report["connected"] and report["moved_m"] > 0.5 * args.distance and report["gripper_ok"]
    ok = ok and report["returned_m"] is not None and report["returned_m"] < 0.005
    report["ok"] = bool(ok)
    if args.json:
        print(json.dumps(report))
    else:
        for key, value in report.items():
            print(f"{key}: {value}")
    return 0 if ok else 1


# Jog keys of ``register``, in the base frame: +x is away from the robot, +y to its left.
JOG = {"w": (0, 1), "s": (0, -1), "a": (1, 1), "d": (1, -1), "r": (2, 1), "f": (2, -1)}


def register(args: RegisterArgs) -> int:
    from lilac.robot.site import Site, SiteError, load_site, new_site, save_site

    if args.site.exists():
        site = load_site(args.site)
        if args.objects:
            raise SiteError(f"{args.site} exists; edit its objects there or choose a new --site")
    elif args.objects:
        site = new_site(list(args.objects), args.robot_type)
    else:
        raise SiteError(f"{args.site}: no such site; name its objects with --objects to start one")
    todo = [o for o in site.objects if args.all or o.position is None]
    robot = _robot(args, Site(robot_type=site.robot_type))  # the arm only: the site is what is being made
    keys = _Keys()
    try:
        if args.guiding:
            robot.guide(True)
        step = args.step
        for obj in todo:
            what = " ".join(w for w in (obj.colour, obj.noun) if w)
            print(
                f"{obj.name} ({what}): bring the hand to it, then Enter"
                + ("" if args.guiding else "  [w/s x, a/d y, r/f z, +/- step, n skip, q quit]"),
                flush=True,
            )
            while True:
                key = keys.read()
                if key in ("\n", "\r"):
                    position = robot.tcp_pose()[0].round(4)
                    site = site.with_position(obj.name, position.tolist())
                    save_site(site, args.site)
                    print(f"  {obj.name} at {position.tolist()}", flush=True)
                    break
                if key in ("n", ""):
                    print(f"  {obj.name} skipped", flush=True)
                    break
                if key == "q":
                    return _done(site, args.site)
                if key in ("+", "-"):
                    step = min(0.05, step * 2) if key == "+" else max(0.001, step / 2)
                    print(f"  step {step * 100:.1f} cm", flush=True)
                elif key in JOG and not args.guiding:
                    axis, sign = JOG[key]
                    offset = np.zeros(3)
                    offset[axis] = sign * step
                    move_by(robot, offset, max_seconds=5.0)
            if key == "":
                break  # input ended
        return _done(site, args.site)
    finally:
        keys.close()
        if args.guiding:
            robot.guide(False)
        robot.close()


def _done(site, path: Path) -> int:
    missing = site.unregistered()
    print(f"wrote {path}" + (f"; still without a position: {', '.join(missing)}" if missing else ""), flush=True)
    return 0 if not missing else 1


class _Keys:
    """One key at a time: raw keys on a terminal, characters of the input otherwise ("" at its end)."""

    def __init__(self):
        self._saved = None
        if sys.stdin.isatty():
            import termios
            import tty

            self._saved = termios.tcgetattr(sys.stdin)
            tty.setcbreak(sys.stdin)

    def read(self) -> str:
        return sys.stdin.read(1)

    def close(self) -> None:
        if self._saved is not None:
            import termios

            termios.tcsetattr(sys.stdin, termios.TCSADRAIN, self._saved)
