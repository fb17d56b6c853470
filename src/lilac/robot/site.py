"""The site file: what is on a real robot's desk, and where, in the robot's base frame.

The original release hand-entered object positions per demo; a site file does it once per desk.
It is JSON:

    {
      "robot_type": "fr3",                       # or "panda": which arm (and twin model) this is
      "workspace_low": [0.15, -0.6, -0.03],      # optional: the TCP box, metres, base frame
      "workspace_high": [0.95, 0.6, 0.65],
      "objects": [
        {"name": "blue_marker", "position": [0.52, 0.21, 0.06],
         "noun": "marker", "colour": "blue", "synonyms": ["pen"]},
        ...
      ]
    }

Object order is state order: the robot's state vector ends with ``<name>_x, <name>_y, <name>_z``
for each object in turn, so a run trained on one site refuses a site with other objects.
``lilac robot register`` writes the positions by bringing the hand to each object.
"""

from __future__ import annotations

import json
import math
import os
import re
import tempfile
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

from lilac.world.safety import SafetyLimits

ROBOT_TYPES = ("fr3", "panda")
_NAME = re.compile(r"^[a-z][a-z0-9_]{0,39}$")


class SiteError(ValueError):
    """A site file that cannot be used; the message names the file and the problem."""


@dataclass(frozen=True)
class SiteObject:
    name: str  # the state's name for it: lower case, digits and underscores
    position: tuple[float, float, float] | None = None  # base frame, metres; None until registered
    noun: str = ""  # what a person calls it ("marker"); defaults to the name's last word
    colour: str | None = None
    synonyms: tuple[str, ...] = ()


@dataclass(frozen=True)
class Site:
    objects: tuple[SiteObject, ...] = ()
    robot_type: str = "fr3"
    workspace_low: tuple[float, float, float] = SafetyLimits.workspace_low
    workspace_high: tuple[float, float, float] = SafetyLimits.workspace_high
    path: Path | None = field(default=None, compare=False)

    def object_names(self) -> tuple[str, ...]:
        return tuple(o.name for o in self.objects)

    def limits(self, base: SafetyLimits | None = None) -> SafetyLimits:
        """The safety envelope with this desk's workspace box."""
        return replace(base or SafetyLimits(), workspace_low=self.workspace_low, workspace_high=self.workspace_high)

    def scene_objects(self) -> list:
        """The site's objects as the language layer grounds words in them."""
        from lilac.world.vocabulary import SceneObject

        return [SceneObject(o.name, o.noun, o.colour, o.synonyms) for o in self.objects]

    def unregistered(self) -> list[str]:
        return [o.name for o in self.objects if o.position is None]

    def with_position(self, name: str, position) -> Site:
        objects = tuple(replace(o, position=_point(position, name)) if o.name == name else o for o in self.objects)
        if objects == self.objects and name not in self.object_names():
            raise SiteError(f"no object {name!r} in the site; it has {', '.join(self.object_names()) or 'none'}")
        return replace(self, objects=objects)

    def as_dict(self) -> dict:
        objects = []
        for o in self.objects:
            entry = {k: v for k, v in asdict(o).items() if v not in (None, (), "")}
            entry["position"] = list(o.position) if o.position is not None else None
            entry["synonyms"] = list(o.synonyms)
            objects.append(entry)
        return {
            "robot_type": self.robot_type,
            "workspace_low": list(self.workspace_low),
            "workspace_high": list(self.workspace_high),
            "objects": objects,
        }


def site_state_names(site: Site) -> tuple[str, ...]:
    """The state vector of a real arm on this site (the desk's naming: joints, TCP, gripper, objects)."""
    names = [f"joint{i}" for i in range(1, 8)]
    names += ["ee_x", "ee_y", "ee_z", "ee_roll", "ee_pitch", "ee_yaw", "gripper_opening"]
    names += [f"{o.name}_{axis}" for o in site.objects for axis in "xyz"]
    return tuple(names)


def new_site(names: list[str], robot_type: str = "fr3") -> Site:
    """A site with these objects, none registered yet."""
    site = Site(tuple(_object({"name": n}, "the command line") for n in names), robot_type)
    _check(site, "the command line")
    return site


def load_site(path: str | Path) -> Site:
    path = Path(path)
    try:
        raw = json.loads(path.read_text())
    except FileNotFoundError:
        raise SiteError(f"{path}: no such site file (make one with `lilac robot register`)") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise SiteError(f"{path}: not a readable JSON site file ({str(exc)[:80]})") from None
    if not isinstance(raw, dict) or not isinstance(raw.get("objects"), list):
        raise SiteError(f"{path}: a site file is a JSON object with an 'objects' list")
    unknown = set(raw) - {"robot_type", "workspace_low", "workspace_high", "objects"}
    if unknown:
        raise SiteError(f"{path}: unknown field {sorted(unknown)[0]!r}")
    where = str(path)
    site = Site(
        objects=tuple(_object(o, where) for o in raw["objects"]),
        robot_type=raw.get("robot_type", "fr3"),
        workspace_low=_point(raw.get("workspace_low", SafetyLimits.workspace_low), f"{where}: workspace_low"),
        workspace_high=_point(raw.get("workspace_high", SafetyLimits.workspace_high), f"{where}: workspace_high"),
        path=path,
    )
    _check(site, where)
    return site


def save_site(site: Site, path: str | Path) -> Path:
    """Write atomically (a crash never leaves half a site file), readable by the group as umask allows."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    try:
        with os.fdopen(fd, "w") as f:
            json.dump(site.as_dict(), f, indent=2)
            f.write("\n")
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def _object(raw, where: str) -> SiteObject:
    if not isinstance(raw, dict) or not isinstance(raw.get("name"), str):
        raise SiteError(f"{where}: each object needs a 'name'")
    name = raw["name"]
    if not _NAME.match(name):
        raise SiteError(f"{where}: object name {name[:40]!r} must be lower case letters, digits and _ (max 40)")
    unknown = set(raw) - {"name", "position", "noun", "colour", "synonyms"}
    if unknown:
        raise SiteError(f"{where}: object {name!r} has an unknown field {sorted(unknown)[0]!r}")
    words = raw.get("synonyms", [])
    if not isinstance(words, list) or not all(isinstance(w, str) and 0 < len(w) <= 40 for w in words):
        raise SiteError(f"{where}: synonyms of {name!r} must be a list of short words")
    for key in ("noun", "colour"):
        if raw.get(key) is not None and (not isinstance(raw[key], str) or not 0 < len(raw[key]) <= 40):
            raise SiteError(f"{where}: {key} of {name!r} must be a short word")
    position = raw.get("position")
    return SiteObject(
        name=name,
        position=None if position is None else _point(position, f"{where}: position of {name!r}"),
        noun=raw.get("noun") or name.split("_")[-1],
        colour=raw.get("colour"),
        synonyms=tuple(words),
    )


def _point(value, what: str) -> tuple[float, float, float]:
    ok = isinstance(value, list | tuple) and len(value) == 3
    ok = ok and all(isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v) for v in value)
    if not ok:
        raise SiteError(f"{what} must be three finite numbers (metres)")
    return tuple(float(v) for v in value)


def _check(site: Site, where: str) -> None:
    if site.robot_type not in ROBOT_TYPES:
        raise SiteError(f"{where}: robot_type must be one of {', '.join(ROBOT_TYPES)}, got {site.robot_type!r}")
    names = site.object_names()
    duplicate = next((n for n in names if names.count(n) > 1), None)
    if duplicate:
        raise SiteError(f"{where}: object {duplicate!r} is listed twice")
    if any(lo >= hi for lo, hi in zip(site.workspace_low, site.workspace_high, strict=True)):
        raise SiteError(f"{where}: workspace_low must be below workspace_high on every axis")
