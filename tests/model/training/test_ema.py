import pytest
import torch

from model.inference.checkpoint import read_checkpoint
from model.training.ema import WeightEMA
from model.training.trainer import TrainConfig, train
from tests.synthetic import SMALL_MODEL

STEPS_PER_EPOCH = 84 // 16  # the shards fixture's 84 training windows, batch 16


def _linear(value: float) -> torch.nn.Linear:
    m = torch.nn.Linear(2, 1)
    with torch.no_grad():
        m.weight.fill_(value)
        m.bias.fill_(value)
    return m


def test_the_average_is_a_running_mean_until_the_decay_then_an_exponential_one():
    m = _linear(0.0)
    ema = WeightEMA(m, 0.75)  # a mean over 1 / (1 - 0.75) = 4 steps
    for value in (1.0, 2.0, 3.0):  # the weights after steps 1, 2, 3 (the start, 0, is forgotten)
        with torch.no_grad():
            m.weight.fill_(value)
        ema.update(m)
    assert ema.shadow["weight"] == pytest.approx(torch.full((1, 2), 2.0))  # (1 + 2 + 3) / 3
    assert ema.current_decay() == 0.75  # min(0.75, 3 / 4)
    with torch.no_grad():
        m.weight.fill_(6.0)
    ema.update(m)
    assert ema.shadow["weight"] == pytest.approx(torch.full((1, 2), 0.75 * 2.0 + 0.25 * 6.0))
    assert ema.current_decay() == 0.75


def test_applied_swaps_the_average_in_and_restores_the_live_weights():
    m = _linear(2.0)
    ema = WeightEMA(m, 0.9)
    with torch.no_grad():
        m.weight.fill_(5.0)
    with ema.applied(m):
        assert torch.equal(m.weight, torch.full((1, 2), 2.0))
    assert torch.equal(m.weight, torch.full((1, 2), 5.0))


def test_frozen_parameters_are_not_averaged_and_a_bad_decay_is_refused():
    m = _linear(1.0)
    m.bias.requires_grad_(False)
    assert set(WeightEMA(m, 0.9).shadow) == {"weight"}
    for bad in (0.0, 1.0, -0.1):
        with pytest.raises(ValueError, match="--ema"):
            WeightEMA(m, bad)


def test_best_holds_the_average_last_the_live_weights_and_resume_continues_both(shards, tmp_path):
    out = tmp_path / "ema"
    tc = TrainConfig(data=[f"sim:{shards}"], out=str(out), epochs=1, batch_size=16, warmup_steps=2,
                     progress=False, model_overrides=SMALL_MODEL, ema_decay=0.9)
    train(tc)
    last, best = read_checkpoint(out / "last.pt"), read_checkpoint(out / "best.pt")
    assert last["ema"]["updates"] == STEPS_PER_EPOCH
    shadow = last["ema"]["shadow"]
    name = "decoder.offset_head.0.weight"
    assert torch.equal(best["state_dict"][name], shadow[name])  # one epoch: best.pt is its average
    assert not torch.equal(last["state_dict"][name], shadow[name])  # last.pt: the live weights

    train(TrainConfig(**{**tc.__dict__, "epochs": 2, "resume": True}))
    assert read_checkpoint(out / "last.pt")["ema"]["updates"] == 2 * STEPS_PER_EPOCH


def test_resume_with_ema_refuses_a_run_written_without_it(shards, tmp_path):
    out = tmp_path / "plain"
    tc = TrainConfig(data=[f"sim:{shards}"], out=str(out), epochs=1, batch_size=16, warmup_steps=2,
                     progress=False, model_overrides=SMALL_MODEL)
    train(tc)
    with pytest.raises(ValueError, match="without --ema"):
        train(TrainConfig(**{**tc.__dict__, "epochs": 2, "resume": True, "ema_decay": 0.9}))
    with pytest.raises(ValueError, match="--ema 1.5"):
        train(TrainConfig(**{**tc.__dict__, "out": str(tmp_path / "bad"), "ema_decay": 1.5}))
