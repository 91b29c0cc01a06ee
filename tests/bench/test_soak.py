"""The soak's memory arithmetic (the soak itself is optional: ``python -m bench.soak``)."""

from __future__ import annotations

import os

import pytest

from load_tests.server_process import rss_bytes
from bench.soak import growth_sentence, main, rss_growth

MIB = 2**20


def test_growth_and_slope_are_measured_after_the_warmup():
    # 100 MiB during a 60 s warm-up spike to 300, then 200 MiB growing 1 MiB per minute
    samples = [(0.0, 100 * MIB), (30.0, 300 * MIB)] + [(60.0 + 60.0 * k, (200 + k) * MIB) for k in range(11)]
    g = rss_growth(samples, warmup_s=60.0)
    assert g["rss_after_warmup_mib"] == 200.0 and g["rss_end_mib"] == 210.0
    assert g["growth_after_warmup_mib"] == 10.0 and g["slope_mib_per_min"] == pytest.approx(1.0)
    assert g["rss_max_mib"] == 300.0 and g["samples"] == 13
    assert g["growth_after_warmup_pct"] == 5.0 and g["max_growth_pct"] == 5.0  # 10 of 200 MiB
    assert g["growth_under_limit"] is False  # the goal is growth *under* 5 %
    with pytest.raises(ValueError, match="fewer than 2 RSS samples after the 60.0 s warm-up"):
        rss_growth(samples[:3], warmup_s=60.0)


def test_rss_of_this_process():
    assert 10 * MIB < rss_bytes(os.getpid()) < 64 * 1024 * MIB
    with pytest.raises(FileNotFoundError):
        rss_bytes(2**22 + 12345)


def test_the_soak_is_bounded(capsys):
    with pytest.raises(SystemExit):
        main(["--minutes", "500"])
    assert "--minutes must be in (0, 240]" in capsys.readouterr().err


def test_growth_is_a_percentage_of_the_post_warmup_rss_against_the_goal():
    samples = [(0.0, 150 * MIB)] + [(60.0 + 60.0 * k, int((400 + 1.5 * k) * MIB)) for k in range(5)]
    g = rss_growth(samples, warmup_s=60.0)  # 400 -> 406 MiB: 1.5 %
    assert g["growth_after_warmup_pct"] == 1.5 and g["growth_under_limit"] is True
    assert "growth 6.0 MiB = 1.5 % of the post-warm-up RSS, under the 5 % goal" in growth_sentence(g, 1.0)
    g = rss_growth(samples, warmup_s=60.0, max_growth_pct=1.0)
    assert g["growth_under_limit"] is False and "NOT under the 1 % goal" in growth_sentence(g, 1.0)
    shrinking = rss_growth([(60.0, 400 * MIB), (120.0, 396 * MIB)], warmup_s=60.0)
    assert shrinking["growth_after_warmup_pct"] == -1.0 and shrinking["growth_under_limit"] is True
