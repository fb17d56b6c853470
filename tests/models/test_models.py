import pytest
import torch

from lilac.models.config import ModelConfig
from lilac.models.imitation import ImitationPolicy
from lilac.models.layers import gram_schmidt
from lilac.models.lilac import LatentActionModel


def test_gram_schmidt_gives_orthonormal_columns():
    torch.manual_seed(0)
    q = gram_schmidt(torch.randn(64, 6, 2))
    eye = q.transpose(1, 2) @ q
    torch.testing.assert_close(eye, torch.eye(2).expand(64, 2, 2), atol=1e-5, rtol=0)
    q3 = gram_schmidt(torch.randn(8, 6, 3))
    torch.testing.assert_close(q3.transpose(1, 2) @ q3, torch.eye(3).expand(8, 3, 3), atol=1e-5, rtol=0)


def test_gram_schmidt_keeps_the_first_direction_and_span():
    v = torch.tensor([[[2.0, 1.0], [0.0, 1.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]]])
    q = gram_schmidt(v)
    torch.testing.assert_close(q[0, :, 0], torch.tensor([1.0, 0, 0, 0, 0, 0]))
    torch.testing.assert_close(q[0, :, 1], torch.tensor([0.0, 1, 0, 0, 0, 0]))


def test_gram_schmidt_passes_gradients():
    v = torch.randn(4, 6, 2, requires_grad=True)
    (gram_schmidt(v) * torch.randn(4, 6, 2)).sum().backward()
    assert v.grad is not None and torch.isfinite(v.grad).all() and v.grad.abs().sum() > 0


@pytest.mark.parametrize("degenerate", ["parallel", "zero"])
def test_gram_schmidt_handles_degenerate_inputs(degenerate):
    col = torch.tensor([1.0, 2.0, 0.0, 0.0, 0.0, 0.0])
    second = 3 * col if degenerate == "parallel" else torch.zeros(6)
    first = torch.zeros(6) if degenerate == "zero" else col
    q = gram_schmidt(torch.stack([first, second], -1).unsqueeze(0))
    assert torch.isfinite(q).all()
    torch.testing.assert_close(q[0].T @ q[0], torch.eye(2), atol=1e-5, rtol=0)


def _inputs(batch=16):
    torch.manual_seed(1)
    return torch.randn(batch, 56), torch.randn(batch, 384), torch.randn(batch, 2)


def test_alpha_zero_makes_lilac_independent_of_the_state():
    model = LatentActionModel(ModelConfig(kind="lilac")).eval()
    state, language, z = _inputs()
    language = language[:1].expand(16, -1)
    z = z[:1].expand(16, -1)
    a0 = model(state, language, torch.zeros(16), z)
    torch.testing.assert_close(a0, a0[:1].expand(16, -1))
    a1 = model(state, language, torch.ones(16), z)
    assert (a1 - a1[:1]).abs().max() > 1e-4  # with alpha 1 the state matters


def test_lila_ignores_alpha_and_z_zero_gives_zero_action():
    model = LatentActionModel(ModelConfig(kind="lila")).eval()
    state, language, z = _inputs()
    torch.testing.assert_close(model(state, language, torch.zeros(16), z), model(state, language, torch.ones(16), z))
    assert model(state, language, torch.ones(16), torch.zeros(16, 2)).abs().max() == 0


def test_parameter_counts():
    lilac = sum(p.numel() for p in LatentActionModel(ModelConfig()).parameters())
    assert 180_000 < lilac < 200_000  # the paper: about 188K
    imitation = ImitationPolicy(ModelConfig(kind="imitation"))
    out, logits = imitation(torch.randn(3, 10, 56), torch.randn(3, 384))
    assert out.shape == (3, 6) and logits.shape == (3, 3)


def test_bad_configs_are_refused():
    with pytest.raises(ValueError, match="model kind"):
        ModelConfig(kind="gpt")
    with pytest.raises(ValueError, match="latent_dim"):
        ModelConfig(latent_dim=7)


def test_a_correction_space_holds_its_second_axis_still():
    model = LatentActionModel(ModelConfig(kind="lilac", correction_axes=1)).eval()
    state, language, z = _inputs()
    correction = torch.arange(16) % 2 == 0
    gamma, beta = model.film(language)
    h, zc, mask = model.encode(state, gamma, beta, torch.ones(16), torch.randn(16, 6), correction)
    basis = model.bases(h, mask)
    assert (basis[correction, :, 1] == 0).all() and (zc[correction, 1] == 0).all()
    torch.testing.assert_close(basis[~correction].transpose(1, 2) @ basis[~correction], torch.eye(2).expand(8, 2, 2))
    moved = model(state, language, torch.ones(16), torch.tensor([[0.0, 1.0]]).expand(16, 2), correction)
    assert moved[correction].abs().max() == 0 and moved[~correction].norm(dim=1).min() > 0
    paper = LatentActionModel(ModelConfig(kind="lilac"))
    assert paper.axes_mask(correction) is None


def test_hand_relative_state_features():
    from lilac.models.layers import hand_relative

    state = torch.zeros(2, 56)
    state[:, 7:10] = torch.tensor([0.5, 0.1, 0.2])
    state[:, 14:17] = torch.tensor([0.6, 0.1, 0.0])  # the first object
    features = hand_relative(state, 14)
    assert features.shape == (2, 56 + 42)
    torch.testing.assert_close(features[:, 56:59], torch.tensor([[0.1, 0.0, -0.2]] * 2))
    model = LatentActionModel(ModelConfig(kind="lilac", hand_relative=True)).eval()
    state, language, z = _inputs()
    assert model(state, language, torch.ones(16), z).shape == (16, 6)
    with pytest.raises(ValueError, match="xyz triples"):
        LatentActionModel(ModelConfig(state_dim=15, hand_relative=True))
    # Orientation axes after the positions are not taken for positions.
    axes = torch.zeros(2, 56 + 6)
    axes[:, :56] = state[:2]
    turned = LatentActionModel(ModelConfig(kind="lilac", state_dim=62, hand_relative=True, positions=14))
    assert turned.state_encoder.norm.num_features == 62 + 42
    torch.testing.assert_close(hand_relative(axes, 14)[:, 62:], hand_relative(state[:2], 14)[:, 56:])
    with pytest.raises(ValueError, match="15 object positions do not fit a 56-d state"):
        ModelConfig(state_dim=56, positions=15)


def test_imitation_pools_the_history_apart_from_language():
    torch.manual_seed(2)
    model = ImitationPolicy(ModelConfig(kind="imitation")).eval()
    history, language = torch.randn(3, 10, 56), torch.randn(3, 384)
    action, logits = model(history, language)
    again = model.decode(model.pool(history), *model.film(language))
    torch.testing.assert_close(action, again[0])
    torch.testing.assert_close(logits, again[1])
