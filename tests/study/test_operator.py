"""The simulated operator's hand (stick, button) and its choice of correction."""

import typing
from dataclasses import replace

import numpy as np
import pytest

from lilac.phrases.heldout import paraphrases
from lilac.phrases.training import training_utterances
from lilac.study.corrections import candidates, choose, compounds, direction
from lilac.study.operator import PRESETS, OperatorConfig, PresetName, SimulatedOperator, fit, preset, seen_lack, silent

SCALE = np.array([0.01, 0.01, 0.01, 0.02, 0.02, 0.02])
BASES = np.eye(6)[:, :2]  # a space that moves x and y only


def operator(**overrides) -> SimulatedOperator:
    config = OperatorConfig(**{**PRESETS["perfect"].__dict__, **overrides})
    return SimulatedOperator("clean-trash", seed=1, config=config, speaks=False)


def test_fit_is_the_cosine_to_the_projection():
    assert fit(np.array([1.0, 1.0, 0, 0, 0, 0]), BASES) == pytest.approx(1.0)
    assert fit(np.array([0, 0, 1.0, 0, 0, 0]), BASES) == pytest.approx(0.0)
    assert fit(np.array([1.0, 0, 1.0, 0, 0, 0]), BASES) == pytest.approx(np.sqrt(0.5))


def test_perfect_stick_is_the_projection_in_the_unit_disc():
    person = operator()
    z = person.stick(np.array([0.3, -0.2, 5.0, 0, 0, 0]), BASES, np.array([1.0, 1.0]))
    np.testing.assert_allclose(z, [0.3, -0.2], atol=1e-6)
    z = person.stick(np.array([3.0, 4.0, 0, 0, 0, 0]), BASES, np.array([1.0, 1.0]))
    np.testing.assert_allclose(z, [0.6, 0.8], atol=1e-6)  # full deflection, same direction


def test_lag_deadband_and_signal_dependent_noise():
    person = operator(lag_ticks=2, deadband=0.1)
    wants = [np.array([v, 0, 0, 0, 0, 0]) for v in (0.5, 0.6, 0.7, 0.05)]
    zs = [person.stick(w, BASES, np.ones(2)) for w in wants]
    assert zs[0][0] == pytest.approx(0.5) and zs[2][0] == pytest.approx(0.5) and zs[3][0] == pytest.approx(0.6)
    still = operator(deadband=0.1)
    assert np.all(still.stick(np.array([0.05, 0, 0, 0, 0, 0]), BASES, np.ones(2)) == 0)
    noisy = operator(noise=0.3)
    assert np.all(noisy.stick(np.zeros(6), BASES, np.ones(2)) == 0)  # a hand let go has no tremor
    z = noisy.stick(np.array([0.5, 0, 0, 0, 0, 0]), BASES, np.ones(2))
    assert not np.allclose(z, [0.5, 0.0])


def test_button_is_pressed_only_if_the_call_persists():
    person = operator(gripper_delay_ticks=2)
    assert [person.button(1) for _ in range(4)] == [0, 0, 1, 1]
    person = operator(gripper_delay_ticks=2)
    assert [person.button(g) for g in (1, 1, -1, -1, -1)] == [0, 0, 0, 0, -1]  # a changed mind is not pressed


def test_presets_bracket_the_default():
    perfect, default, sloppy = preset("perfect"), preset("default"), preset("sloppy")
    for field in ("noise", "lag_ticks", "deadband", "overshoot_probability", "gripper_delay_ticks", "speak_ticks"):
        assert getattr(perfect, field) <= getattr(default, field) <= getattr(sloppy, field)
    with pytest.raises(ValueError, match="unknown operator preset"):
        preset("heroic")
    assert set(typing.get_args(PresetName)) == set(PRESETS)  # the command line offers every preset


def test_correction_choice_names_the_missing_direction_in_held_out_words(sim):
    sim.reset(5)
    right = choose(sim, np.array([0, -1.0, 0, 0, 0, 0]), np.array([0, -1.0, 0, 0, 0, 0]), SCALE)
    assert right.meaning == "right" and right.opposite == "left"
    tilt = choose(sim, np.array([0, 0, 0, 0, -2.0, 0.1]), np.array([1.0, 0, 0, 0, -2.0, 0.1]), SCALE)
    assert tilt.meaning == "tilt down"
    assert choose(sim, np.zeros(6), np.ones(6), SCALE) is None
    training = {text for text, _ in training_utterances()}
    held_out = {p.text for p in paraphrases("test")}
    for candidate, heading in candidates(sim, SCALE):
        assert set(candidate.phrasings) <= held_out and not set(candidate.phrasings) & training
        assert np.linalg.norm(heading) == pytest.approx(1.0)


def test_a_referent_is_named_only_when_heading_for_it(sim):
    sim.reset(5)
    tcp = sim.tcp_pose()[0]
    bin_point = sim.position("trash_bin") + np.array([0.0, 0.0, 0.22])
    towards_bin = np.concatenate([(bin_point - tcp) / SCALE[:3], np.zeros(3)])
    chosen = choose(sim, towards_bin, towards_bin, SCALE)
    assert chosen.kind == "referential" and chosen.meaning == "bin"
    away = -towards_bin
    assert choose(sim, towards_bin, away, SCALE).kind == "directional"
    assert choose(sim, towards_bin, towards_bin, SCALE, exclude=frozenset({"bin"})).meaning != "bin"


def test_a_hand_turning_in_place_is_making_progress():
    from lilac.world.rotations import exp_map

    watch = operator().watch
    here = np.array([0.4, 0.0, 0.3])
    for angle in np.linspace(0.0, 0.3, watch.path.maxlen):  # turning the book upright, say
        watch.see((here, exp_map(np.array([0.0, angle, 0.0]))), "turn upright", 0.1)
    assert not watch.stalled
    for _ in range(watch.path.maxlen):
        watch.see((here, np.eye(3)), "turn upright", 0.1)
    assert watch.stalled


def stick(bases: np.ndarray) -> np.ndarray:
    """A full push's motion per tick on each direction of ``bases``, as ``stick_motion`` gives it."""
    return bases * SCALE[:, None]


def test_the_page_shows_the_move_and_the_turn_a_space_lacks_each_by_its_own_arrows():
    turning = np.zeros((6, 2))
    turning[0, 0] = turning[1, 1] = turning[4, 0] = 1.0  # the first axis moves x and tilts as it goes
    turning /= np.linalg.norm(turning, axis=0)
    want = np.array([1.0, 0, 0, 0, 0, 0])
    seen, missing = seen_lack(want, stick(turning), SCALE, 10.0)
    assert fit(want, turning) < 0.75 and seen == pytest.approx(1.0) and np.allclose(missing, 0)
    seen, missing = seen_lack(np.array([0.5, 0, 1.0, 0, 0, 0]), stick(BASES), SCALE, 10.0)
    assert seen == pytest.approx(0.5 / np.sqrt(1.25)) and np.allclose(missing, [0, 0, 1.0, 0, 0, 0])
    # Mostly a turn: judged by the curved arrows. This space draws none, so none of the turn is there.
    tilt = np.array([0.2, 0, 0, 0, 1.0, 0])
    seen, missing = seen_lack(tilt, stick(BASES), SCALE, 10.0)
    assert seen == 0.0 and np.allclose(missing, [0, 0, 0, 0, 1.0, 0])
    seen, missing = seen_lack(tilt, stick(turning), SCALE, 10.0)
    assert seen == pytest.approx(1.0) and np.allclose(missing, 0)
    # A turn too small for the page to draw an arc (under 0.03 rad in 5 s of a full push) is not seen.
    faint = turning.copy()
    faint[4, 0] = 0.02 / (5 * 10 * SCALE[4])
    seen, _ = seen_lack(tilt, stick(faint), SCALE, 10.0)
    assert seen == 0.0


def test_a_noisy_choice_says_a_helpful_correction_not_always_the_best(sim):
    sim.reset(5)
    residual = np.array([0.8, -1.0, 0, 0, 0, 0])  # more right than forward
    lowering = np.array([0, 0, -1.0, 0, 0, 0])  # heading for no referent: directions only
    best = choose(sim, residual, lowering, SCALE)
    rng = np.random.default_rng(0)
    said = [choose(sim, residual, lowering, SCALE, temperature=0.2, rng=rng).meaning for _ in range(200)]
    assert best.meaning == "right" and said.count("right") > 100 and "forward" in said
    assert set(said) <= {"right", "forward"}  # never one that does not explain the residual at all


def test_compound_corrections_lie_outside_the_training_vocabulary(sim):
    sim.reset(5)
    training = {text for text, _ in training_utterances()}
    assert compounds() and all(not set(c.phrasings) & training for c in compounds())
    down_left = np.array([0, 1.0, -1.0, 0, 0, 0])  # +y is the robot's left
    chosen = choose(sim, down_left, down_left, SCALE, compound=True)
    assert chosen.kind == "compound" and set(chosen.parts) == {"down", "left"}
    np.testing.assert_allclose(direction(sim, chosen, SCALE), down_left / np.sqrt(2))
    assert choose(sim, down_left, down_left, SCALE).kind == "directional"


def test_each_rule_of_the_way_out_has_a_preset_without_it_alone():
    default = preset("default")
    assert (preset("blind-to-drift").notice_drift, preset("blind-to-drift").escape) == (False, True)
    assert (preset("no-way-out").notice_drift, preset("no-way-out").escape) == (True, False)
    realistic = preset("realistic")
    assert realistic.fit_from_arrows and realistic.choice_temperature > 0 and realistic.compound_corrections
    assert silent(realistic) == silent(default) != silent(preset("no-way-out"))  # the same hand, other words
    assert silent(replace(default, stuck_radius=0.1)) != silent(default)  # the way out backs off by it


@pytest.mark.parametrize("pop_when_done", [True, False])
def test_a_finished_correction_is_popped_at_once_unless_it_serves_a_stuck_one_after_the_cooldown(
    sim, tiny_run, encoder, pop_when_done
):
    from lilac.runtime.policy import Policy
    from lilac.study.episode import instruct
    from lilac.study.operator import POP

    sim.reset(5)
    policy = Policy.load(tiny_run, encoder=encoder)
    config = replace(PRESETS["default"], pop_when_done=pop_when_done)
    right_wanted = np.array([0, -1.0, 0, 0, 0, 0])
    lift_wanted = np.array([0, 0, 1.0, 0, 0, 0])  # the hand got there; now it wants what "right" never asked for

    def pops_after(want: np.ndarray, seen: float, trouble: str | None = None) -> int | None:
        """Ticks from saying "right" to popping it, the hand wanting ``want`` with a fit ``seen`` throughout."""
        person = SimulatedOperator("clean-trash", seed=1, config=config, speaks=True)
        instruct(policy, "clean-trash", 1)
        assert person._say(policy, choose(sim, right_wanted, right_wanted, SCALE)) == [policy.current.text]
        for tick in range(1, 3 * config.cooldown_ticks):
            person.watch.see(sim.tcp_pose(), "approach", 0.1)  # the hand stays where it is
            if person._speak(sim, policy, want, seen, np.zeros(6), trouble) == [POP]:
                return tick
        return None

    after_cooldown = config.cooldown_ticks + config.patience_ticks
    assert pops_after(lift_wanted, seen=0.2) == (config.patience_ticks if pop_when_done else after_cooldown)
    assert pops_after(lift_wanted, seen=0.9) == (None if pop_when_done else after_cooldown)
    assert pops_after(right_wanted, seen=0.2, trouble="stall") == config.cooldown_ticks + 1  # the space gets its try
