import numpy as np
import pytest

from model.training.mode_choice import mode_choice


def _two_mode_case():
    """2 windows, 2 modes, 5 steps at dt 0.2 (1 s): mode 0 is off by 3 m, mode 1 by 1 m (window 0)
    and 4 m / 2 m (window 1); the classifier ranks mode 0 first in both."""
    fut = np.zeros((2, 5, 2))
    loc = np.zeros((2, 2, 5, 2))
    loc[0, 0, :, 0], loc[0, 1, :, 0] = 3.0, 1.0
    loc[1, 0, :, 1], loc[1, 1, :, 1] = 4.0, -2.0
    prob = np.array([[0.7, 0.3], [0.6, 0.4]])
    return loc, prob, fut, np.ones((2, 5), bool)


def test_rmse_of_most_likely_and_of_the_oracle_by_hand():
    out = mode_choice(*_two_mode_case(), dt=0.2)
    assert out["RMSE_1s"] == pytest.approx(np.sqrt((9 + 16) / 2))
    assert out["oracle_RMSE_1s"] == pytest.approx(np.sqrt((1 + 4) / 2))
    assert out["top_mode_share"] == [1.0, 0.0]
    assert out["best_mode_share"] == [0.0, 1.0]


def test_log_prob_spread_over_windows_and_over_modes():
    out = mode_choice(*_two_mode_case(), dt=0.2)
    log_p = np.log([[0.7, 0.3], [0.6, 0.4]])
    assert out["log_prob_std_windows"] == pytest.approx(log_p.std(0).mean())
    assert out["log_prob_std_modes"] == pytest.approx(log_p.std(1).mean())


def test_unobserved_final_step_is_left_out_of_the_pool():
    loc, prob, fut, mask = _two_mode_case()
    mask[1, -1] = False
    out = mode_choice(loc, prob, fut, mask, dt=0.2)
    assert out["RMSE_1s"] == pytest.approx(3.0)
    assert out["oracle_RMSE_1s"] == pytest.approx(1.0)
