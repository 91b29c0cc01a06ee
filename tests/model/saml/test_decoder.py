import pytest
import torch

from model.config import SAMLConfig
from model.saml.decoder import (
    MIN_SCALE,
    ModeDecoding,
    MultimodalDecoder,
    constant_velocity_prior,
    damped_acceleration_gain,
    recent_acceleration,
    select_modes,
)


def _decoder(seed=0, **kw) -> MultimodalDecoder:
    torch.manual_seed(seed)
    return MultimodalDecoder(SAMLConfig(**kw))


def test_shapes_positive_scales_and_probabilities_sum_to_one():
    dec = _decoder()
    f_v = torch.randn(3, 6, 64) * 5.0
    v0 = torch.randn(3, 2) * 10.0
    loc, scale, logits, prob = dec(f_v, v0, torch.zeros(3, 2))
    assert loc.shape == (3, 6, 25, 2) and scale.shape == (3, 6, 25, 2)
    assert logits.shape == (3, 6) and prob.shape == (3, 6)
    assert (scale >= MIN_SCALE).all()
    assert torch.allclose(prob.sum(-1), torch.ones(3), atol=1e-6)
    assert torch.allclose(prob, torch.softmax(logits, -1))


def test_scale_stays_positive_for_extreme_features():
    dec = _decoder(1)
    with torch.no_grad():
        for p in dec.scale_head.parameters():
            p.fill_(-50.0)
    _, scale, _, _ = dec(torch.ones(2, 6, 64), torch.zeros(2, 2), torch.zeros(2, 2))
    assert (scale > 0).all() and torch.allclose(scale, torch.full_like(scale, MIN_SCALE))


def test_zero_offsets_give_exactly_the_constant_velocity_prior():
    dec = _decoder(2, profile="urban", num_modes=10, kinematic_prior="cv")
    with torch.no_grad():
        for p in dec.offset_head[-1].parameters():
            p.zero_()
    v0 = torch.tensor([[10.0, 0.0], [3.0, -1.5]])
    loc, _, _, _ = dec(torch.randn(2, 10, 64), v0, torch.randn(2, 2))
    dt = 0.5
    t = torch.arange(1, 13, dtype=torch.float32) * dt
    assert torch.allclose(loc[0, :, :, 0], (10.0 * t).expand(10, 12))
    assert torch.allclose(loc[0, :, :, 1], torch.zeros(10, 12))
    assert torch.allclose(loc[1, 3, :, 0], 3.0 * t)
    assert torch.allclose(loc[1, 3, :, 1], -1.5 * t)
    assert torch.allclose(loc, constant_velocity_prior(v0, 12, dt).expand_as(loc))


@pytest.mark.parametrize("prior", ["cv", "acceleration"])
def test_fresh_decoder_starts_near_its_prior_with_distinct_modes(prior):
    dec = _decoder(3, kinematic_prior=prior)
    v0, a0 = torch.tensor([[20.0, 0.5]]), torch.randn(1, 2)
    loc, _, _, _ = dec(torch.randn(1, 6, 64), v0, a0)
    prior = dec.prior(v0, a0)
    deviation = (loc - prior).norm(dim=-1)
    assert deviation.max() < 0.5  # metres
    assert (loc[0, 0] - loc[0, 1]).abs().max() > 1e-4


def test_gradients_reach_every_decoder_parameter():
    dec = _decoder(4)
    f_v = torch.randn(2, 6, 64, requires_grad=True)
    loc, scale, logits, prob = dec(f_v, torch.randn(2, 2), torch.randn(2, 2))
    (loc.square().mean() + scale.mean() + (prob * torch.arange(6.0)).sum()).backward()
    for name, p in dec.named_parameters():
        assert p.grad is not None and torch.isfinite(p.grad).all(), name
        assert p.grad.abs().sum() > 0, name
    assert torch.isfinite(f_v.grad).all()


def test_factored_gru_input_gives_the_gru_outputs_and_gradients():
    """The training path (input projection split between step embedding and F_v, loop over the
    same weights) computes what ``nn.GRU`` on the concatenated input computes, gradients too."""
    dec = _decoder(5).double().train()
    f_v = torch.randn(3, 6, 64, dtype=torch.float64, requires_grad=True)
    params = [p for n, p in dec.named_parameters() if not n.startswith(("mode_head", "acceleration_gain"))]
    results = []
    for factored in (True, False):
        dec.factor_gru_input = factored
        offsets, scales = dec.offsets_and_scales(f_v)
        loss = (offsets.sin() * scales).sum()
        results.append((offsets, scales, torch.autograd.grad(loss, [f_v, *params])))
    (o1, s1, g1), (o2, s2, g2) = results
    torch.testing.assert_close(o1, o2, rtol=0, atol=1e-12)
    torch.testing.assert_close(s1, s2, rtol=0, atol=1e-12)
    for a, b in zip(g1, g2):
        torch.testing.assert_close(a, b, rtol=1e-10, atol=1e-10)


def test_recent_acceleration_is_the_mean_velocity_change_of_the_last_second():
    dt, steps = 0.2, 15
    t = torch.arange(steps, dtype=torch.float32) * dt
    hist = torch.zeros(3, 2, steps, 6)
    hist[0, 0, :, 2] = 20.0 + 1.5 * t  # constant acceleration (1.5, -0.5) m/s^2
    hist[0, 0, :, 3] = 1.0 - 0.5 * t
    hist[1, 0, :, 2] = 20.0 + 1.5 * t
    hist[1, 0, :, 2][t < 1.75] = 100.0  # older than the last second (6 steps): ignored
    mask = torch.ones(3, 2, steps, dtype=torch.bool)
    mask[1, 0, -3] = False  # a gap inside the window: only pairs of valid steps count
    hist[1, 0, -3, 2] = float("nan")
    mask[2, 0, :-1] = False  # one valid step: no acceleration
    hist[2, 0, :-1] = float("nan")
    a0 = recent_acceleration(hist, mask, dt)
    torch.testing.assert_close(a0[0], torch.tensor([1.5, -0.5]))
    torch.testing.assert_close(a0[1], torch.tensor([1.5, 0.0]))
    torch.testing.assert_close(a0[2], torch.zeros(2))


def test_zero_offsets_give_the_damped_acceleration_prior():
    dec = _decoder(6, kinematic_prior="acceleration")
    with torch.no_grad():
        for p in dec.offset_head[-1].parameters():
            p.zero_()
    v0, a0 = torch.tensor([[20.0, 0.0]]), torch.tensor([[1.0, -2.0]])
    loc, _, _, _ = dec(torch.randn(1, 6, 64), v0, a0)
    t = torch.arange(1, 26, dtype=torch.float32) * 0.2
    g = t - (1.0 - torch.exp(-t))  # tau (t - tau (1 - exp(-t / tau))) at tau = 1 s
    expected = v0[:, None] * t[:, None] + a0[:, None] * g[:, None]  # [1, Tf, 2]
    torch.testing.assert_close(loc[0], expected.expand(6, 25, 2))
    torch.testing.assert_close(damped_acceleration_gain(25, 0.2) * t, g)


def test_the_acceleration_gains_are_learned():
    dec = _decoder(7, kinematic_prior="acceleration")
    loc, _, _, _ = dec(torch.randn(2, 6, 64), torch.randn(2, 2), torch.randn(2, 2))
    loc.square().mean().backward()
    assert dec.acceleration_gain.grad is not None and dec.acceleration_gain.grad.abs().sum() > 0


def test_best_mode_decoding_gives_the_same_loss_and_gradients():
    """The training lever decodes every mode without gradient and reruns the best one with it;
    the winner-takes-all loss and every gradient (F_v, the GRU, both heads, the acceleration
    gains) are those of the full ``[B, K, Tf, 2]`` outputs indexed the same way."""
    from model.saml.losses import laplace_nll, masked_mode_ade

    dec = _decoder(8, kinematic_prior="acceleration").double().train()
    f_v = torch.randn(4, 6, 64, dtype=torch.float64, requires_grad=True)
    v0, a0 = torch.randn(4, 2, dtype=torch.float64) * 5, torch.randn(4, 2, dtype=torch.float64)
    fut = torch.randn(4, 25, 2, dtype=torch.float64) * 3
    mask = torch.ones(4, 25, dtype=torch.float64)
    rows = torch.arange(4)
    results = []
    for lazy in (True, False):
        dec.best_mode_decoding = lazy
        loc, scale, _, _ = dec(f_v, v0, a0)
        assert isinstance(scale, ModeDecoding) == lazy and tuple(scale.shape) == (4, 6, 25, 2)
        assert loc.requires_grad != lazy
        modes = masked_mode_ade(loc, fut, mask).argmin(-1)
        best_loc, best_scale = select_modes(loc, scale, rows, modes)
        loss = laplace_nll(best_loc, best_scale, fut, mask).mean()
        grads = torch.autograd.grad(loss, [f_v, *dec.parameters()], allow_unused=True)
        results.append((loc.detach(), modes, loss.detach(), grads))
    (loc1, m1, l1, g1), (loc2, m2, l2, g2) = results
    torch.testing.assert_close(loc1, loc2, rtol=0, atol=1e-12)
    assert torch.equal(m1, m2)
    torch.testing.assert_close(l1, l2, rtol=0, atol=1e-12)
    for a, b in zip(g1, g2):
        assert (a is None) == (b is None)
        if a is not None:
            torch.testing.assert_close(a, b, rtol=1e-10, atol=1e-10)
    dec.eval()
    dec.best_mode_decoding = True
    loc, scale, _, _ = dec(f_v, v0, a0)
    assert isinstance(scale, torch.Tensor) and loc.requires_grad  # eval and exports: full outputs
