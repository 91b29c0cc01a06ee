"""Export to ONNX and TorchScript: parity with eager PyTorch through the Predictor, the
pitfalls seen in other projects, and the manifest checks."""

import numpy as np
import onnx
import pytest
import torch

from model.config import ABLATIONS
from model.export.exporter import export_onnx, export_torchscript
from model.inference.manifest import ExportError, read_manifest
from model.inference.predictor import (
    MIN_AGENT_SLOTS, MIN_LANE_SLOTS, Predictor, batch_inputs, load_predictor, trim_padding,
)
from model.scene import AgentTrack, Lane, Scene
from model.training.trainer import TrainConfig, train
from model.transforms import collate
from tests.synthetic import SMALL_MODEL, synthetic_scene, write_synthetic_shards

POS_TOL, PROB_TOL = 1e-4, 1e-5


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    root = tmp_path_factory.mktemp("export")
    shards = write_synthetic_shards(root / "sim", n=96)
    train(TrainConfig(data=[f"sim:{shards}"], out=str(root / "run"), epochs=1, batch_size=16, max_steps=4,
                      progress=False, model_overrides=SMALL_MODEL))
    ckpt = root / "run" / "best.pt"
    export_onnx(ckpt, root / "m.onnx")
    export_torchscript(ckpt, root / "m.ts")
    return root, ckpt


@pytest.fixture(scope="module")
def predictors(trained):
    root, ckpt = trained
    return {"torch": load_predictor(ckpt, lane_cache=False),
            "torchscript": load_predictor(root / "m.ts", lane_cache=False),
            "onnx": load_predictor(root / "m.onnx", lane_cache=False)}


def random_scene(rng, n_agents, n_lanes, seed_id=0):
    t = np.arange(0, 3.01, 0.1)
    agents = []
    for i in range(n_agents):
        v = rng.uniform(-3, 30, 2)
        p0 = rng.uniform(-60, 60, 2)
        curve = rng.normal(0, 0.5, 2)
        agents.append(AgentTrack(f"a{i}", ["vehicle", "pedestrian", "cyclist"][i % 3] if i else "vehicle",
                                 t, p0[0] + v[0] * t + curve[0] * t ** 2, p0[1] + v[1] * t + curve[1] * t ** 2))
    lanes = [Lane(f"l{j}", np.cumsum(rng.uniform(-1, 6, (rng.integers(2, 30), 2)), 0) + rng.uniform(-80, 80, 2))
             for j in range(n_lanes)]
    return Scene(f"rand{seed_id}", agents, lanes, [a.id for a in agents if a.type == "vehicle"], t_now=3.0)


def scene_cases():
    rng = np.random.default_rng(0)
    return {
        "random": random_scene(rng, 12, 20, 1),
        "random_no_neighbours": random_scene(rng, 1, 10, 2),
        "random_no_lanes": random_scene(rng, 8, 0, 3),
        "alone_no_lanes": random_scene(rng, 1, 0, 4),
        "synthetic_highway": synthetic_scene(rng, 2),
    }


def compare(a: dict, b: dict):
    assert np.abs(a["loc"] - b["loc"]).max() <= POS_TOL
    assert np.abs(a["scale"] - b["scale"]).max() <= POS_TOL
    for k in ("prob", "ti", "ti_std"):
        assert np.abs(a[k] - b[k]).max() <= PROB_TOL, k
    assert np.abs(a["metrics"] - b["metrics"]).max() <= 1e-4 * max(1.0, np.abs(a["metrics"]).max())
    np.testing.assert_array_equal(a["category"], b["category"])


def assert_same_predictions(a: list, b: list):
    """World-frame predictions (``Predictor.predict``) within the parity bounds."""
    assert len(a) == len(b)
    for pa, pb in zip(a, b):
        assert pa.agent_id == pb.agent_id and len(pa.modes) == len(pb.modes)
        assert pa.tail_index == pytest.approx(pb.tail_index, abs=PROB_TOL)
        for ma, mb in zip(pa.modes, pb.modes):
            assert ma.probability == pytest.approx(mb.probability, abs=PROB_TOL)
            np.testing.assert_allclose(ma.x, mb.x, atol=POS_TOL)
            np.testing.assert_allclose(ma.y, mb.y, atol=POS_TOL)


@pytest.mark.parametrize("case", list(scene_cases()))
@pytest.mark.parametrize("backend", ["torchscript", "onnx"])
def test_backends_match_eager_at_batch_1_and_more(predictors, case, backend):
    from model.transforms import build_sample
    scene = scene_cases()[case]
    samples = [build_sample(scene, t, predictors["torch"].profile) for t in scene.target_ids]
    for rows in (samples[:1], samples * 3):  # batch 1 and a larger batch than traced (2)
        batch = collate(rows)
        for mc in (False, True):
            ref = predictors["torch"].run_batch(batch, mc)
            got = predictors[backend].run_batch(batch, mc)
            assert all(np.isfinite(v).all() for v in got.values())
            compare(ref, got)
            if mc:
                assert (got["ti_std"] > 0).all()


@pytest.mark.parametrize("case", ["random", "random_no_neighbours", "alone_no_lanes"])
@pytest.mark.parametrize("backend", ["torch", "torchscript", "onnx"])
def test_trimmed_padding_gives_the_same_outputs(predictors, case, backend):
    from model.transforms import build_sample
    p = predictors[backend]
    scene = scene_cases()[case]
    inputs = batch_inputs(collate([build_sample(scene, t, p.profile) for t in scene.target_ids]))
    trimmed, _ = trim_padding(inputs)
    agents = int(inputs["hist_mask"].any(-1).any(0).sum())
    lanes = int(inputs["lane_mask"].any(-1).any(0).sum())
    assert trimmed["hist"].shape[1] == max(agents, MIN_AGENT_SLOTS) < inputs["hist"].shape[1]
    assert trimmed["lanes"].shape[1] == max(lanes, MIN_LANE_SLOTS) < inputs["lanes"].shape[1]
    compare(p.backend.run(inputs, False), p.backend.run(trimmed, False))


def test_trim_keeps_every_used_slot_wherever_it_is():
    mask = np.zeros((2, 6, 3), dtype=bool)
    mask[0, 0] = mask[1, 0] = True
    mask[1, 3, 2] = True  # a gap before slot 3: slots 1-2 unused but kept
    lane_mask = np.zeros((2, 4, 5), dtype=bool)
    inputs = {"hist": np.zeros((2, 6, 3, 6)), "hist_mask": mask, "agent_type": np.zeros((2, 6)),
              "agent_size": np.zeros((2, 6, 2)), "lanes": np.zeros((2, 4, 5, 2)), "lane_mask": lane_mask}
    out, shapes = trim_padding(inputs, np.zeros((2, 4, 8)))
    assert out["hist"].shape == (2, 4, 3, 6) and out["agent_type"].shape == (2, 4)
    assert out["lanes"].shape == (2, MIN_LANE_SLOTS, 5, 2) and shapes.shape == (2, MIN_LANE_SLOTS, 8)


@pytest.mark.parametrize("backend", ["torch", "torchscript", "onnx"])
def test_lane_cache_matches_full_path_in_world_frame(trained, backend):
    root, ckpt = trained
    path = {"torch": ckpt, "torchscript": root / "m.ts", "onnx": root / "m.onnx"}[backend]
    cached, plain = load_predictor(path), load_predictor(path, lane_cache=False)
    scene = scene_cases()["random"]
    for _ in range(2):  # second call hits the cache
        a = cached.predict(scene, scene.target_ids)
        b = plain.predict(scene, scene.target_ids)
        assert_same_predictions(a, b)
    assert cached.lane_cache.hits == 1 and cached.lane_cache.misses == 1


def test_world_coordinates_far_from_origin_keep_precision(trained):
    """UTM-sized coordinates: shift the whole scene by 500 km; forecasts shift with it."""
    root, _ = trained
    p = load_predictor(root / "m.onnx")
    scene = scene_cases()["random"]
    shift = np.array([512345.0, 4_123_456.0])
    moved = Scene(scene.scene_id, [AgentTrack(a.id, a.type, a.t, a.x + shift[0], a.y + shift[1]) for a in scene.agents],
                  [Lane(lane.id, lane.points + shift) for lane in scene.lanes], scene.target_ids, scene.t_now)
    a, b = p.predict(scene, scene.target_ids[:2]), p.predict(moved, scene.target_ids[:2])
    for pa, pb in zip(a, b):
        np.testing.assert_allclose(pb.modes[0].x - shift[0], pa.modes[0].x, atol=1e-3)
        assert pb.tail_index == pytest.approx(pa.tail_index, abs=1e-4)


def test_onnx_graphs_use_only_standard_ops_and_correct_grus(trained):
    root, _ = trained
    m = read_manifest(root / "m.onnx")
    for role, f in m["files"].items():
        graph = onnx.load(str(root / f["file"])).graph
        ops = {n.op_type for n in graph.node}
        assert all(n.domain in ("", "ai.onnx") for n in graph.node), role
        assert not ops & {"RandomNormal", "RandomNormalLike", "RandomUniform", "RandomUniformLike", "Multinomial", "ATen"}
        grus = [n for n in graph.node if n.op_type == "GRU"]
        assert grus, role
        for n in grus:  # PyTorch's GRU applies the reset gate after the linear map
            lbr = {a.name: a.i for a in n.attribute}.get("linear_before_reset")
            assert lbr == 1, (role, n.name)
        names = {i.name for i in graph.input}
        assert "hist" in names or "lanes" in names


def test_manifest_carries_constants_and_refuses_tampering(trained, tmp_path):
    root, ckpt = trained
    m = read_manifest(root / "m.onnx")
    raw = torch.load(ckpt, weights_only=False)
    assert m["normalization"]["mean"] == raw["normalization"]["mean"]
    assert m["percentiles"] == raw["percentiles"] and m["profile"]["name"] == "highway"
    assert m["source_checkpoint"]["weights_sha256"] == raw["manifest"]["weights_sha256"]
    embedded = {p.key: p.value for p in onnx.load(str(root / "m.onnx")).metadata_props}
    assert "saml_manifest" in embedded
    import shutil
    for f in root.glob("m.*"):
        shutil.copy(f, tmp_path / f.name)
    (tmp_path / "m.cached.onnx").write_bytes(b"broken")
    with pytest.raises(ExportError, match="sha256"):
        load_predictor(tmp_path / "m.onnx")
    (tmp_path / "m.onnx.manifest.json").unlink()
    with pytest.raises(ExportError, match="manifest"):
        load_predictor(tmp_path / "m.onnx")
    with pytest.raises(ValueError, match="onnx backend"):
        load_predictor(root / "m.onnx", backend="torch")


@pytest.mark.parametrize("ablation, options", [(a, {}) for a in ABLATIONS if a != "none"]
                         + [("none", {"maml_task": "sample"}), ("none", {"csm_rho": "tracked"})])
def test_every_ablation_exports_and_matches(tmp_path, ablation, options):
    shards = write_synthetic_shards(tmp_path / "sim", n=48)
    train(TrainConfig(data=[f"sim:{shards}"], out=str(tmp_path / "run"), epochs=1, batch_size=16, max_steps=1,
                      progress=False, ablation=ablation, model_overrides={**SMALL_MODEL, **options}))
    ckpt = tmp_path / "run" / "best.pt"
    export_onnx(ckpt, tmp_path / "m.onnx", roles=("full",))
    ref = Predictor.from_checkpoint(ckpt, lane_cache=False)
    from model.inference.predictor import OnnxBackend, mc_noise_matrix
    onnx_backend = OnnxBackend({"full": tmp_path / "m.onnx"}, mc_noise_matrix(1, 1, 0))
    scene = scene_cases()["random"]
    from model.transforms import build_sample
    batch = collate([build_sample(scene, t, ref.profile) for t in scene.target_ids])
    inputs = batch_inputs(batch)
    compare(ref.backend.run(inputs, False), onnx_backend.run(inputs, False))


@pytest.fixture(scope="module")
def sumo_windows(tmp_path_factory):
    """Real SUMO highway windows (a small set: 2 runs)."""
    pytest.importorskip("libsumo")
    from model.data.sim import simulate
    from model.data.sim.settings import SimConfig
    from model.data.shards import ShardDataset

    out = tmp_path_factory.mktemp("sumo") / "sim"
    simulate("highway", 24, 11, out, workers=1, progress=False, config=SimConfig.for_profile("highway", min_runs=2))
    ds = ShardDataset(out)
    return [ds[i] for i in range(len(ds))]


@pytest.mark.parametrize("backend", ["torchscript", "onnx"])
def test_backends_match_eager_on_simulated_windows(predictors, sumo_windows, backend):
    assert len(sumo_windows) >= 16
    for rows in (sumo_windows[:1], sumo_windows[:16]):
        batch = collate(rows)
        compare(predictors["torch"].run_batch(batch), predictors[backend].run_batch(batch))


def test_node_counts_cover_every_graph_and_the_cache_saves_the_lane_encoder(trained):
    from bench.model import onnx_node_counts

    root, _ = trained
    counts = onnx_node_counts(str(root / "m.onnx"))
    assert set(counts) == {"full", "mc", "lane_shapes", "cached"}
    assert all(n > 0 for n in counts.values())
    assert counts["cached"] < counts["full"] < counts["mc"]


@pytest.mark.parametrize("model_dir", ["highway", "urban"])
def test_shipped_checkpoints_meet_the_parity_bounds(tmp_path, model_dir):
    """The trained default models, not only tiny ones: their Tail Index once differed by 1e-3
    between backends (fusion weights from float32 KL sums over thousands of weights)."""
    from pathlib import Path

    from bench.model import typical_scene
    from model.transforms import build_sample

    ckpt = Path(__file__).resolve().parents[3] / "models" / model_dir / "model.pt"
    export_onnx(ckpt, tmp_path / "m.onnx", roles=("full", "mc"))
    export_torchscript(ckpt, tmp_path / "m.ts")
    ref = load_predictor(ckpt, lane_cache=False)
    rng = np.random.default_rng(3)
    scenes = [typical_scene(ref.profile, int(rng.integers(0, 33)), int(rng.integers(0, 65)), seed=i) for i in range(3)]
    batch = collate([build_sample(s, "target", ref.profile) for s in scenes])
    for path in (tmp_path / "m.onnx", tmp_path / "m.ts"):
        got = load_predictor(path, lane_cache=False)
        for mc in (False, True):
            compare(ref.run_batch(batch, mc), got.run_batch(batch, mc))


def test_bench_reuses_an_export_only_from_the_same_checkpoint_and_code(trained, tmp_path):
    import json

    from bench.model import _export_is_current

    root, ckpt = trained
    assert _export_is_current(str(root / "m.onnx"), str(ckpt))
    other = tmp_path / "other.pt"
    other.write_bytes(ckpt.read_bytes() + b"\0")
    assert not _export_is_current(str(root / "m.onnx"), str(other))
    export_onnx(ckpt, tmp_path / "old.onnx", roles=("full",))
    side = tmp_path / "old.onnx.manifest.json"
    m = json.loads(side.read_text())
    m["exporter_version"] = "0.0.1+0000000"
    side.write_text(json.dumps(m))
    assert not _export_is_current(str(tmp_path / "old.onnx"), str(ckpt))
    assert not _export_is_current(str(tmp_path / "missing.onnx"), str(ckpt))


@pytest.mark.parametrize("backend", ["torch", "onnx"])
def test_calls_of_different_scenes_share_one_forward(trained, backend):
    root, ckpt = trained
    p = load_predictor(ckpt if backend == "torch" else root / "m.onnx")
    cases = scene_cases()
    calls = [(cases["random"], cases["random"].target_ids[:3], 2), (cases["alone_no_lanes"], [], None),
             (cases["synthetic_highway"], cases["synthetic_highway"].target_ids[:2], None),
             (cases["random_no_lanes"], cases["random_no_lanes"].target_ids[:1], 1)]
    batched = p.run_prepared([p.prepare(s, t, k) for s, t, k in calls])
    assert [len(b) for b in batched] == [len(t) for _, t, _ in calls] and len(batched[0]) == 3
    for (scene, targets, k), got in zip(calls, batched):
        alone = p.predict(scene, targets, k)
        assert [g.agent_id for g in got] == targets
        assert all(len(g.modes) == (k or p.num_modes) for g in got)
        assert_same_predictions(alone, got)
    with pytest.raises(ValueError, match="cannot share a forward"):
        p.run_prepared([p.prepare(cases["random"], cases["random"].target_ids[:1]),
                        p.prepare(cases["random"], cases["random"].target_ids[:1], mc=True)])


def test_onnx_backend_refuses_inputs_that_would_abort_onnx_runtime(trained):
    """A GRU over zero sequences aborts the process in ONNX Runtime: the backend names the axis
    instead (the predictor never sends such inputs: ``trim_padding`` keeps the minimum slots)."""
    from model.transforms import build_sample

    root, _ = trained
    p = load_predictor(root / "m.onnx", lane_cache=False)
    scene = scene_cases()["random"]
    inputs = batch_inputs(collate([build_sample(scene, scene.target_ids[0], p.profile)]))
    alone = {k: v[:, :1] if k in ("hist", "hist_mask", "agent_type", "agent_size") else v for k, v in inputs.items()}
    no_lanes = {k: v[:, :0] if k in ("lanes", "lane_mask") else v for k, v in inputs.items()}
    with pytest.raises(ValueError, match="hist: .*agent slots"):
        p.backend.run(alone, False)
    with pytest.raises(ValueError, match="lanes: .*full graph"):
        p.backend.run(no_lanes, False)
    with pytest.raises(ValueError, match="lanes: .*mc graph"):
        p.backend.run(no_lanes, True)
    shapes = np.zeros((1, 0, p.backend.lane_shapes(inputs["lanes"], inputs["lane_mask"]).shape[-1]), np.float32)
    assert np.isfinite(p.backend.run_cached(no_lanes, shapes)["loc"]).all()  # no lane GRU in the cached graph

