import shutil

import numpy as np
import pytest

from lilac.runtime.policy import Policy
from lilac.training.run import RunError
from lilac.world.sim import state_names


@pytest.fixture()
def policy(tiny_run, encoder):
    return Policy.load(tiny_run, encoder=encoder)


def test_stack_push_pop_and_actions(policy, sim):
    sim.reset(2)
    state = sim.state()
    with pytest.raises(RunError, match="no instruction"):
        policy.act(state, [0.5, 0.0])
    assert policy.set_instruction("open the drawer").accepted
    base = policy.act(state, [1.0, 0.0])
    assert base.shape == (7,) and base[6] == 0.0 and np.abs(base[:6]).max() > 0
    np.testing.assert_array_equal(policy.act(state, [0.0, 0.0]), np.zeros(7))
    b = policy.bases(state)
    np.testing.assert_allclose(b.T @ b, np.eye(2), atol=1e-5)
    match = policy.push("a bit to the left")
    assert match.accepted and policy.current is match
    assert not np.allclose(policy.act(state, [1.0, 0.0]), base)
    correction = policy.bases(state)  # the paper's correction space: two free, orthonormal columns
    np.testing.assert_allclose(correction.T @ correction, np.eye(2), atol=1e-5)
    assert not np.allclose(correction, b)
    np.testing.assert_allclose(policy.bases(state, policy.instruction), b)  # the instruction's space asked for
    assert not policy.push("what's the weather like").accepted and len(policy.stack) == 1
    policy.pop()
    np.testing.assert_allclose(policy.act(state, [1.0, 0.0]), base)
    with pytest.raises(ValueError, match="finite"):
        policy.act(state, [np.nan, 0.0])


def test_a_loaded_policy_computes_on_one_thread_per_library(policy):
    import torch
    from threadpoolctl import threadpool_info

    blas = [pool for pool in threadpool_info() if pool["user_api"] == "blas"]
    assert torch.get_num_threads() == 1 and blas and all(pool["num_threads"] == 1 for pool in blas)


def test_checkpoint_round_trip_gives_identical_outputs(tiny_run, encoder, sim):
    sim.reset(4)
    state = sim.state()
    outputs = []
    for _ in range(2):
        p = Policy.load(tiny_run, encoder=encoder)
        p.set_instruction("throw the paper in the bin")
        outputs.append(p.act(state, [0.3, -0.7]))
    np.testing.assert_array_equal(outputs[0], outputs[1])


def test_corrupted_or_mismatched_runs_are_refused(tiny_run, encoder, tmp_path):
    bad = tmp_path / "bad"
    shutil.copytree(tiny_run, bad)
    weights = bad / "model.safetensors"
    data = bytearray(weights.read_bytes())
    data[-10] ^= 0xFF
    weights.write_bytes(bytes(data))
    with pytest.raises(RunError, match="model.safetensors: corrupted"):
        Policy.load(bad, encoder=encoder)
    shutil.copy(tiny_run / "model.safetensors", weights)
    (bad / "config.json").write_text("{oops")
    with pytest.raises(RunError, match="config.json: corrupted"):
        Policy.load(bad, encoder=encoder)
    other_world = tuple(n for n in state_names() if not n.startswith("book_"))  # a desk without the book
    with pytest.raises(RunError, match="a state this world does not have \\(book_x, book_y, book_z of its 56"):
        Policy.load(tiny_run, encoder=encoder, state_names=other_world)
    with pytest.raises(RunError, match="not a run directory"):
        Policy.load(tmp_path / "nowhere", encoder=encoder)


def test_say_executes_dialogue_acts(policy):
    assert not policy.say("a bit to the left").accepted  # nothing to correct yet
    assert policy.say("open the drawer").act == "instruction"
    assert not policy.say("undo that").accepted  # nothing to undo
    pushed = policy.say("no, to the right")
    assert pushed.act == "correction" and policy.current.meaning == "right"
    reversed_ = policy.say("no, the other way")
    assert reversed_.act == "reverse" and policy.current.meaning == "left" and len(policy.stack) == 1
    other = next(e for e in policy.index.exemplars if e.kind == "directional" and e.meaning not in ("left", "right"))
    policy.say(other.text)
    assert [m.meaning for m in policy.stack] == ["left", other.meaning]
    assert policy.say("undo that").accepted and [m.meaning for m in policy.stack] == ["left"]
    assert policy.say("start over").accepted and policy.stack == []
    assert policy.say("stop").act == "stop"
    assert not policy.say("x" * 10_000).accepted and policy.instruction.meaning == "open-drawer"


def test_without_retrieval_the_model_sees_the_words_said(tiny_run, encoder, sim):
    sim.reset(3)
    state = sim.state()
    spaces = []
    for retrieval in (True, False):
        p = Policy.load(tiny_run, encoder=encoder, retrieval=retrieval)
        p.set_instruction("could you bin that scrap of paper")  # a held-out paraphrase
        spaces.append(p.bases(state))
    assert not np.allclose(spaces[0], spaces[1])


def test_wrong_or_non_finite_states_are_refused_by_name(policy, tiny_runs, encoder, sim):
    policy.set_instruction(next(e.text for e in policy.index.exemplars if e.kind == "instruction"))
    with pytest.raises(ValueError, match=rf"state_dim {len(state_names())} .*got shape \(10,\)"):
        policy.act(np.zeros(10), z=[0.5, 0.0])
    state = sim.state().copy()
    state[3] = np.nan
    with pytest.raises(ValueError, match=f"NaN or infinite values: {state_names()[3]}"):
        policy.act(state, z=[0.5, 0.0])
    imitation = Policy.load(tiny_runs / "imitation", encoder=encoder)
    imitation.set_instruction(policy.instruction.text)
    with pytest.raises(ValueError, match="history"):
        imitation.act(np.stack([sim.state()[:10]] * 3))


def test_a_lila_run_refuses_corrections_as_the_app_does(tiny_runs, encoder):
    lila = Policy.load(tiny_runs / "lila", encoder=encoder)
    lila.set_instruction(next(e.text for e in lila.index.exemplars if e.kind == "instruction"))
    correction = next(e.text for e in lila.index.exemplars if e.kind == "directional")
    match = lila.push(correction)
    assert not match.accepted and not lila.stack and "takes no corrections" in match.reason
    assert not lila.say(correction).accepted and not lila.stack
    lila.takes_corrections = True  # the study's no-gating ablation: the ungated model, corrected
    assert lila.push(correction).accepted and len(lila.stack) == 1
