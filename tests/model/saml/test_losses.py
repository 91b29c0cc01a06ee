"""SAML losses on hand-made cases: WTA, Laplace NLL, MSE, classification, rank loss, L_sep, KL,
masking, and the composition of the total."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

import pytest
import torch

from model.config import SAMLConfig
from model.saml.losses import (KL_WEIGHT_WITHOUT_NUM_TRAIN, LossTerms, saml_loss,
                               separation_loss, tail_index_rank_loss)
from model.saml.meta_memory import MemoryOutput, MetaMemory


@dataclass
class FakeOutput:
    """The SAMLOutput attributes that saml_loss reads."""

    loc: torch.Tensor
    scale: torch.Tensor
    logits: torch.Tensor
    prob: torch.Tensor
    ti: torch.Tensor
    category: torch.Tensor
    kl: torch.Tensor
    memory: Optional[MemoryOutput]
    pooled_feature: torch.Tensor
    memory_bank: torch.Tensor
    tau: float
    ti_std: Optional[torch.Tensor] = None


def _output(loc: torch.Tensor, scale: Optional[torch.Tensor] = None,
            logits: Optional[torch.Tensor] = None, ti: Optional[torch.Tensor] = None,
            memory: Optional[MemoryOutput] = None, d: int = 4, c: int = 3) -> FakeOutput:
    b, k = loc.shape[:2]
    gen = torch.Generator().manual_seed(0)
    logits = torch.zeros(b, k) if logits is None else logits
    return FakeOutput(
        loc=loc, scale=torch.ones_like(loc) if scale is None else scale, logits=logits,
        prob=torch.softmax(logits, -1), ti=torch.zeros(b) if ti is None else ti,
        category=torch.arange(b) % c, kl=torch.tensor(0.0), memory=memory,
        pooled_feature=torch.randn(b, d, generator=gen),
        memory_bank=torch.randn(c, d, generator=gen), tau=5.0)


def _constant_modes(offsets: list[list[float]], tf: int) -> torch.Tensor:
    """``[B, K, Tf, 2]`` where mode k of sample b sits at x = offsets[b][k] at every step."""
    loc = torch.zeros(len(offsets), len(offsets[0]), tf, 2)
    loc[..., 0] = torch.tensor(offsets)[..., None]
    return loc


def test_wta_picks_the_min_ade_mode() -> None:
    loc = _constant_modes([[3.0, 1.0, -2.0], [0.5, 4.0, 0.1]], tf=4)
    fut = torch.zeros(2, 4, 2)
    terms = saml_loss(_output(loc), fut, torch.ones(2, 4), SAMLConfig())
    assert terms.best_mode.tolist() == [1, 2]
    torch.testing.assert_close(terms.ade, torch.tensor([1.0, 0.1]))
    assert not terms.ade.requires_grad


def test_laplace_nll_equals_hand_formula() -> None:
    loc = torch.zeros(1, 2, 2, 2)
    loc[0, 1] = torch.tensor([[1.0, 0.5], [2.0, 1.0]])  # mode 1 is the best
    loc[0, 0] = 10.0
    scale = torch.full((1, 2, 2, 2), 0.5)
    scale[0, 1, 1] = torch.tensor([2.0, 0.25])
    fut = torch.tensor([[[1.5, 0.0], [2.0, 2.0]]])
    terms = saml_loss(_output(loc, scale=scale), fut, torch.ones(1, 2),
                      SAMLConfig(reg_loss="laplace_nll"))
    step0 = (math.log(1.0) + 0.5 / 0.5) + (math.log(1.0) + 0.5 / 0.5)
    step1 = (math.log(4.0) + 0.0 / 2.0) + (math.log(0.5) + 1.0 / 0.25)
    assert terms.best_mode.tolist() == [1]
    assert terms.reg.item() == pytest.approx((step0 + step1) / 2, rel=1e-6)


def test_mse_variant_equals_hand_formula() -> None:
    loc = _constant_modes([[1.0, 5.0], [0.0, -3.0]], tf=2)
    fut = torch.tensor([[[0.0, 0.0], [2.0, 1.0]], [[0.0, 2.0], [0.0, 0.0]]])
    terms = saml_loss(_output(loc), fut, torch.ones(2, 2), SAMLConfig(reg_loss="mse"))
    assert terms.best_mode.tolist() == [0, 0]
    sample0 = ((1.0 ** 2) + (1.0 ** 2 + 1.0 ** 2)) / 2
    sample1 = (2.0 ** 2 + 0.0) / 2
    assert terms.reg.item() == pytest.approx((sample0 + sample1) / 2, rel=1e-6)


def test_mse_laplace_trains_locations_by_squared_error_and_scales_by_the_likelihood() -> None:
    loc = _constant_modes([[1.0, 5.0], [0.0, -3.0]], tf=2).requires_grad_(True)
    scale = torch.full((2, 2, 2, 2), 0.5, requires_grad=True)
    fut = torch.tensor([[[0.0, 0.0], [2.0, 1.0]], [[0.0, 2.0], [0.0, 0.0]]])
    cfg = SAMLConfig(reg_loss="mse_laplace")
    terms = saml_loss(_output(loc, scale=scale), fut, torch.ones(2, 2), cfg)
    mse = saml_loss(_output(loc, scale=scale), fut, torch.ones(2, 2), SAMLConfig(reg_loss="mse"))
    nll = saml_loss(_output(loc, scale=scale), fut, torch.ones(2, 2), SAMLConfig(reg_loss="laplace_nll"))
    assert terms.reg.item() == pytest.approx(mse.reg.item() + nll.reg.item(), rel=1e-6)
    g_loc, g_scale = torch.autograd.grad(terms.reg, [loc, scale])
    g_loc_mse, = torch.autograd.grad(mse.reg, [loc])
    g_scale_nll, = torch.autograd.grad(nll.reg, [scale])
    torch.testing.assert_close(g_loc, g_loc_mse)  # the likelihood does not pull the locations
    torch.testing.assert_close(g_scale, g_scale_nll)


def test_cls_term_is_negative_log_prob_of_best_mode() -> None:
    loc = _constant_modes([[3.0, 0.0, 2.0], [0.0, 1.0, 2.0]], tf=3)
    logits = torch.tensor([[0.2, -1.0, 2.0], [1.0, 0.0, 0.5]])
    cfg = SAMLConfig(lambda_cls=2.5)
    terms = saml_loss(_output(loc, logits=logits), torch.zeros(2, 3, 2), torch.ones(2, 3), cfg)
    p = torch.softmax(logits, -1)
    expected = -(math.log(p[0, 1].item()) + math.log(p[1, 0].item())) / 2
    assert terms.cls.item() == pytest.approx(expected, rel=1e-6)
    assert terms.task.item() == pytest.approx(terms.reg.item() + 2.5 * expected, rel=1e-6)


def test_soft_cls_target_is_softmax_of_negative_ade_over_temperature() -> None:
    # mode ADEs: sample 0 -> [3, 0, 2], sample 1 -> [0, 1, 2] (constant offsets, zero future)
    loc = _constant_modes([[3.0, 0.0, 2.0], [0.0, 1.0, 2.0]], tf=3)
    logits = torch.tensor([[0.2, -1.0, 2.0], [1.0, 0.0, 0.5]])
    cfg = SAMLConfig(cls_target="soft", cls_temperature=0.5)
    terms = saml_loss(_output(loc, logits=logits), torch.zeros(2, 3, 2), torch.ones(2, 3), cfg)
    log_p = torch.log_softmax(logits, -1)
    ade = torch.tensor([[3.0, 0.0, 2.0], [0.0, 1.0, 2.0]])
    q = torch.softmax(-ade / 0.5, -1)
    expected = -(q * log_p).sum(-1).mean().item()
    assert terms.cls.item() == pytest.approx(expected, rel=1e-6)
    hard = saml_loss(_output(loc, logits=logits), torch.zeros(2, 3, 2), torch.ones(2, 3),
                     SAMLConfig()).cls.item()
    assert terms.cls.item() != pytest.approx(hard, rel=1e-3)  # the runner-ups count


def test_expected_ade_term_adds_the_probability_weighted_ade_and_moves_only_the_logits() -> None:
    loc = _constant_modes([[3.0, 0.0, 2.0], [0.0, 1.0, 2.0]], tf=3).requires_grad_(True)
    logits = torch.tensor([[0.2, -1.0, 2.0], [1.0, 0.0, 0.5]], requires_grad=True)
    fut, mask = torch.zeros(2, 3, 2), torch.ones(2, 3)
    plain = saml_loss(_output(loc, logits=logits), fut, mask, SAMLConfig()).cls
    terms = saml_loss(_output(loc, logits=logits), fut, mask, SAMLConfig(cls_expected_ade=2.0))
    ade = torch.tensor([[3.0, 0.0, 2.0], [0.0, 1.0, 2.0]])
    expected = (torch.softmax(logits, -1) * ade).sum(-1).mean()
    assert terms.cls.item() == pytest.approx(plain.item() + 2.0 * expected.item(), rel=1e-6)
    extra = terms.cls - plain
    grad_loc, grad_logits = torch.autograd.grad(extra, [loc, logits], allow_unused=True)
    assert grad_loc is None or not grad_loc.abs().any()  # the ADEs are detached
    assert grad_logits.abs().sum() > 0


def test_mean_mode_term_regresses_mode_0_on_every_window() -> None:
    # mode ADEs: sample 0 -> [3, 0, 2] (mode 1 best), sample 1 -> [1, 2, 0.5] (mode 2 best)
    loc = _constant_modes([[3.0, 0.0, 2.0], [1.0, 2.0, 0.5]], tf=3).requires_grad_(True)
    fut, mask = torch.zeros(2, 3, 2), torch.ones(2, 3)
    plain = saml_loss(_output(loc), fut, mask, SAMLConfig(reg_loss="mse")).reg
    terms = saml_loss(_output(loc), fut, mask, SAMLConfig(reg_loss="mse", mean_mode_weight=0.5))
    assert terms.reg.item() == pytest.approx(plain.item() + 0.5 * (9.0 + 1.0) / 2, rel=1e-6)
    (grad,) = torch.autograd.grad(terms.reg - plain, [loc])
    assert grad[:, 0].abs().sum() > 0 and not grad[:, 1:].abs().any()  # mode 0 only, never best here
    assert terms.best_mode.tolist() == [1, 2]  # the winner is chosen as before


def test_cls_target_is_validated() -> None:
    with pytest.raises(ValueError, match="cls_target"):
        SAMLConfig(cls_target="fuzzy")
    with pytest.raises(ValueError, match="cls_temperature"):
        SAMLConfig(cls_temperature=0.0)
    with pytest.raises(ValueError, match="cls_expected_ade"):
        SAMLConfig(cls_expected_ade=-1.0)
    with pytest.raises(ValueError, match="mean_mode_weight"):
        SAMLConfig(mean_mode_weight=-1.0)


def test_rank_loss_zero_for_matching_sorted_values_and_hand_value_otherwise() -> None:
    assert tail_index_rank_loss(torch.tensor([2.0, 0.5, 1.0]),
                                torch.tensor([0.5, 1.0, 2.0])).item() == 0.0
    value = tail_index_rank_loss(torch.tensor([0.0, 1.0, 5.0]), torch.tensor([2.0, 0.5, 1.0]))
    assert value.item() == pytest.approx((0.5 + 0.0 + 3.0) / 3, rel=1e-6)

    loc = _constant_modes([[1.0, 2.0], [3.0, 4.0]], tf=2)
    ti = torch.tensor([3.0, 1.0], requires_grad=True)  # equals the sorted ADEs (1, 3)
    terms = saml_loss(_output(loc, ti=ti), torch.zeros(2, 2, 2), torch.ones(2, 2), SAMLConfig())
    assert terms.ti.item() == 0.0


def test_future_mask_is_respected() -> None:
    loc = _constant_modes([[0.0, 1.0]], tf=3)
    loc[0, 0, 2, 0] = 100.0  # mode 0 is far off only at the masked last step
    fut = torch.zeros(1, 3, 2)
    fut[0, :2, 0] = torch.tensor([0.2, 0.2])
    mask = torch.tensor([[True, True, False]])
    cfg = SAMLConfig(reg_loss="laplace_nll")
    terms = saml_loss(_output(loc), fut, mask, cfg)
    assert terms.best_mode.tolist() == [0]
    assert terms.ade.item() == pytest.approx(0.2, rel=1e-6)
    expected_nll = (math.log(2.0) + 0.2) + math.log(2.0)  # per step, x and y, b = 1
    assert terms.reg.item() == pytest.approx(expected_nll, rel=1e-6)
    fut_nan = fut.clone()
    fut_nan[0, 2] = float("nan")
    again = saml_loss(_output(loc), fut_nan, mask.float(), cfg)
    assert again.total.item() == pytest.approx(terms.total.item(), rel=1e-7)


def test_separation_loss_equals_hand_value() -> None:
    pooled = torch.tensor([[1.0, 0.0], [0.0, 2.0]])
    bank = torch.tensor([[1.0, 0.0], [1.0, 1.0]])
    category = torch.tensor([0, 0])
    tau, margin = 2.0, 0.5
    expected = 0.0
    cosines = [[1.0, 1 / math.sqrt(2)], [0.0, 1 / math.sqrt(2)]]
    for cos in cosines:
        logits = [tau * (cos[0] - margin), tau * cos[1]]
        expected += -logits[0] + math.log(sum(math.exp(v) for v in logits))
    value = separation_loss(pooled, bank, category, tau, margin)
    assert value.item() == pytest.approx(expected / 2, rel=1e-6)


def test_all_terms_finite_separate_and_composed() -> None:
    torch.manual_seed(0)
    cfg = SAMLConfig(d_model=4, btp_latent=2, num_categories=3, lambda1=0.7, lambda2=1.3,
                     w_sep=0.4, w_maml=2.0, lambda_cls=0.5)
    memory = MetaMemory(cfg).train()
    f_m = torch.randn(3, 2, 4, requires_grad=True)
    ti = torch.tensor([0.1, 0.9, 0.4], requires_grad=True)
    mem_out = memory(f_m, torch.randn(3, 2), torch.randn(3, 2), ti)
    loc = torch.randn(3, 2, 5, 2, requires_grad=True)
    log_scale = torch.zeros(3, 2, 5, 2, requires_grad=True)
    logits = torch.randn(3, 2, requires_grad=True)
    out = _output(loc, scale=log_scale.exp(), logits=logits, ti=ti, memory=mem_out, d=4)
    out.pooled_feature = f_m.mean(1)
    out.memory_bank = memory.memory.clone()
    out.kl = torch.tensor(2000.0, requires_grad=True)
    terms = saml_loss(out, torch.randn(3, 5, 2), torch.ones(3, 5), cfg, num_train=1000)
    assert isinstance(terms, LossTerms)
    floats = terms.as_floats()
    assert set(floats) == {"total", "task", "reg", "cls", "ti", "meta", "sep", "maml", "kl"}
    assert all(math.isfinite(v) for v in floats.values())
    assert floats["kl"] == pytest.approx(2.0, rel=1e-6)
    assert floats["maml"] == pytest.approx(mem_out.loss_proto_adapted.item(), rel=1e-7)
    assert floats["meta"] == pytest.approx(0.4 * floats["sep"] + 2.0 * floats["maml"], rel=1e-6)
    assert floats["task"] == pytest.approx(floats["reg"] + 0.5 * floats["cls"], rel=1e-6)
    assert floats["total"] == pytest.approx(
        floats["task"] + 0.7 * floats["ti"] + 1.3 * floats["meta"] + floats["kl"], rel=1e-6)
    assert floats["sep"] > 0 and floats["cls"] > 0

    terms.total.backward()
    for name, tensor in (("loc", loc), ("log_scale", log_scale), ("logits", logits),
                         ("ti", ti), ("f_m", f_m), ("kl", out.kl)):
        assert tensor.grad is not None and tensor.grad.abs().sum().item() > 0, name
        assert bool(torch.isfinite(tensor.grad).all()), name
    assert memory.phi_m[0].weight.grad.abs().sum().item() > 0


def test_kl_weight_defaults_and_absent_memory() -> None:
    loc = _constant_modes([[0.0]], tf=2)
    out = _output(loc)
    out.kl = torch.tensor(5000.0)
    terms = saml_loss(out, torch.zeros(1, 2, 2), torch.ones(1, 2), SAMLConfig())
    assert terms.kl.item() == pytest.approx(5000.0 * KL_WEIGHT_WITHOUT_NUM_TRAIN, rel=1e-6)
    assert terms.sep.item() == 0.0 and terms.maml.item() == 0.0  # no memory


def test_kl_num_train_replaces_the_split_size() -> None:
    out = _output(_constant_modes([[0.0]], tf=2))
    out.kl = torch.tensor(5000.0)
    fut, mask = torch.zeros(1, 2, 2), torch.ones(1, 2)
    own = saml_loss(out, fut, mask, SAMLConfig(), num_train=500)
    pooled = saml_loss(out, fut, mask, SAMLConfig(kl_num_train=50_000), num_train=500)
    assert own.kl.item() == pytest.approx(10.0) and pooled.kl.item() == pytest.approx(0.1)
    assert pooled.total.item() == pytest.approx(own.total.item() - 9.9, rel=1e-6)
    with pytest.raises(ValueError, match="kl_num_train"):
        SAMLConfig(kl_num_train=-1)


def test_bad_targets_raise_naming_the_field() -> None:
    out = _output(_constant_modes([[0.0, 1.0], [0.0, 1.0]], tf=3))
    with pytest.raises(ValueError, match="fut:"):
        saml_loss(out, torch.zeros(2, 4, 2), torch.ones(2, 4), SAMLConfig())
    with pytest.raises(ValueError, match="fut_mask: expected"):
        saml_loss(out, torch.zeros(2, 3, 2), torch.ones(2, 2), SAMLConfig())
    with pytest.raises(ValueError, match=r"fut_mask: sample\(s\) \[1\]"):
        saml_loss(out, torch.zeros(2, 3, 2), torch.tensor([[1.0, 1, 1], [0, 0, 0]]),
                  SAMLConfig())
    bad = torch.zeros(2, 3, 2)
    bad[1, 0, 1] = float("inf")
    message = r"fut: non-finite value at valid \(sample, step\) \[1, 0\]"
    with pytest.raises(ValueError, match=message):
        saml_loss(out, bad, torch.ones(2, 3), SAMLConfig())
    with pytest.raises(ValueError, match="num_train"):
        saml_loss(out, torch.zeros(2, 3, 2), torch.ones(2, 3), SAMLConfig(), num_train=0)
