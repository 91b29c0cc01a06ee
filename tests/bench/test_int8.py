import numpy as np

from bench.int8 import _ade


def test_int8_bench_ade_is_min_over_modes_and_the_most_likely_modes() -> None:
    # one window, two modes at constant x offsets 1 and 3 from a zero future; mode 1 most likely
    loc = np.zeros((1, 2, 4, 2))
    loc[0, 0, :, 0], loc[0, 1, :, 0] = 1.0, 3.0
    out = {"loc": loc, "prob": np.array([[0.2, 0.8]])}
    mask = np.array([[1.0, 1.0, 1.0, 0.0]])
    min_ade, top1_ade = _ade(out, np.zeros((1, 4, 2)), mask)
    assert min_ade.tolist() == [1.0] and top1_ade.tolist() == [3.0]
