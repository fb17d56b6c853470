from pathlib import Path

import mujoco
import numpy as np

from lilac.world.objects import MARBLES
from lilac.world.sim import ORIENTED_OBJECTS, STATE_OBJECTS, state_names

FREE = ("paper_ball", "blue_marker", "red_marker", "book", "shelf_book", "yellow_cup", "green_cup", *MARBLES)
# Resting contacts that belong to the scene: marbles lie in the cup and on each other.
ALLOWED = {frozenset(("yellow_cup", m)) for m in MARBLES} | {frozenset((a, b)) for a in MARBLES for b in MARBLES}


def test_state_names_are_unique_and_match_the_state(sim):
    names = state_names()
    axes = sum(len(a) for a in ORIENTED_OBJECTS.values())
    assert len(names) == len(set(names)) == 7 + 3 + 3 + 1 + 3 * len(STATE_OBJECTS) + 3 * axes
    sim.reset(0)
    assert sim.state().shape == (len(names),)
    assert names[:3] == ("joint1", "joint2", "joint3") and names[14:17] == (
        "paper_ball_x",
        "paper_ball_y",
        "paper_ball_z",
    )


def test_the_state_shows_how_a_free_object_is_turned(sim):
    names = state_names()
    sim.reset(0)
    adr = sim.model.joint("book").qposadr[0]

    def axes_after(quat):
        sim.data.qpos[adr + 3 : adr + 7] = quat
        mujoco.mj_kinematics(sim.model, sim.data)
        state = dict(zip(names, sim.state(), strict=True))
        return [[state[f"book_{a}axis_{c}"] for c in "xyz"] for a in "xy"]

    h = np.sqrt(0.5)
    # Flat, turned -90 degrees about z (as it starts): its width (x) along -y, its height (y) along +x.
    np.testing.assert_allclose(axes_after([h, 0, 0, -h]), [[0, -1, 0], [1, 0, 0]], atol=1e-9)
    # Then stood on its spine edge (a further +90 degrees about the base's x): the width points down.
    stood = np.zeros(4)
    mujoco.mju_mulQuat(stood, np.array([h, h, 0, 0]), np.array([h, 0, 0, -h]))
    np.testing.assert_allclose(axes_after(stood), [[0, 0, -1], [1, 0, 0]], atol=1e-9)
    cup = dict(zip(names, sim.state(), strict=True))
    assert abs(cup["yellow_cup_zaxis_z"] - 1) < 0.01  # a cup at rest stands upright


def test_reset_is_deterministic_and_seeds_differ(sim):
    sim.reset(7)
    first = sim.state()
    sim.reset(8)
    other = sim.state()
    sim.reset(7)
    np.testing.assert_array_equal(sim.state(), first)
    assert np.abs(other - first).max() > 1e-3


def test_randomised_scenes_start_at_rest_without_objects_overlapping(sim):
    for seed in range(12):
        sim.reset(seed)
        m, d = sim.model, sim.data
        free_ids = {m.body(n).id: n for n in FREE}
        for i in range(d.ncon):
            b1, b2 = m.geom_bodyid[d.contact[i].geom1], m.geom_bodyid[d.contact[i].geom2]
            if b1 in free_ids and b2 in free_ids:
                pair = frozenset((free_ids[b1], free_ids[b2]))
                assert pair in ALLOWED, f"seed {seed}: {sorted(pair)} touch at reset"
        speeds = [np.linalg.norm(d.body(n).cvel) for n in FREE]
        assert max(speeds) < 0.05, f"seed {seed}: something still moves after settling"
        for name in ("blue_marker", "red_marker", "yellow_cup", "green_cup", "shelf_book"):
            assert sim.rotation(name)[2, 2] > 0.99, f"seed {seed}: {name} fell over"


def test_fixtures_move_with_the_seed_in_physics_and_state(sim):
    """Fixtures are static bodies: with island sleeping their poses are computed at mj_resetData only,
    so reset must move them before it (else they silently stay at their nominal place)."""
    from lilac.world.sim import _FIXTURES

    seen = {}
    for seed in range(4):
        sim.reset(seed)
        for name in _FIXTURES:
            body = sim.model.body(name).id
            np.testing.assert_allclose(sim.data.xpos[body], sim.model.body_pos[body], atol=1e-9)
            geom = int(np.flatnonzero(sim.model.geom_bodyid == body)[0])
            seen.setdefault(name, []).append(sim.data.geom_xpos[geom][:2].copy())
    for name, positions in seen.items():
        assert np.ptp(np.array(positions), axis=0).max() > 1e-3, f"{name} never moves"
    names = state_names()
    sim.reset(5)
    first = sim.state()
    sim.reset(6)
    moved = np.abs(sim.state() - first) > 1e-4
    assert moved[names.index("trash_bin_x")] and moved[names.index("bowl_y")]


def test_marbles_wedged_in_a_cup_tipped_past_horizontal_fall_out(sim):
    """The end of a study episode (LILAC, water-plant, scene 2048911533) under the earlier marble
    friction: the cup held at 113 degrees for 25 s with all six marbles wedged across it. Glass must
    not hold like that; with the shipped friction they leave within 2 s (before: all six stayed)."""
    saved = np.load(Path(__file__).parent / "data" / "marble_wedge.npz")
    sim.reset(int(saved["scene_seed"]))
    snap = sim.snapshot()
    snap["physics"], snap["body_pos"] = saved["physics"], saved["body_pos"]
    snap["controller"] = (saved["q_target"], saved["target_pos"], saved["target_rot"], float(saved["grip_target"]))
    sim.restore(snap)

    def in_cup() -> int:
        return int(np.sum(np.linalg.norm(sim.marble_positions() - sim.position("yellow_cup"), axis=1) < 0.12))

    up = sim.rotation("yellow_cup")[:, 2]
    assert np.degrees(np.arccos(up[2])) > 110 and in_cup() == len(MARBLES)
    for _ in range(20):
        sim.step(np.zeros(7))
    assert in_cup() == 0
