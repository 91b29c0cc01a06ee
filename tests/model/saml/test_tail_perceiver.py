"""Bayesian Tail Perceiver: KL closed form, fusion, sampling, Monte Carlo, no_btp ablation."""

from __future__ import annotations

import math
import warnings

import pytest
import torch
import torch.nn.functional as F

from model.config import SAMLConfig
from model.saml.tail_perceiver import (BayesianLinear, BayesianMLP, BayesianTailPerceiver,
                                       TailPerceiverOutput)

SMALL = dict(btp_hidden=16, btp_latent=8)


def _inputs(batch: int = 5, seed: int = 0) -> tuple[torch.Tensor, torch.Tensor]:
    gen = torch.Generator().manual_seed(seed)
    return torch.randn(batch, 8, generator=gen), torch.randn(batch, 6, generator=gen)


def _btp(seed: int = 0, **kw) -> BayesianTailPerceiver:
    torch.manual_seed(seed)
    return BayesianTailPerceiver(SAMLConfig(**{**SMALL, **kw}))


def test_kl_matches_hand_computed_closed_form() -> None:
    layer = BayesianLinear(2, 1, prior_sigma=2.0, init_rho=0.0)
    with torch.no_grad():
        layer.weight_mu.copy_(torch.tensor([[0.5, -1.0]]))
        layer.weight_rho.copy_(torch.tensor([[0.0, 1.0]]))
        layer.bias_mu.copy_(torch.tensor([0.25]))
        layer.bias_rho.copy_(torch.tensor([-1.0]))
    expected = 0.0
    for mu, rho in ((0.5, 0.0), (-1.0, 1.0), (0.25, -1.0)):
        sigma = math.log1p(math.exp(rho))
        expected += math.log(2.0 / sigma) + (sigma ** 2 + mu ** 2) / (2 * 2.0 ** 2) - 0.5
    assert layer.kl().item() == pytest.approx(expected, rel=1e-6)


def test_kl_is_zero_when_posterior_equals_prior() -> None:
    rho_for_unit_sigma = math.log(math.e - 1.0)  # softplus^-1(1)
    layer = BayesianLinear(3, 4, prior_sigma=1.0, init_rho=rho_for_unit_sigma)
    with torch.no_grad():
        layer.weight_mu.zero_()
        layer.bias_mu.zero_()
    assert abs(layer.kl().item()) < 1e-5


def test_bayesian_linear_noise_is_reparameterised() -> None:
    torch.manual_seed(0)
    layer = BayesianLinear(3, 2, init_rho=0.3).eval()
    x = torch.randn(4, 3)
    eps_w, eps_b = torch.randn(2, 3), torch.randn(2)
    sigma_w, sigma_b = F.softplus(layer.weight_rho), F.softplus(layer.bias_rho)
    expected = x @ (layer.weight_mu + sigma_w * eps_w).T + layer.bias_mu + sigma_b * eps_b
    torch.testing.assert_close(layer(x, eps_w, eps_b), expected)
    torch.testing.assert_close(layer(x), x @ layer.weight_mu.T + layer.bias_mu)


@pytest.mark.parametrize("noisy", ["weight", "bias"])
def test_bayesian_linear_samples_weights_and_biases_in_training(noisy: str) -> None:
    torch.manual_seed(0)
    layer = BayesianLinear(3, 2).train()
    with torch.no_grad():  # only one of the two posteriors has a visible std
        layer.weight_rho.fill_(0.0 if noisy == "weight" else -40.0)
        layer.bias_rho.fill_(0.0 if noisy == "bias" else -40.0)
    x = torch.randn(4, 3)
    assert (layer(x) - layer(x)).abs().max().item() > 1e-3
    layer.eval()
    assert torch.equal(layer(x), layer(x))


def test_mlp_num_noise_counts_every_weight_and_bias() -> None:
    mlp = BayesianMLP(8, 16, 4)
    assert mlp.num_noise == 8 * 16 + 16 + 16 * 16 + 16 + 16 * 4 + 4
    with pytest.raises(ValueError, match="noise"):
        mlp(torch.randn(2, 8), torch.zeros(mlp.num_noise - 1))


def test_output_shapes_fusion_weights_and_nonnegative_ti() -> None:
    btp = _btp()
    m_intr, m_inter = _inputs(batch=7)
    out = btp(m_intr * 10.0, m_inter * 10.0)
    assert isinstance(out, TailPerceiverOutput)
    assert out.ti.shape == (7,) and out.z_i.shape == (7, 8) and out.z_r.shape == (7, 8)
    assert out.alpha.shape == (2,)
    assert out.alpha.sum().item() == pytest.approx(1.0, abs=1e-6)
    assert bool((out.ti >= 0).all())
    kl_i = btp.intrinsic_mlp.kl()
    kl_r = btp.interactive_mlp.kl()
    assert out.kl.item() == pytest.approx((kl_i + kl_r).item(), rel=1e-6)
    assert kl_i.dtype == torch.float64 and out.alpha.dtype == out.kl.dtype == torch.float32
    expected_alpha = torch.softmax(1e-3 * torch.stack([kl_i, kl_r]), dim=0)  # summed in float64
    torch.testing.assert_close(out.alpha, expected_alpha.float())


def test_ti_formula_matches_fused_latents() -> None:
    btp = _btp().eval()
    m_intr, m_inter = _inputs()
    out = btp(m_intr, m_inter)
    fused = out.alpha[0] * out.z_i + out.alpha[1] * out.z_r
    expected = F.softplus(fused @ btp.head.weight.T + btp.head.bias).squeeze(-1)
    torch.testing.assert_close(out.ti, expected)


def test_eval_is_deterministic_and_training_samples() -> None:
    btp = _btp(btp_init_rho=-2.0)
    m_intr, m_inter = _inputs()
    btp.eval()
    first, second = btp(m_intr, m_inter).ti, btp(m_intr, m_inter).ti
    assert torch.equal(first, second)
    btp.train()
    a, b = btp(m_intr, m_inter).ti, btp(m_intr, m_inter).ti
    assert (a - b).abs().max().item() > 1e-4
    btp.eval()
    assert torch.equal(btp(m_intr, m_inter).ti, first)


def test_zero_noise_equals_posterior_mean_and_noise_changes_ti() -> None:
    btp = _btp(btp_init_rho=-2.0).eval()
    m_intr, m_inter = _inputs()
    mean_ti = btp(m_intr, m_inter).ti
    torch.testing.assert_close(btp(m_intr, m_inter, torch.zeros(btp.num_noise)).ti, mean_ti)
    noise = torch.randn(btp.num_noise, generator=torch.Generator().manual_seed(3))
    noisy = btp(m_intr, m_inter, noise).ti
    assert (noisy - mean_ti).abs().max().item() > 1e-4


def test_monte_carlo_std_and_mean() -> None:
    btp = _btp(btp_init_rho=-2.0).eval()
    m_intr, m_inter = _inputs(batch=6)
    eval_ti = btp(m_intr, m_inter).ti
    mean0, std0 = btp.monte_carlo(m_intr, m_inter, torch.zeros(4, btp.num_noise))
    torch.testing.assert_close(mean0, eval_ti)
    assert torch.equal(std0, torch.zeros(6))
    noise = torch.randn(32, btp.num_noise, generator=torch.Generator().manual_seed(1))
    mean, std = btp.monte_carlo(m_intr, m_inter, noise)
    assert mean.shape == (6,) and std.shape == (6,)
    assert bool((std > 1e-4).all())
    # The vectorised pass equals S separate forward passes.
    samples = torch.stack([btp(m_intr, m_inter, n).ti for n in noise])
    torch.testing.assert_close(mean, samples.mean(0), rtol=1e-5, atol=1e-6)
    torch.testing.assert_close(std, samples.std(0, unbiased=False), rtol=1e-4, atol=1e-6)


def test_monte_carlo_rejects_wrong_noise_shape() -> None:
    btp = _btp()
    m_intr, m_inter = _inputs()
    with pytest.raises(ValueError, match="num_noise"):
        btp.monte_carlo(m_intr, m_inter, torch.zeros(3, btp.num_noise + 1))
    with pytest.raises(ValueError, match="m_inter"):
        btp(m_intr, torch.zeros(5, 7))


def test_gradients_reach_posterior_parameters() -> None:
    btp = _btp()
    m_intr, m_inter = _inputs()
    out = btp(m_intr, m_inter)
    (out.ti.sum() + 1e-3 * out.kl).backward()
    first = btp.intrinsic_mlp.layers[0]
    assert first.weight_mu.grad.abs().sum().item() > 0
    assert first.weight_rho.grad.abs().sum().item() > 0


def test_no_btp_is_deterministic_with_equal_weights_and_zero_std() -> None:
    btp = _btp(ablation="no_btp")
    assert btp.num_noise == 0
    assert not any("rho" in name for name, _ in btp.named_parameters())
    m_intr, m_inter = _inputs()
    btp.train()
    a, b = btp(m_intr, m_inter), btp(m_intr, m_inter)
    assert torch.equal(a.ti, b.ti)
    torch.testing.assert_close(a.alpha, torch.tensor([0.5, 0.5]))
    assert a.kl.item() == 0.0
    btp.eval()
    mean, std = btp.monte_carlo(m_intr, m_inter, torch.zeros(8, 0))
    torch.testing.assert_close(mean, btp(m_intr, m_inter).ti)
    assert torch.equal(std, torch.zeros(5))


def test_traces_with_noise_as_input() -> None:
    btp = _btp().eval()
    m_intr, m_inter = _inputs()
    noise = torch.randn(4, btp.num_noise, generator=torch.Generator().manual_seed(2))

    class MC(torch.nn.Module):
        def __init__(self) -> None:
            super().__init__()
            self.btp = btp

        def forward(self, a, b, n):
            return self.btp.monte_carlo(a, b, n)

    with warnings.catch_warnings():
        warnings.simplefilter("error", torch.jit.TracerWarning)
        traced = torch.jit.trace(MC(), (m_intr, m_inter, noise))
    other_noise = torch.randn(4, btp.num_noise, generator=torch.Generator().manual_seed(5))
    for got, want in zip(traced(m_intr, m_inter, other_noise),
                         btp.monte_carlo(m_intr, m_inter, other_noise)):
        torch.testing.assert_close(got, want)


def test_monte_carlo_exports_to_onnx_with_noise_input(tmp_path) -> None:
    ort = pytest.importorskip("onnxruntime")
    btp = _btp(btp_init_rho=-2.0).eval()

    class MC(torch.nn.Module):
        def __init__(self) -> None:
            super().__init__()
            self.btp = btp

        def forward(self, a, b, n):
            return self.btp.monte_carlo(a, b, n)

    names = ["m_intr", "m_inter", "noise"]
    m_intr, m_inter = _inputs(batch=3)
    noise = torch.randn(4, btp.num_noise, generator=torch.Generator().manual_seed(2))
    path = tmp_path / "btp.onnx"
    torch.onnx.export(MC(), (m_intr, m_inter, noise), str(path), dynamo=False,
                      input_names=names, output_names=["ti_mean", "ti_std"], opset_version=17,
                      dynamic_axes={"m_intr": {0: "batch"}, "m_inter": {0: "batch"},
                                    "noise": {0: "samples"}})
    session = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    a, b = _inputs(batch=6, seed=4)
    n = torch.randn(9, btp.num_noise, generator=torch.Generator().manual_seed(8))
    got = session.run(None, {"m_intr": a.numpy(), "m_inter": b.numpy(), "noise": n.numpy()})
    with torch.no_grad():
        want = btp.monte_carlo(a, b, n)
    for g, w in zip(got, want):
        torch.testing.assert_close(torch.from_numpy(g), w, rtol=1e-5, atol=1e-6)
