import numpy as np
import pytest

from model.metrics import compute_metrics, mode_errors, worst_case


def case():
    # one sample, 3 modes over 5 steps along x; ground truth at y = 0
    gt = np.stack([np.arange(1, 6, dtype=float), np.zeros(5)], -1)[None]
    modes = np.stack([gt[0] + [0, 1.0], gt[0] + [0, 3.0], gt[0] + [0, 0.5]])[None]  # errors 1, 3, 0.5
    prob = np.array([[0.2, 0.7, 0.1]])
    return modes, prob, gt, np.ones((1, 5), bool)


def test_top_k_uses_probability_not_ground_truth():
    err = mode_errors(*case())
    np.testing.assert_allclose(err.ade[0], [3.0, 1.0, 0.5])  # sorted by probability
    m = compute_metrics(err, dt=1.0)
    assert m["minADE_1"] == pytest.approx(3.0)      # most likely mode, not the best one
    assert m["minADE_5"] == pytest.approx(0.5)      # all 3 modes
    assert m["k_clipped"] == {"5": 3, "10": 3}
    assert m["MR_1"] == 1.0 and m["MR_5"] == 0.0
    assert m["RMSE_1s"] == pytest.approx(3.0) and m["RMSE_5s"] == pytest.approx(3.0)


def test_fde_uses_last_valid_step_and_ade_ignores_masked_steps():
    modes, prob, gt, mask = case()
    modes = modes.copy()
    modes[0, :, 4] += [0, 100.0]  # corrupt the last step
    mask[0, 4] = False
    err = mode_errors(modes, prob, gt, mask)
    np.testing.assert_allclose(err.fde[0], [3.0, 1.0, 0.5])
    np.testing.assert_allclose(err.ade[0], [3.0, 1.0, 0.5])


def test_miss_rate_variants():
    gt = np.zeros((1, 4, 2))
    # ends exactly at the ground truth but strays 5 m in the middle
    mode = np.array([[[0, 0], [0, 5], [0, 0], [0, 0]]], float)[None]
    m = compute_metrics(mode_errors(mode, np.ones((1, 1)), gt, np.ones((1, 4), bool)), dt=1.0)
    assert m["MR_1"] == 0.0 and m["MR_1_maxdist"] == 1.0


def test_rmse_is_pooled_over_samples():
    gt = np.zeros((2, 2, 2))
    loc = np.zeros((2, 1, 2, 2))
    loc[0, 0, :, 0] = 3.0
    loc[1, 0, :, 0] = 4.0
    m = compute_metrics(mode_errors(loc, np.ones((2, 1)), gt, np.ones((2, 2), bool)), dt=1.0)
    assert m["RMSE_2s"] == pytest.approx(np.sqrt((9 + 16) / 2))  # not the mean of RMSEs (3.5)


def test_rmse_skips_seconds_between_steps():
    m = compute_metrics(mode_errors(np.zeros((1, 1, 12, 2)), np.ones((1, 1)), np.ones((1, 12, 2)),
                                    np.ones((1, 12), bool)), dt=0.4)
    assert "RMSE_2s" in m and "RMSE_4s" in m and "RMSE_1s" not in m


def test_worst_case_top_percent():
    score = np.arange(200, dtype=float)  # sample i has error i
    w = worst_case(score, score, 2 * score)
    assert w["worst_top1"] == {"minADE_5": 198.5, "minFDE_5": 397.0}  # top 2 of 200
    assert w["worst_top5"]["minADE_5"] == pytest.approx(np.mean(np.arange(190, 200)))


def test_rank_by_option_changes_the_subset():
    rng = np.random.default_rng(0)
    loc = rng.normal(size=(300, 5, 6, 2)) * 3
    err = mode_errors(loc, rng.random((300, 5)), np.zeros((300, 6, 2)), np.ones((300, 6), bool))
    a, f = compute_metrics(err, 1.0, "minADE_5"), compute_metrics(err, 1.0, "minFDE_5")
    assert a["worst_top1"]["minADE_5"] >= f["worst_top1"]["minADE_5"]
    assert f["worst_top1"]["minFDE_5"] >= a["worst_top1"]["minFDE_5"]
    with pytest.raises(ValueError):
        compute_metrics(err, 1.0, "RMSE")
