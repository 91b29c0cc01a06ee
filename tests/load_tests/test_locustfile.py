"""``locust -f load_tests/locustfile.py`` headless against the in-process service: bounded by
time and by request count, loopback only, every answer checked."""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
import time
from pathlib import Path

import pytest

# The optional 'load' extra. Never import it here: `import locust` gevent-monkey-patches the
# process, which would hang the threads and event loops of the in-process servers.
pytestmark = pytest.mark.skipif(importlib.util.find_spec("locust") is None, reason="locust is not installed")

REPO = Path(__file__).resolve().parents[2]
LOCUST = [sys.executable, "-m", "locust", "-f", str(REPO / "load_tests" / "locustfile.py"), "--headless",
          "--only-summary", "--loglevel", "WARNING"]


def run_locust(*args: str, timeout: float = 60) -> subprocess.CompletedProcess:
    return subprocess.run([*LOCUST, *args], cwd=REPO, capture_output=True, text=True, timeout=timeout)


def stats(prefix: Path) -> dict[str, tuple[int, int]]:
    """(requests, failures) per stats row, from ``--json-file`` (written once, at the end)."""
    return {e["name"]: (e["num_requests"], e["num_failures"]) for e in json.loads(Path(f"{prefix}.json").read_text())}


def test_a_timed_run_of_every_size_has_no_failures(load_service, scene_shards, tmp_path):
    url = f"http://127.0.0.1:{load_service.runtime.http_port}"
    r = run_locust("-u", "3", "-r", "3", "-t", "4s", "--host", url, "--scene-data", str(scene_shards),
                   "--user-rate", "2", "--json-file", str(tmp_path / "run"))
    assert r.returncode == 0, r.stderr[-3000:]
    rows = stats(tmp_path / "run")
    assert rows and set(rows) <= {"/predict [small]", "/predict [typical]", "/predict [dense]"}
    assert sum(n for n, _ in rows.values()) >= 6 and all(f == 0 for _, f in rows.values())


def test_the_request_count_bounds_a_run(load_service, scene_shards, tmp_path):
    url = f"http://127.0.0.1:{load_service.runtime.http_port}"
    t0 = time.monotonic()
    r = run_locust("-u", "2", "-r", "2", "-t", "40s", "--host", url, "--scene-data", str(scene_shards),
                   "--scene-size", "small", "--user-rate", "10", "--max-requests", "8",
                   "--json-file", str(tmp_path / "n"))
    assert r.returncode == 0, r.stderr[-3000:]
    assert time.monotonic() - t0 < 30  # stopped by the count, not by -t
    requests, failures = stats(tmp_path / "n")["/predict [small]"]
    assert 8 <= requests <= 10 and failures == 0  # each user may finish the request it began


def test_a_remote_host_is_refused_before_any_request(scene_shards):
    r = run_locust("-u", "1", "-t", "2s", "--host", "http://192.0.2.1:8000", "--scene-data", str(scene_shards))
    assert r.returncode == 2
    assert "'192.0.2.1' is not a loopback address" in r.stderr
