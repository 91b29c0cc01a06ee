"""Meta-Memory: momentum update, initialisation, categories, closed-form inner gradient, ablations,
gradient flow through the inner step, and export of the inner step."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
import torch

from model.config import SAMLConfig
from model.saml.meta_memory import MemoryOutput, MetaMemory, cosine_similarity

D, DL, C = 8, 4, 3


def _cfg(**kw) -> SAMLConfig:
    return SAMLConfig(**{**dict(d_model=D, btp_latent=DL, num_categories=C), **kw})


def _memory(seed: int = 0, **kw) -> MetaMemory:
    torch.manual_seed(seed)
    return MetaMemory(_cfg(**kw))


def _inputs(b: int = 4, k: int = 3, seed: int = 0, dtype=torch.float32):
    gen = torch.Generator().manual_seed(seed)
    return (torch.randn(b, k, D, generator=gen, dtype=dtype),
            torch.randn(b, DL, generator=gen, dtype=dtype),
            torch.randn(b, DL, generator=gen, dtype=dtype),
            torch.rand(b, generator=gen, dtype=dtype) * 2.0)


def _random_memory(module: MetaMemory, seed: int) -> None:
    gen = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        module.memory.copy_(torch.randn(module.memory.shape, generator=gen,
                                        dtype=module.memory.dtype))


# ------------------------------------------------------------------------------------- buffers
def test_momentum_update_matches_formula_on_hand_made_batch() -> None:
    module = _memory(memory_momentum=0.75).train()
    start = torch.tensor([[1.0, 0, 0, 0, 0, 0, 0, 0], [0, 1.0, 0, 0, 0, 0, 0, 0],
                          [0, 0, 1.0, 0, 0, 0, 0, 0]])
    with torch.no_grad():
        module.memory.copy_(start)
        module.percentiles.copy_(torch.tensor([1.0, 2.0]))
    features = torch.zeros(3, D)
    features[0, :2] = torch.tensor([2.0, 0.0])
    features[1, :2] = torch.tensor([0.0, 4.0])
    features[2, 3] = 6.0
    ti = torch.tensor([0.5, 0.8, 2.5])  # classes 0, 0, 2; class 1 absent
    module.momentum_update(features, ti)

    w0, w1 = math.exp(0.5), math.exp(0.8)
    expected = start.clone()
    expected[0, 0] = 0.75 * 1.0 + 0.25 * (w0 * 2.0) / (w0 + w1)
    expected[0, 1] = 0.25 * (w1 * 4.0) / (w0 + w1)
    expected[2, 2] = 0.75
    expected[2, 3] = 0.25 * 6.0
    torch.testing.assert_close(module.memory, expected)
    torch.testing.assert_close(module.memory[1], start[1])  # absent class unchanged


def test_momentum_update_large_ti_does_not_overflow_and_eval_refuses() -> None:
    module = _memory(memory_momentum=0.0).train()
    with torch.no_grad():
        module.percentiles.copy_(torch.tensor([1.0, 2.0]))
    features = torch.tensor([[1.0] * D, [3.0] * D])
    module.momentum_update(features, torch.tensor([500.0, 500.0]))  # exp(500) overflows float32
    torch.testing.assert_close(module.memory[2], torch.full((D,), 2.0))
    module.eval()
    with pytest.raises(RuntimeError, match="eval mode"):
        module.momentum_update(features, torch.tensor([0.0, 0.0]))


def test_initialise_sets_class_means_and_percentiles() -> None:
    torch.manual_seed(0)
    module = MetaMemory(_cfg(num_categories=2))
    features = torch.arange(4 * D, dtype=torch.float32).reshape(4, D)
    ti = torch.tensor([3.0, 0.0, 2.0, 1.0])  # median 1.5: rows 1, 3 -> class 0; rows 0, 2 -> 1
    assert not bool(module.initialised)
    module.initialise(features, ti)
    assert bool(module.initialised)
    torch.testing.assert_close(module.percentiles, torch.tensor([1.5]))
    torch.testing.assert_close(module.memory[0], (features[1] + features[3]) / 2)
    torch.testing.assert_close(module.memory[1], (features[0] + features[2]) / 2)


def test_initialise_empty_class_gets_offset_global_mean() -> None:
    module = _memory()
    features = torch.randn(5, D, generator=torch.Generator().manual_seed(1))
    ti = torch.tensor([0.0, 0.0, 0.0, 0.0, 1.0])  # quantiles 1/3, 2/3 are both 0 -> class 1 empty
    module.initialise(features, ti)
    torch.testing.assert_close(module.percentiles, torch.zeros(2))
    torch.testing.assert_close(module.memory[0], features[:4].mean(0))
    torch.testing.assert_close(module.memory[2], features[4])
    mean = features.mean(0)
    expected = mean.clone()
    expected[1] += 0.01 * max(mean.norm().item(), 1.0)
    torch.testing.assert_close(module.memory[1], expected)


def test_initialise_rejects_bad_input() -> None:
    module = _memory()
    with pytest.raises(ValueError, match=r"features must be \[N, 8\]"):
        module.initialise(torch.zeros(4, D + 1), torch.zeros(4))
    with pytest.raises(ValueError, match="ti must be"):
        module.initialise(torch.zeros(4, D), torch.zeros(3))
    with pytest.raises(ValueError, match="finite"):
        module.initialise(torch.full((2, D), float("nan")), torch.zeros(2))


def test_categories_bucketize_on_percentiles() -> None:
    module = _memory()
    with torch.no_grad():
        module.percentiles.copy_(torch.tensor([0.5, 1.5]))
    ti = torch.tensor([0.0, 0.5, 0.51, 1.5, 1.6, 9.0])
    assert module.categories(ti).tolist() == [0, 0, 1, 1, 2, 2]
    random_ti = torch.rand(200, generator=torch.Generator().manual_seed(0)) * 2.0
    assert torch.equal(module.categories(random_ti),
                       torch.bucketize(random_ti, module.percentiles))


# ------------------------------------------------------------------------------ closed form
@pytest.mark.parametrize("seed", [0, 1, 2, 3, 4])
def test_closed_form_inner_gradient_equals_autograd_float64(seed: int) -> None:
    gen = torch.Generator().manual_seed(seed)
    memory = torch.randn(C, D, generator=gen, dtype=torch.float64).requires_grad_(True)
    f_m = torch.randn(5, 4, D, generator=gen, dtype=torch.float64)
    g_adj = torch.softmax(torch.randn(5, 4, C, generator=gen, dtype=torch.float64), dim=-1)
    s = cosine_similarity(f_m, memory.detach(), 5.0)
    top2 = s.topk(2, dim=-1).values
    assert bool(((top2[..., 0] - top2[..., 1]) > 1e-9).all())  # ties-free max
    loss, grad = MetaMemory.proto_loss_and_grad(memory, f_m, g_adj, tau=5.0)
    reference_loss = MetaMemory.proto_loss(memory, f_m, g_adj, tau=5.0)
    (reference_grad,) = torch.autograd.grad(reference_loss, memory)
    assert abs(loss.item() - reference_loss.item()) < 1e-12
    assert (grad - reference_grad).abs().max().item() <= 1e-6
    assert grad.abs().max().item() > 1e-3  # a non-trivial gradient was compared


def test_proto_loss_matches_paper_formula() -> None:
    gen = torch.Generator().manual_seed(7)
    memory = torch.randn(C, D, generator=gen, dtype=torch.float64)
    f_m = torch.randn(2, 3, D, generator=gen, dtype=torch.float64)
    g_adj = torch.softmax(torch.randn(2, 3, C, generator=gen, dtype=torch.float64), dim=-1)
    total = 0.0
    for b in range(2):
        for k in range(3):
            f = f_m[b, k]
            s = [2.0 * float(f @ memory[c]) / (f.norm().item() * memory[c].norm().item())
                 for c in range(C)]
            x = sum(g_adj[b, k, c].item() * s[c] for c in range(C)) - sum(
                (1 - g_adj[b, k, c].item()) * s[c] for c in range(C))
            total += -math.log(1.0 / (1.0 + math.exp(-x)))
    loss = MetaMemory.proto_loss(memory, f_m, g_adj, tau=2.0)
    assert loss.item() == pytest.approx(total / 6, rel=1e-10)


def test_closed_form_gradient_with_a_zero_prototype_row() -> None:
    gen = torch.Generator().manual_seed(3)
    memory = torch.randn(C, D, generator=gen, dtype=torch.float64)
    memory[1] = 0.0
    memory.requires_grad_(True)
    f_m = torch.randn(3, 2, D, generator=gen, dtype=torch.float64)
    g_adj = torch.softmax(torch.randn(3, 2, C, generator=gen, dtype=torch.float64), dim=-1)
    _, grad = MetaMemory.proto_loss_and_grad(memory, f_m, g_adj, tau=5.0)
    (reference,) = torch.autograd.grad(MetaMemory.proto_loss(memory, f_m, g_adj, 5.0), memory)
    assert bool(torch.isfinite(grad).all())
    assert (grad - reference).abs().max().item() <= 1e-6 * max(1.0, reference.abs().max().item())


def test_forward_inner_step_is_gradient_descent_on_proto_loss() -> None:
    module = _memory(inner_lr=0.3, inner_steps=2).double().eval()
    _random_memory(module, 5)
    f_m, z_i, z_r, ti = _inputs(seed=5, dtype=torch.float64)
    out = module(f_m, z_i, z_r, ti)
    expected = module.memory.clone()
    for _ in range(2):
        leaf = expected.detach().requires_grad_(True)
        (grad,) = torch.autograd.grad(
            MetaMemory.proto_loss(leaf, f_m, out.g_adj.detach(), module.tau), leaf)
        expected = expected - 0.3 * grad
    torch.testing.assert_close(out.memory_adapted, expected, rtol=0, atol=1e-10)
    reference = MetaMemory.proto_loss(expected, f_m, out.g_adj, module.tau)
    assert out.loss_proto_adapted.item() == pytest.approx(reference.item(), rel=1e-10)
    assert out.loss_proto_adapted.item() < out.loss_proto.item()  # the step descends


@pytest.mark.parametrize("maml_task", ["batch", "sample"])
def test_closed_form_gradient_per_task_matches_autograd(maml_task) -> None:
    """One task per batch: one gradient; one per sample: sample b's gradient is that of its own
    ``L_proto`` over its K tokens, whatever the other samples are."""
    gen = torch.Generator().manual_seed(7)
    memory = torch.randn(C, D, generator=gen, dtype=torch.float64, requires_grad=True)
    f_m = torch.randn(4, 3, D, generator=gen, dtype=torch.float64)
    g_adj = torch.softmax(torch.randn(4, 3, C, generator=gen, dtype=torch.float64), -1)
    per_sample = maml_task == "sample"
    loss, grad = MetaMemory.proto_loss_and_grad(memory, f_m, g_adj, 5.0, per_sample)
    assert loss.item() == pytest.approx(MetaMemory.proto_loss(memory, f_m, g_adj, 5.0).item(),
                                        rel=1e-12)
    if per_sample:
        references = [torch.autograd.grad(MetaMemory.proto_loss(memory, f_m[b], g_adj[b], 5.0),
                                          memory)[0] for b in range(4)]
        torch.testing.assert_close(grad, torch.stack(references), rtol=0, atol=1e-12)
        banks = memory.detach() - 0.3 * grad  # [B, C, D]: per-sample banks, the next inner step
        _, grad2 = MetaMemory.proto_loss_and_grad(banks, f_m, g_adj, 5.0, per_sample=True)
        for b in range(4):
            leaf = banks[b].detach().requires_grad_(True)
            (want,) = torch.autograd.grad(MetaMemory.proto_loss(leaf, f_m[b], g_adj[b], 5.0), leaf)
            torch.testing.assert_close(grad2[b], want, rtol=0, atol=1e-12)
    else:
        (reference,) = torch.autograd.grad(MetaMemory.proto_loss(memory, f_m, g_adj, 5.0), memory)
        torch.testing.assert_close(grad, reference, rtol=0, atol=1e-12)


def test_per_sample_task_makes_each_output_independent_of_its_batch() -> None:
    """maml_task="batch" (the paper's batch mean): a window's F_v moves with the windows batched
    with it; "sample": each window alone gives what it gives in the batch."""
    f_m, z_i, z_r, ti = _inputs(b=6, seed=8)
    for maml_task, independent in (("batch", False), ("sample", True)):
        module = _memory(seed=8, inner_lr=0.5, inner_steps=2, maml_task=maml_task).eval()
        _random_memory(module, 8)
        batched = module(f_m, z_i, z_r, ti)
        alone = [module(f_m[b:b + 1], z_i[b:b + 1], z_r[b:b + 1], ti[b:b + 1]) for b in range(6)]
        gap = max((batched.f_v[b] - out.f_v[0]).abs().max().item() for b, out in enumerate(alone))
        if independent:
            assert gap < 1e-6, maml_task
            assert batched.memory_adapted.shape == (6, C, D)
            torch.testing.assert_close(batched.memory_adapted[2], alone[2].memory_adapted[0])
        else:
            assert gap > 1e-3, maml_task
            assert batched.memory_adapted.shape == (C, D)


# ------------------------------------------------------------------------ cognitive set
def test_vigilance_and_adjusted_allocation() -> None:
    module = _memory(seed=2).eval()
    _random_memory(module, 2)
    f_m, z_i, z_r, ti = _inputs(b=4, k=3, seed=2)
    out = module(f_m, z_i, z_r, ti)
    assert isinstance(out, MemoryOutput)
    assert out.g.shape == out.g_adj.shape == out.s.shape == (4, 3, C)
    assert out.lam.shape == (4, 3) and out.f_v.shape == (4, 3, D)
    assert out.memory_adapted.shape == (C, D)
    torch.testing.assert_close(out.g_adj.sum(-1), torch.ones(4, 3))
    torch.testing.assert_close(out.g.sum(-1), torch.ones(4, 3))
    torch.testing.assert_close(out.s, cosine_similarity(f_m, module.memory, 5.0))
    lam = torch.sigmoid(10.0 * (out.s.amax(-1) - module.rho))
    torch.testing.assert_close(out.lam, lam)
    b_tail = torch.softmax(torch.linspace(0.0, 1.0, C), 0)
    assert bool((b_tail[1:] > b_tail[:-1]).all())  # tail categories get more mass
    torch.testing.assert_close(out.g_adj, lam[..., None] * out.g + (1 - lam[..., None]) * b_tail)
    expected_fv = f_m + torch.sigmoid(module.phi_v(torch.cat(
        [f_m, z_i[:, None].expand(4, 3, DL), z_r[:, None].expand(4, 3, DL),
         ti[:, None, None].expand(4, 3, 1)], -1))) * (out.g_adj @ out.memory_adapted)
    torch.testing.assert_close(out.f_v, expected_fv)


def test_tracked_vigilance_threshold_follows_the_median_similarity() -> None:
    """csm_rho="tracked": whatever max s the features give, rho follows its batch median, so the
    gate lambda is 1/2 at the median token; the paper's learned rho stays where it started and
    lambda saturates at 0 for the tokens whose max s sits below it."""
    tracked = _memory(seed=9, csm_rho="tracked", memory_momentum=0.5).train()
    learned = _memory(seed=9).train()
    for module in (tracked, learned):
        _random_memory(module, 9)
    f_m, z_i, z_r, ti = _inputs(b=16, k=3, seed=9)
    for _ in range(30):
        out = tracked(f_m, z_i, z_r, ti)
        tracked.track_vigilance(out.s)
        learned.track_vigilance(learned(f_m, z_i, z_r, ti).s)  # no-op for the learned rho
    median = out.s.amax(-1).flatten().median()
    assert tracked.rho_center.item() == pytest.approx(median.item(), abs=1e-5)
    assert tracked.vigilance_threshold().item() == pytest.approx(median.item(), abs=1e-5)
    assert "rho_center" not in dict(learned.named_buffers())
    assert learned.vigilance_threshold().item() == pytest.approx(4.5)
    assert median.item() < 4.0  # random features: max s well below the learned rho's start
    tracked.eval()
    learned.eval()
    lam_tracked, lam_learned = tracked(f_m, z_i, z_r, ti).lam, learned(f_m, z_i, z_r, ti).lam
    assert 0.3 < lam_tracked.median().item() < 0.7
    assert 0.25 < (lam_tracked > 0.5).float().mean().item() < 0.75
    assert lam_learned.median().item() < 1e-3
    (grad,) = torch.autograd.grad(tracked.train()(f_m, z_i, z_r, ti).f_v.sum(), tracked.rho)
    assert grad.abs().item() > 0  # the offset learns
    with pytest.raises(RuntimeError, match="training-time"):
        tracked.eval().track_vigilance(out.s)


def test_no_csm_uses_g_directly() -> None:
    module = _memory(ablation="no_csm").eval()
    out = module(*_inputs())
    assert torch.equal(out.g_adj, out.g)
    assert torch.equal(out.lam, torch.ones(4, 3))


def test_no_maml_keeps_memory() -> None:
    module = _memory(ablation="no_maml", inner_lr=0.5).eval()
    _random_memory(module, 1)
    out = module(*_inputs())
    assert torch.equal(out.memory_adapted, module.memory)
    assert out.loss_proto_adapted.item() == out.loss_proto.item()
    full = _memory(inner_lr=0.5).eval()
    _random_memory(full, 1)
    assert (full(*_inputs()).memory_adapted - full.memory).abs().max().item() > 1e-4


def test_zero_features_give_finite_outputs_and_gradients() -> None:
    module = _memory().train()
    f_m = torch.zeros(2, 3, D, requires_grad=True)
    _, z_i, z_r, ti = _inputs(b=2)
    out = module(f_m, z_i, z_r, ti)
    for name in ("f_v", "g", "g_adj", "s", "lam", "memory_adapted", "loss_proto",
                 "loss_proto_adapted"):
        assert bool(torch.isfinite(getattr(out, name)).all()), name
    (out.f_v.sum() + out.loss_proto_adapted).backward()
    assert bool(torch.isfinite(f_m.grad).all())
    assert all(bool(torch.isfinite(p.grad).all()) for p in module.parameters()
               if p.grad is not None)


# ------------------------------------------------------------------------------ outer gradient
def _phi_grads(inner_steps: int) -> list[torch.Tensor]:
    module = _memory(seed=3, inner_lr=0.5, inner_steps=inner_steps).double().train()
    _random_memory(module, 3)
    f_m, z_i, z_r, ti = _inputs(seed=3, dtype=torch.float64)
    target = torch.randn(f_m.shape, generator=torch.Generator().manual_seed(9),
                         dtype=torch.float64)
    loss = ((module(f_m, z_i, z_r, ti).f_v - target) ** 2).mean()
    return list(torch.autograd.grad(loss, list(module.phi_m.parameters())))


def test_outer_gradient_flows_through_the_inner_step() -> None:
    without, with_step = _phi_grads(0), _phi_grads(1)
    difference = max((a - b).abs().max().item() for a, b in zip(without, with_step))
    assert difference > 1e-8

    module = _memory(seed=4, inner_lr=0.5).double().train()
    _random_memory(module, 4)
    f_m, z_i, z_r, ti = _inputs(seed=4, dtype=torch.float64)
    f_m.requires_grad_(True)
    out = module(f_m, z_i, z_r, ti)
    projection = torch.randn(C, D, generator=torch.Generator().manual_seed(0),
                             dtype=torch.float64)
    (grad_f,) = torch.autograd.grad((out.memory_adapted * projection).sum(), f_m,
                                    retain_graph=True)
    assert grad_f.abs().max().item() > 1e-4  # M' depends on F_m only through the inner step
    grads = torch.autograd.grad(out.loss_proto_adapted, [module.rho, module.b_tail_logits])
    assert all(g.abs().max().item() > 0 for g in grads)


def test_momentum_update_before_backward_keeps_the_graph_valid() -> None:
    module = _memory().train()
    f_m, z_i, z_r, ti = _inputs()
    f_m.requires_grad_(True)
    out = module(f_m, z_i, z_r, ti)
    module.momentum_update(f_m.detach().mean(1), ti)
    (out.f_v.sum() + out.loss_proto_adapted).backward()
    assert f_m.grad is not None and f_m.grad.abs().sum().item() > 0


# ------------------------------------------------------------------------------------ export
@pytest.mark.parametrize("maml_task", ["batch", "sample"])
def test_inner_step_exports_to_onnx_and_matches(tmp_path: Path, maml_task: str) -> None:
    ort = pytest.importorskip("onnxruntime")
    module = _memory(inner_lr=0.5, maml_task=maml_task).eval()
    _random_memory(module, 6)

    class Wrapper(torch.nn.Module):
        def __init__(self) -> None:
            super().__init__()
            self.memory = module

        def forward(self, f_m, z_i, z_r, ti):
            out = self.memory(f_m, z_i, z_r, ti)
            return out.f_v, out.memory_adapted, out.g_adj

    names = ["f_m", "z_i", "z_r", "ti"]
    path = tmp_path / "memory.onnx"
    torch.onnx.export(Wrapper(), _inputs(b=3), str(path), dynamo=False, input_names=names,
                      output_names=["f_v", "memory_adapted", "g_adj"], opset_version=17,
                      dynamic_axes={name: {0: "batch"} for name in names})
    session = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    other = _inputs(b=5, seed=11)
    got = session.run(None, {n: t.numpy() for n, t in zip(names, other)})
    with torch.no_grad():
        want = Wrapper()(*other)
    for g, w in zip(got, want):
        torch.testing.assert_close(torch.from_numpy(g), w, rtol=1e-5, atol=1e-5)
    assert (want[1] - module.memory).abs().max().item() > 1e-4  # the inner step is in the graph
    assert want[1].shape == ((5, C, D) if maml_task == "sample" else (C, D))


def test_momentum_update_thresholds_follow_a_moving_tail_index() -> None:
    """The TI drifts while it trains: the categories stay its quintiles, none of them empty."""
    module = _memory(memory_momentum=0.9).train()
    features = torch.randn(256, D, generator=torch.Generator().manual_seed(0))
    with torch.no_grad():
        module.percentiles.copy_(torch.tensor([0.72, 0.74]))  # set for an untrained TI
    gen = torch.Generator().manual_seed(1)
    for _ in range(60):
        ti = 3.0 * torch.rand(256, generator=gen)
        module.momentum_update(features, ti)
    torch.testing.assert_close(module.percentiles, torch.tensor([1.0, 2.0]), atol=0.08, rtol=0.0)
    shares = torch.bincount(module.categories(3.0 * torch.rand(3000, generator=gen)), minlength=3) / 3000
    assert bool((shares > 0.28).all()), shares
