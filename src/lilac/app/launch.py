"""What ``lilac serve`` and ``lilac human-study serve`` share: the robot, one policy per run, and the served app.

``args`` is either command's arguments (``commands.app.ServeArgs``, ``commands.human_study.ServeArgs``):
the robot (``robot``, ``robot_ip``, ``site``, ``realtime``), the frame of directions (``frame``),
the fallback view's size, the address and token, and for the app alone push-to-talk (``speech``,
``asr_model``).
"""

from __future__ import annotations

import re
from pathlib import Path


def check_address(args) -> None:
    if not 0 < args.port < 65536:
        raise ValueError(f"--port must be in 1..65535, got {args.port}")
    if args.token is not None and not re.fullmatch(r"[A-Za-z0-9_-]{16,200}", args.token):
        raise ValueError("--token must be 16 to 200 ASCII letters, digits, '-' or '_'")


def open_session(args, runs, teleop: bool = False, kinesthetic: bool = False):
    """The robot of ``args`` (``make_serve_robot``), one policy per run (``condition_name``), and the
    teleop/kinesthetic conditions when asked, as a ``Session`` (the app sets the frame of directions:
    ``args.frame``)."""
    from lilac.language.encoder import CachedEncoder, SentenceEncoder
    from lilac.runtime.conditions import condition_name
    from lilac.runtime.policy import Policy
    from lilac.runtime.session import Session

    robot = make_serve_robot(args)
    encoder = CachedEncoder(SentenceEncoder())
    policies = {}
    for run in runs:
        policy = Policy.load(run, encoder=encoder, state_names=robot.state_names, objects=robot.objects())
        policies[condition_name(policy.kind, run, policies)] = policy
    if teleop or kinesthetic:
        from lilac.language.gating import OfflineLabeler
        from lilac.runtime.teleop import KinestheticPolicy, TeleopPolicy

        labeler = OfflineLabeler(encoder, robot.objects())
        if teleop:
            policies["teleop"] = TeleopPolicy(labeler, robot.control_hz)
        if kinesthetic:
            policies["kinesthetic"] = KinestheticPolicy(labeler, robot.control_hz)
    return Session(policies, robot)


def make_serve_robot(args):
    """The backend ``serve`` drives."""
    from lilac.robot import make_robot

    if args.robot == "desk":
        if args.robot_ip or args.site:
            raise ValueError("--robot-ip and --site are for --robot franka")
        return make_robot("desk")
    from lilac.robot.franka import FrankaConfig
    from lilac.robot.site import load_site

    if not args.robot_ip or not args.site:
        raise ValueError("--robot franka needs --robot-ip HOST and --site SITE (see docs/robot.md)")
    config = FrankaConfig(realtime=args.realtime)
    robot = make_robot("franka", host=args.robot_ip, site=load_site(args.site), config=config)
    print("\n".join(robot.describe()), flush=True)  # what the arm may do, before anyone steers it
    return robot


def make_transcriber(args):
    """The push-to-talk transcriber, or None (speech off) when it is turned off or not installed."""
    if not args.speech:
        return None
    try:
        import faster_whisper  # noqa: F401
    except ImportError:
        if args.asr_model is not None:
            raise ValueError("--asr-model needs the speech extra: pip install 'lilac[speech]'") from None
        print("speech is off: push-to-talk needs the speech extra (pip install 'lilac[speech]')", flush=True)
        return None
    from lilac.language.speech.transcriber import SpeechConfig, Transcriber

    return Transcriber(SpeechConfig(model=args.asr_model))


def run_app(args, sock, session, record_dir: Path, mode=None, label: str = "lilac app") -> None:
    """Serve ``session`` (and ``mode``) on the bound ``sock`` until Ctrl-C, after printing the URL."""
    from lilac.app.server import AppConfig, create_app
    from lilac.app.serving import public_url, uvicorn_server

    config = AppConfig(frame=args.frame, width=args.width, height=args.height, host=args.host, token=args.token)
    transcriber = make_transcriber(args) if hasattr(args, "speech") else None
    app = create_app(session, record_dir, config, transcriber=transcriber, mode=mode)
    url = public_url(args.host, sock.getsockname()[1], app.state.token)
    print(f"{label}: {url}  (conditions: {', '.join(session.policies)}; Ctrl-C stops)", flush=True)
    uvicorn_server(app).run(sockets=[sock])
