"""The scene the page draws in 3D: exported once from the robot's MuJoCo model, then poses per tick.

The page (three.js, ``static/js/view/``) builds its scene from ``export_scene(robot.model)``: every
geom MuJoCo itself would draw (the groups and colours of MuJoCo's own scene builder, so materials
resolve as in an offscreen render), meshes indexed with their normals (``meshes``: the desk's
Panda is 95k vertices, 134k triangles), 2-D textures as RGBA, the lights and the camera presets. After that the
server sends only poses: every body's world position and quaternion, with each tick's state
(``Mirror``). Any backend works: the desk's own model, or a real arm's kinematic twin.

The payload is one binary blob (served gzipped at ``/api/scene``):

    b"LSCN" | uint32 format version | uint32 header bytes | header JSON | data

The header's arrays name ``[offset, count]`` ranges of the data (offsets in bytes from its
start, 4-byte aligned): mesh positions float32 xyz, normals int8 xyz (unit times 127), triangle
indices uint16 or uint32, texture bytes RGBA.
"""

from __future__ import annotations

import gzip
import json
import struct
from dataclasses import asdict, dataclass

import mujoco
import numpy as np

from lilac.app.meshes import draw_mesh
from lilac.world.scene import CAMERAS

FORMAT = 1
MAGIC = b"LSCN"
GEOM_TYPES = {  # MuJoCo geom type -> the page's name for it (keyed by int: model arrays hold numpy ints)
    int(mujoco.mjtGeom.mjGEOM_PLANE): "plane",
    int(mujoco.mjtGeom.mjGEOM_SPHERE): "sphere",
    int(mujoco.mjtGeom.mjGEOM_CAPSULE): "capsule",
    int(mujoco.mjtGeom.mjGEOM_ELLIPSOID): "ellipsoid",
    int(mujoco.mjtGeom.mjGEOM_CYLINDER): "cylinder",
    int(mujoco.mjtGeom.mjGEOM_BOX): "box",
    int(mujoco.mjtGeom.mjGEOM_MESH): "mesh",
}
DRAWN = mujoco.mjtCatBit.mjCAT_STATIC | mujoco.mjtCatBit.mjCAT_DYNAMIC  # geoms, not decor or selection


@dataclass(frozen=True)
class View:
    """A camera preset: where the eye is, what it looks at (robot base frame, metres), vertical fov."""

    position: tuple[float, float, float]
    target: tuple[float, float, float]
    fov: float


# The operator stands behind the robot and a step to its right, looking over its shoulder at the
# desk: the way the robot faces is into the screen, the robot's left is the screen's left (view
# yaw 15 degrees: directional words are read as in the robot's own frame, to the nearest axis).
VIEWS = {
    "operator": View((-0.55, -0.3, 1.45), (0.6, 0.0, 0.05), 50),
    # At the robot's right, facing its left: the world's side camera aimed 15 cm higher, so a hand
    # raised to the workspace's top (0.65 m) stays in the view with the side shelf's near edge.
    "side": View(CAMERAS["side"][0], (0.6, 0.0, 0.25), CAMERAS["side"][2]),
    "top": View((0.5, 0.0, 1.85), (0.55, 0.0, 0.0), 50),  # straight down, the robot's forward up the screen
    # Across the desk, facing the robot (left and right swap): the overview camera's spot, 20 cm
    # higher, so the book on its side table shows over the bookshelf.
    "across": View((1.35, 0.1, 1.5), (0.55, 0.0, 0.05), 55),
}
# The hand preset follows the hand from this offset (base frame) behind, right of and above it.
HAND_OFFSET = (-0.36, -0.12, 0.28)


class Mirror:
    """A scratch ``MjData`` of ``robot.model`` that follows the robot, for poses and drawing.

    ``capture()`` copies the robot's configuration (``robot.mirror``) and must run under the
    session lock; ``poses()`` (kinematics on the copy) runs outside it. The desk moves its fixed
    bodies at a reset by editing the model, and MuJoCo computes fixed bodies' poses only in
    ``mj_resetData`` (island sleeping is on), so the copy is reset whenever that layout changed.
    """

    def __init__(self, robot):
        self.robot, self.model = robot, robot.model
        self.data = mujoco.MjData(self.model)
        self._layout: bytes | None = None

    def capture(self) -> None:
        layout = self.model.body_pos.tobytes() + self.model.body_quat.tobytes()
        if layout != self._layout:
            mujoco.mj_resetData(self.model, self.data)
            self._layout = layout
        self.robot.mirror(self.data)

    def poses(self) -> np.ndarray:
        """(nbody, 7): each body's world position and quaternion (w, x, y, z), after ``capture``."""
        mujoco.mj_kinematics(self.model, self.data)
        return np.hstack([self.data.xpos, self.data.xquat])


def pose_message(poses: np.ndarray, tcp: tuple[np.ndarray, np.ndarray], stamp: float) -> dict:
    """The ``poses`` field of a state: server time (s), bodies flat (7 numbers each), the TCP pose."""
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, np.asarray(tcp[1], dtype=float).reshape(-1))
    return {
        "t": round(stamp, 4),
        "bodies": np.round(poses, 4).reshape(-1).tolist(),
        "tcp": np.round(np.concatenate([tcp[0], quat]), 4).tolist(),
    }


class _Data:
    """The payload's data section: appended arrays, each 4-byte aligned."""

    def __init__(self):
        self.parts: list[bytes] = []
        self.size = 0

    def add(self, array: np.ndarray) -> list[int]:
        raw = np.ascontiguousarray(array).tobytes()
        offset = self.size
        self.parts.append(raw + b"\0" * (-len(raw) % 4))
        self.size += len(self.parts[-1])
        return [offset, int(array.size)]


def _drawn_geoms(model: mujoco.MjModel) -> dict[int, mujoco.MjvGeom]:
    """The geoms MuJoCo's own scene builder draws (default geom groups, no sites), by geom id."""
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    option = mujoco.MjvOption()
    option.sitegroup[:] = 0
    scene = mujoco.MjvScene(model, maxgeom=model.ngeom + 16)
    mujoco.mjv_updateScene(model, data, option, None, mujoco.MjvCamera(), DRAWN, scene)
    out = {}
    for i in range(scene.ngeom):
        geom = scene.geoms[i]
        if geom.objtype == mujoco.mjtObj.mjOBJ_GEOM and int(model.geom_type[geom.objid]) in GEOM_TYPES:
            out[int(geom.objid)] = geom
    return out


def _mesh(model: mujoco.MjModel, mesh: int, data: _Data) -> dict:
    start, count = model.mesh_vertadr[mesh], model.mesh_vertnum[mesh]
    first, faces = model.mesh_faceadr[mesh], model.mesh_facenum[mesh]
    positions, normals, triangles = draw_mesh(
        model.mesh_vert[start : start + count], model.mesh_face[first : first + faces]
    )
    index_type = np.uint16 if len(positions) < 65536 else np.uint32
    return {
        "positions": data.add(positions),
        "normals": data.add(normals),
        "indices": data.add(triangles.astype(index_type)),
        "index_type": "uint16" if index_type is np.uint16 else "uint32",
    }


def _texture(model: mujoco.MjModel, texture: int, data: _Data) -> dict | None:
    if model.tex_type[texture] != mujoco.mjtTexture.mjTEXTURE_2D:
        return None
    width, height, channels = (
        int(model.tex_width[texture]),
        int(model.tex_height[texture]),
        model.tex_nchannel[texture],
    )
    start = model.tex_adr[texture]
    pixels = model.tex_data[start : start + width * height * channels].reshape(height, width, channels)
    if channels == 3:
        pixels = np.concatenate([pixels, np.full((height, width, 1), 255, np.uint8)], axis=2)
    elif channels != 4:
        return None
    return {"width": width, "height": height, "rgba": data.add(pixels.astype(np.uint8))}


def scene_header(model: mujoco.MjModel, data: _Data) -> dict:
    drawn = _drawn_geoms(model)
    meshes: dict[int, int] = {}  # MuJoCo mesh id -> index in the header's list
    textures: dict[int, int] = {}
    header: dict = {"bodies": [], "geoms": [], "meshes": [], "textures": []}
    for body in range(model.nbody):
        header["bodies"].append(mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, body) or f"body{body}")
    for geom_id, geom in sorted(drawn.items()):
        kind = GEOM_TYPES[int(model.geom_type[geom_id])]
        entry = {
            "body": int(model.geom_bodyid[geom_id]),
            "type": kind,
            "size": np.round(model.geom_size[geom_id], 6).tolist(),
            "pos": np.round(model.geom_pos[geom_id], 6).tolist(),
            "quat": np.round(model.geom_quat[geom_id], 6).tolist(),
            "rgba": np.round(np.asarray(geom.rgba, dtype=float), 4).tolist(),
            "specular": round(float(geom.specular), 3),
            "shininess": round(float(geom.shininess), 3),
        }
        if kind == "mesh":
            mesh = int(model.geom_dataid[geom_id])
            if mesh not in meshes:
                meshes[mesh] = len(header["meshes"])
                header["meshes"].append(_mesh(model, mesh, data))
            entry["mesh"] = meshes[mesh]
        material = int(model.geom_matid[geom_id])
        texture = int(model.mat_texid[material, mujoco.mjtTextureRole.mjTEXROLE_RGB]) if material >= 0 else -1
        if texture >= 0:
            if texture not in textures:
                exported = _texture(model, texture, data)
                textures[texture] = len(header["textures"]) if exported else -1
                if exported:
                    header["textures"].append(exported)
            if textures[texture] >= 0:
                entry["texture"] = textures[texture]
                entry["texrepeat"] = model.mat_texrepeat[material].tolist()
        header["geoms"].append(entry)
    header["lights"] = [
        {
            "pos": np.round(model.light_pos[i], 4).tolist(),
            "dir": np.round(model.light_dir[i], 4).tolist(),
            "diffuse": np.round(model.light_diffuse[i], 4).tolist(),
            "directional": bool(model.light_type[i] == mujoco.mjtLightType.mjLIGHT_DIRECTIONAL),
        }
        for i in range(model.nlight)
    ]
    headlight = model.vis.headlight
    header["headlight"] = {
        "ambient": np.round(headlight.ambient.astype(float), 4).tolist(),
        "diffuse": np.round(headlight.diffuse.astype(float), 4).tolist(),
    }
    header["hand_bodies"] = hand_bodies(model)
    header["views"] = {name: asdict(view) for name, view in VIEWS.items()}
    header["hand_offset"] = list(HAND_OFFSET)
    return header


def hand_bodies(model: mujoco.MjModel) -> list[int]:
    """The gripper: the body named ``hand`` (after any prefix, "panda/hand") and every body under it."""
    names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b) or "" for b in range(model.nbody)]
    roots = {b for b, name in enumerate(names) if name.rsplit("/", 1)[-1] == "hand"}
    out = []
    for body in range(model.nbody):
        up = body
        while up and up not in roots:
            up = int(model.body_parentid[up])
        if up in roots:
            out.append(body)
    return out


def export_scene(model: mujoco.MjModel) -> bytes:
    """The scene payload (uncompressed) for ``model``."""
    data = _Data()
    header = json.dumps(scene_header(model, data), separators=(",", ":")).encode()
    header += b" " * (-len(header) % 4)
    return MAGIC + struct.pack("<II", FORMAT, len(header)) + header + b"".join(data.parts)


def read_scene(payload: bytes) -> tuple[dict, bytes]:
    """The header and data section of a payload (the page's parser, in Python: for tests and tools)."""
    if payload[:4] != MAGIC:
        raise ValueError("not a lilac scene payload")
    version, size = struct.unpack("<II", payload[4:12])
    if version != FORMAT:
        raise ValueError(f"scene format {version}, expected {FORMAT}")
    return json.loads(payload[12 : 12 + size]), payload[12 + size :]


def gzip_scene(model: mujoco.MjModel) -> bytes:
    return gzip.compress(export_scene(model), compresslevel=6, mtime=0)
