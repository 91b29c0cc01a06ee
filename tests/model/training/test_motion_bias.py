import numpy as np
import pytest

from model.config import get_profile
from model.data.shards import ShardWriter
from model.scene import AgentTrack, Lane, Scene
from model.training.motion_bias import format_table, main, motion_bias
from model.transforms import build_sample

HW = get_profile("highway")


def accelerating_scene(i: int, v: float, a: float) -> Scene:
    t = np.arange(0.0, 8.0 + 1e-9, 0.1)
    x = v * t + 0.5 * a * t ** 2
    target = AgentTrack("t", "vehicle", t, x, np.zeros_like(t))
    lanes = [Lane("l0", [[-50.0, 0.0], [400.0, 0.0]])]
    return Scene(f"s{i}", [target], lanes, ["t"], t_now=3.0, source="test")


def write(path, windows):
    w = ShardWriter(path, "highway", "test", shard_size=8)
    for i, (v, a) in enumerate(windows):
        w.add(build_sample(accelerating_scene(i, v, a), "t", HW), {"split": 2})
    w.close()
    return f"sim:{path}"


def test_constant_accelerations_persist_and_constant_velocity_falls_behind(tmp_path):
    # speeds at t_now 3.0 s: 12 + 3 a, in the 10-15 m/s band for |a| <= 0.5
    spec = write(tmp_path / "acc", [(12.0, a) for a in np.linspace(-0.5, 0.5, 12)] +
                 [(25.0, 0.5)] * 12)
    report = motion_bias(spec, split="test")
    bands = {r["band"]: r for r in report["bands"]}
    assert set(bands) == {"10-15 m/s", "20-40 m/s", "all"}
    assert bands["10-15 m/s"]["windows"] == 12
    # the prior's acceleration decays over 1 s while these ones hold: c* well above 1
    assert bands["20-40 m/s"]["c_star"] > 1.5
    # constant velocity is behind by a T^2 / 2 = 0.5 * 0.5 * 25 = 6.25 m at 5 s
    assert bands["20-40 m/s"]["cv_bias_x_m"] == pytest.approx(-6.25, abs=0.2)
    assert bands["10-15 m/s"]["cv_bias_x_m"] == pytest.approx(0.0, abs=0.2)  # +/- a cancel
    assert "| 20-40 m/s | 12 |" in format_table(report)


def test_zero_accelerations_have_no_persistence_figure(tmp_path, capsys):
    spec = write(tmp_path / "cv", [(20.0, 0.0)] * 10)
    out = tmp_path / "bias.json"
    assert main(["--data", spec, "--json", str(out)]) == 0
    rows = {r["band"]: r for r in __import__("json").loads(out.read_text())["bands"]}
    assert rows["all"]["c_star"] is None and abs(rows["all"]["cv_bias_x_m"]) < 0.05
    assert "| all | 10 | — |" in capsys.readouterr().out
