import json

import numpy as np
import torch

from bench.neighbour_budget import main, nearest_neighbours
from model.config import get_profile
from model.transforms import build_sample, collate
from tests.synthetic import synthetic_scene


def _batch():
    rng = np.random.default_rng(3)
    hw = get_profile("highway")
    return collate([build_sample(synthetic_scene(rng, i), "tgt", hw) for i in range(6)])


def test_nearest_neighbours_keeps_the_target_and_the_first_slots():
    b = _batch()
    cut = nearest_neighbours(b, 1)
    assert cut.hist.shape[1] == 2
    assert torch.equal(cut.hist, b.hist[:, :2]) and torch.equal(cut.agent_type, b.agent_type[:, :2])
    assert torch.equal(nearest_neighbours(b, 32).hist, b.trimmed().hist)


def test_the_reference_row_does_not_move_and_a_cut_one_is_scored(tiny_checkpoint, scene_shards, tmp_path):
    out = tmp_path / "nb.json"
    assert main(["--checkpoint", str(tiny_checkpoint), "--data", f"sim:{scene_shards}", "--split", "train",
                 "--max-samples", "40", "--neighbours", "32,1", "--json", str(out)]) == 0
    rows = json.loads(out.read_text())["rows"]
    assert rows["32"]["tail_index_shift_max"] == 0.0 and rows["32"]["category_changed_share"] == 0.0
    assert rows["1"]["tail_index_shift_max"] > 0.0  # the neighbours feed the tail metrics
    assert np.isfinite(rows["1"]["minADE_5"])
