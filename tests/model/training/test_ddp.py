"""Two-process DDP (gloo, CPU) through torchrun, as a user would launch it."""

import os
import subprocess
import sys
from pathlib import Path

from tests.synthetic import write_synthetic_shards

REPO = Path(__file__).resolve().parents[3]


def test_two_ranks_end_with_identical_weights(tmp_path):
    shards = write_synthetic_shards(tmp_path / "sim", n=120)
    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "torch.distributed.run", "--standalone", "--nproc_per_node", "2",
           "-m", "model.cli", "train", "--data", f"sim:{shards}", "--profile", "highway",
           "--epochs", "1", "--batch-size", "8", "--max-steps", "4", "--out", str(out), "--quiet",
           "--model-config", '{"d_model": 32, "btp_hidden": 32, "btp_latent": 16}']
    env = {**os.environ, "OMP_NUM_THREADS": "1", "PYTHONPATH": str(REPO)}
    res = subprocess.run(cmd, cwd=REPO, env=env, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-4000:]
    r0 = (out / "rank0_weights.sha256").read_text()
    r1 = (out / "rank1_weights.sha256").read_text()
    assert r0 == r1 and len(r0.strip()) == 64
    assert (out / "best.pt").is_file()
