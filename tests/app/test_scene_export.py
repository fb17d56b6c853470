"""The scene the page draws: the export of the MuJoCo model, the poses per tick, the meshes, the views."""

import mujoco
import numpy as np
import pytest

from lilac.app.meshes import MAX_TRIANGLES, NORMAL_STEPS, draw_mesh, weld
from lilac.app.scene import VIEWS, Mirror, export_scene, pose_message, read_scene
from lilac.language.viewpoint import direction, to_robot, yaw_of_view
from lilac.world.safety import SafetyLimits


def test_the_export_describes_every_drawn_geom_and_mesh(sim):
    header, data = read_scene(export_scene(sim.model))
    assert len(header["bodies"]) == sim.model.nbody
    assert len(header["geoms"]) > 50 and all(0 <= g["body"] < sim.model.nbody for g in header["geoms"])
    assert {"operator", "side", "top", "across"} <= set(header["views"]) and header["lights"]
    hand = [header["bodies"][b] for b in header["hand_bodies"]]  # what the view keeps in sight
    assert {"panda/hand", "panda/left_finger", "panda/right_finger"} <= set(hand) and "panda/link7" not in hand
    for mesh in header["meshes"]:
        (p_at, p_n), (n_at, n_n), (i_at, i_n) = mesh["positions"], mesh["normals"], mesh["indices"]
        positions = np.frombuffer(data, np.float32, p_n, p_at).reshape(-1, 3)
        normals = np.frombuffer(data, np.int8, n_n, n_at).reshape(-1, 3).astype(float) / NORMAL_STEPS
        indices = np.frombuffer(data, np.dtype(mesh["index_type"]), i_n, i_at)
        assert p_n == n_n and i_n % 3 == 0 and i_n // 3 <= MAX_TRIANGLES
        assert indices.max() < len(positions) and np.allclose(np.linalg.norm(normals, axis=1), 1, atol=0.02)
    with pytest.raises(ValueError, match="not a lilac scene"):
        read_scene(b"JPEG" + bytes(20))


def test_poses_follow_the_robot_and_a_moved_fixture(sim, robot):
    sim.reset(seed=1)
    for _ in range(5):
        sim.step(np.array([0.3, -0.2, 0.1, 0, 0, 0, 0]))
    mirror = Mirror(robot)
    mirror.capture()
    poses = mirror.poses()
    mujoco.mj_kinematics(sim.model, sim.data)  # the sim's own poses are from before its last substep
    assert np.allclose(poses[:, :3], sim.data.xpos, atol=1e-9) and np.allclose(poses[:, 3:], sim.data.xquat)
    message = pose_message(poses, robot.tcp_pose(), 12.5)
    assert len(message["bodies"]) == 7 * sim.model.nbody and np.allclose(
        message["tcp"][:3], robot.tcp_pose()[0], atol=1e-4
    )
    fixed = next(
        b for b in range(1, sim.model.nbody) if sim.model.body_parentid[b] == 0 and sim.model.body_jntnum[b] == 0
    )
    sim.model.body_pos[fixed] += [0.0, 0.05, 0.0]  # as a reset moves the desk's furniture
    try:
        mirror.capture()
        assert np.isclose(mirror.poses()[fixed, 1] - poses[fixed, 1], 0.05)
    finally:
        sim.model.body_pos[fixed] -= [0.0, 0.05, 0.0]


def test_meshes_are_welded_and_creased():
    corners = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], dtype=np.float32)
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    faces = np.array([t for a, b, c, d in quads for t in ((a, b, c), (a, c, d))])
    split = corners[faces.reshape(-1)]  # as MuJoCo keeps them: three vertices per face
    positions, triangles = weld(split, np.arange(len(split)).reshape(-1, 3))
    assert len(positions) == 8 and len(triangles) == 12
    positions, normals, triangles = draw_mesh(split, np.arange(len(split)).reshape(-1, 3))
    assert len(positions) == 24  # every corner of a cube has three sharp normals
    assert np.all(np.sort(np.abs(normals), axis=1) == [0, 0, NORMAL_STEPS])
    lat, lon = np.meshgrid(np.linspace(0.1, np.pi - 0.1, 60), np.linspace(0, 2 * np.pi, 80, endpoint=False))
    ball = np.stack([np.sin(lat) * np.cos(lon), np.sin(lat) * np.sin(lon), np.cos(lat)], -1).reshape(-1, 3)
    grid = np.arange(80 * 60).reshape(80, 60)
    a, b, c, d = grid[:, :-1], np.roll(grid, -1, 0)[:, :-1], np.roll(grid, -1, 0)[:, 1:], grid[:, 1:]
    sphere = np.concatenate([np.stack([a, c, b], -1).reshape(-1, 3), np.stack([a, d, c], -1).reshape(-1, 3)])
    positions, normals, triangles = draw_mesh(ball.astype(np.float32), sphere)
    assert len(sphere) > MAX_TRIANGLES >= len(triangles) > 0.8 * MAX_TRIANGLES
    outward = np.einsum("ij,ij->i", normals / NORMAL_STEPS, positions / np.linalg.norm(positions, axis=1)[:, None])
    assert np.percentile(outward, 1) > 0.95  # smooth: the normals are the sphere's (its cut rims aside)


PAGE_VIEW_ASPECT = 975 / 727  # the 3D view's pane on a 1366x768 page
HAND_HEIGHT = 0.10  # the hand's body above its TCP


def camera_axes(view) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The preset camera's forward, screen-right and screen-up directions, as three.js aims it (up = +z)."""
    forward = np.subtract(view.target, view.position)
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, [0, 0, 1])
    right /= np.linalg.norm(right)
    return forward, right, np.cross(right, forward)


def on_screen(view, point) -> np.ndarray:
    """Where ``point`` lands in ``view``'s picture: -1..1 across and up."""
    forward, right, up = camera_axes(view)
    ray = np.subtract(point, view.position)
    half = np.tan(np.radians(view.fov) / 2)
    return np.array([ray @ right / (half * PAGE_VIEW_ASPECT), ray @ up / half]) / (ray @ forward)


@pytest.mark.parametrize("name", sorted(VIEWS))
def test_left_in_a_correction_is_the_screens_left_in_every_preset(name):
    view = VIEWS[name]
    _, right, _ = camera_axes(view)
    yaw = yaw_of_view(view.position, view.target)
    for word, sign in (("left", -1), ("right", 1)):
        assert sign * direction(word, yaw)[:3] @ right > 0.99
        nearest = direction(to_robot(word, yaw), 0.0)[:3]  # the robot's primitive it is read as
        assert sign * nearest @ right > 0.7, f"{word} from the {name} view is read as {to_robot(word, yaw)}"


@pytest.mark.parametrize("name", sorted(VIEWS))
def test_a_hand_raised_to_the_workspace_top_stays_whole_in_every_preset(name):
    """Over the tasks' part of the desk, a hand lifted as high as the safety box lets it go is in
    the picture from its fingertips to the top of its body."""
    top = SafetyLimits().workspace_high[2]
    for x in np.linspace(0.3, 0.8, 11):
        for y in np.linspace(-0.45, 0.45, 10):
            for z in (top, top + HAND_HEIGHT):
                where = f"({x:.2f}, {y:.2f}, {z:.2f})"
                assert np.abs(on_screen(VIEWS[name], (x, y, z))).max() < 1.0, f"{where} off the {name} view"
