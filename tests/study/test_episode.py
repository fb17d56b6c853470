"""One study episode, and the held-out scenes of the protocol."""

import shutil

import pytest

from lilac.phrases.heldout import paraphrases
from lilac.phrases.training import training_utterances
from lilac.runtime.policy import Policy
from lilac.study.config import StudyConfig, conditions, study_seeds
from lilac.study.episode import Condition, instruction_phrasings, run_episode
from lilac.study.operator import POP, REVERSE, UNDO, preset
from lilac.study.trace import rounded
from lilac.world.tasks import SUBTASKS, get_task


@pytest.fixture()
def lilac(tiny_runs, encoder):
    return Policy.load(tiny_runs / "lilac", encoder=encoder)


def test_a_lilac_episode_is_judged_by_the_world_and_spoken_in_held_out_words(lilac, robot):
    condition = Condition("lilac", "lilac", corrections=True)
    record = run_episode(robot, lilac, condition, "open-drawer", 11, preset("default"), max_seconds=6.0)
    assert set(record.subtasks) == set(SUBTASKS) and 1 <= record.steps <= 60
    assert len(record.ee_path) == record.steps + 1
    assert record.object_end == rounded(robot.sim.position(get_task("open-drawer").object_body))
    assert record.instruction in {p.text for p in paraphrases("test", "instruction")}
    held_out = {p.text for p in paraphrases("test")}
    training = {text for text, _ in training_utterances()}
    for _, words in record.utterances:
        assert words in held_out | {POP, UNDO, REVERSE} and words not in training
    assert 0 <= record.correction_ticks <= record.steps
    assert record.corrections <= preset("default").max_corrections
    again = run_episode(robot, lilac, condition, "open-drawer", 11, preset("default"), max_seconds=6.0)
    assert again.as_dict() == record.as_dict()  # the same scene and operator: the same episode


def test_the_operator_only_speaks_when_the_condition_allows(lilac, robot):
    record = run_episode(robot, lilac, Condition("lila", "lilac"), "clean-trash", 12, preset("sloppy"), max_seconds=4.0)
    assert record.utterances == [] and record.corrections == 0 and record.correction_ticks == 0


@pytest.mark.skipif(shutil.which("espeak-ng") is None, reason="espeak-ng is not installed")
def test_a_spoken_episode_hears_the_corrections_through_speech(lilac, robot, transcriber):
    condition = Condition("lilac-spoken", "lilac", corrections=True, spoken=True)
    record = run_episode(robot, lilac, condition, "open-drawer", 11, preset("sloppy"), 6.0, transcriber=transcriber)
    said = [words for _, words in record.utterances if words != POP]
    assert said and 0 <= record.misheard <= len(said)  # the operator said something; some of it maybe misheard
    again = run_episode(robot, lilac, condition, "open-drawer", 11, preset("sloppy"), 6.0, transcriber=transcriber)
    assert again.as_dict() == record.as_dict()  # the voices and noise come from the seed


def test_instructions_are_held_out_first():
    phrasings = instruction_phrasings("water-plant", seed=3)
    assert {p.text for p in paraphrases("test", "instruction") if p.meaning == "water-plant"} == set(phrasings[:-1])
    assert phrasings[-1] not in {p.text for p in paraphrases("test", "instruction")}


def test_study_scenes_avoid_every_training_scene():
    config = StudyConfig(episodes=5, tasks=("open-drawer", "insert-book"))
    seeds = study_seeds(config, used=set())
    taken = {seeds["open-drawer"][1], seeds["insert-book"][3]}
    again = study_seeds(config, used=taken)
    assert again == study_seeds(config, used=taken)  # deterministic
    for task in config.tasks:
        assert len(set(again[task])) == 5 and not set(again[task]) & taken
    assert again["open-drawer"][0] == seeds["open-drawer"][0]  # untouched scenes stay


def test_conditions_and_their_errors():
    names = [
        c.name for c in conditions(StudyConfig(ablations=("no-retrieval", "no-gating", "demos", "presets", "spoken")))
    ]
    assert names[:3] == ["imitation", "lila", "lilac"]
    assert {
        "lilac-no-retrieval",
        "lilac-no-gating",
        "lilac-5demos",
        "lilac-20demos",
        "lilac-sloppy",
        "lilac-spoken",
    } <= set(names)
    with pytest.raises(ValueError, match="unknown task"):
        conditions(StudyConfig(tasks=("make-coffee",)))


def test_the_presets_ablation_runs_lila_under_every_preset_whose_hand_differs():
    from lilac.study.results import comparisons

    chosen = conditions(StudyConfig(conditions=("lila", "lilac"), ablations=("presets",)))
    names = [c.name for c in chosen]
    expected = {"lilac-realistic", "lilac-blind-to-drift", "lilac-no-way-out", "lila-no-way-out", "lila-sloppy"}
    assert expected <= set(names)
    assert "lila-realistic" not in names  # its changes are to the words, and LILA's operator says none
    assert all(not c.corrections for c in chosen if c.model == "lila")
    assert ("lila", "lila-no-way-out") in comparisons(names) and ("lilac", "lilac-realistic") in comparisons(names)
    without_lila = [c.name for c in conditions(StudyConfig(conditions=("lilac",), ablations=("presets",)))]
    assert not [name for name in without_lila if name.startswith("lila-")]


def test_the_operator_pops_a_correction_it_does_not_want_without_looking_at_other_spaces(lilac, sim):
    from lilac.study.operator import OperatorConfig, SimulatedOperator

    sim.reset(21)
    assert lilac.say("throw the paper in the bin").accepted
    person = SimulatedOperator("clean-trash", 21, OperatorConfig(max_corrections=0), speaks=True)
    asked = []
    bases = lilac.bases
    lilac.bases = lambda state, utterance=None: asked.append(utterance) or bases(state, utterance)
    try:
        assert lilac.say("move up").accepted and lilac.stack  # a correction the operator did not ask for
        said = [words for _ in range(12) for words in person.decide(sim, lilac).said]
    finally:
        del lilac.bases
    assert said == [POP] and not lilac.stack  # popped, although its budget is spent (pops are free)
    assert set(asked) == {None}  # only ever the space in force


def test_a_referent_means_the_object_on_the_desk(sim):
    import numpy as np

    from lilac.study.corrections import candidates

    sim.reset(5)
    scale = np.array([0.01, 0.01, 0.01, 0.02, 0.02, 0.02])
    towards = {c.meaning: d for c, d in candidates(sim, scale) if c.kind == "referential"}
    offset = (sim.position("trash_bin") - sim.tcp_pose()[0])[:2] / scale[:2]
    np.testing.assert_allclose(towards["bin"][:2], offset / np.linalg.norm(offset))
    assert np.all(towards["bin"][2:] == 0)  # not the generator's point 22 cm above the bin
    named = {c.meaning for c, _ in candidates(sim, scale, task="clean-trash") if c.kind == "referential"}
    assert named <= {"paper", "bin"}  # only what the task is about, not whatever lies ahead


def test_the_operator_does_not_repeat_a_correction_that_got_the_hand_stuck(lilac, sim):
    from lilac.study.operator import OperatorConfig, SimulatedOperator

    sim.reset(21)  # never stepped: whatever the operator says, the hand stays where it is
    person = SimulatedOperator("clean-trash", 21, OperatorConfig(max_corrections=20), speaks=True)
    assert lilac.say("throw the paper in the bin").accepted
    said, say = [], person._say

    def saying(policy, intent):
        said.append((intent.meaning, set(person._stuck)))  # what it says, and what had got it stuck by then
        return say(policy, intent)

    person._say = saying
    for _ in range(300):
        person.decide(sim, lilac)
    assert len(person._stuck) >= 2
    assert all(meaning not in stuck for meaning, stuck in said), said
