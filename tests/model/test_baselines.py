import numpy as np
import pytest
import torch

from model.baselines import predict_baseline
from model.config import get_profile
from model.scene import AgentTrack, Scene
from model.transforms import build_sample, collate

HW = get_profile("highway")


def batch_for(x, y):
    t = np.arange(0, 8.01, 0.1)
    tr = AgentTrack("a", "vehicle", t, x(t), y(t))
    return collate([build_sample(Scene("s", [tr], [], ["a"], t_now=3.0), "a", HW)])


def test_cv_on_straight_motion_is_exact():
    b = batch_for(lambda t: 20 * t, lambda t: 0 * t)
    loc, prob = predict_baseline("cv", b, HW.dt, HW.future_steps)
    assert loc.shape == (1, 1, 25, 2) and prob.item() == 1.0
    torch.testing.assert_close(loc[0, 0], b.fut[0], atol=0.05, rtol=0)


def test_ca_on_constant_acceleration():
    b = batch_for(lambda t: 10 * t + 0.5 * 2.0 * t ** 2, lambda t: 0 * t)
    cv, _ = predict_baseline("cv", b, HW.dt, HW.future_steps)
    ca, _ = predict_baseline("ca", b, HW.dt, HW.future_steps)
    err_cv = (cv[0, 0] - b.fut[0]).norm(dim=-1)[-1]
    err_ca = (ca[0, 0] - b.fut[0]).norm(dim=-1)[-1]
    assert err_cv == pytest.approx(0.5 * 2.0 * 5 ** 2, rel=0.05)  # 25 m behind
    assert err_ca < 0.5


def test_ctrv_on_a_circle():
    r, v = 50.0, 10.0
    b = batch_for(lambda t: r * np.sin(v * t / r), lambda t: r - r * np.cos(v * t / r))
    ctrv, _ = predict_baseline("ctrv", b, HW.dt, HW.future_steps)
    cv, _ = predict_baseline("cv", b, HW.dt, HW.future_steps)
    e_ctrv = (ctrv[0, 0] - b.fut[0]).norm(dim=-1)[-1]
    e_cv = (cv[0, 0] - b.fut[0]).norm(dim=-1)[-1]
    assert e_ctrv < 1.0 < e_cv


def test_unknown_baseline():
    with pytest.raises(ValueError, match="baseline"):
        predict_baseline("lstm", batch_for(lambda t: t, lambda t: t), HW.dt, 25)
