"""Locust load for REST ``POST /predict`` with simulation scenes of three sizes.

    locust -f load_tests/locustfile.py --headless -u 20 -r 5 -t 30s --host http://127.0.0.1:8000 \\
        [--scene-data data/sim-highway] [--scene-size mix|small|typical|dense] [--user-rate 5] \\
        [--max-requests 10000] [--json-file out/locust]

Each user sends at most ``--user-rate`` requests per second (``constant_throughput``), so ``-u``
times the rate is the offered load when the server keeps up. Locust users wait for their answer
before the next request (closed loop): for latency at a fixed rate use the open-loop client
(``python -m load_tests.rest_client`` or ``saml bench service``). Every run is bounded: ``-t``
(default ``--max-seconds`` 300 when absent) and ``--max-requests``; the host must be loopback.
``--json-file`` writes exact totals at the end (locust's ``--csv`` is refreshed periodically).
``mix`` weighs small : typical : dense as 3 : 6 : 1; each size is its own stats row.
"""

from __future__ import annotations

import json
import logging
import random
import sys
from pathlib import Path

from locust import FastHttpUser, constant_throughput, events, task

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # locust -f does not put the repo on the path

from load_tests.loopback import require_loopback_url  # noqa: E402
from load_tests.scenes import SIZES  # noqa: E402

log = logging.getLogger("saml.locust")
MIX = {"small": 3, "typical": 6, "dense": 1}
DEFAULT_DATA = ("data/sim-highway", "data/sim-highway-20k")
REPO = Path(__file__).resolve().parents[1]

_bodies: dict[str, list[bytes]] = {}
_targets: dict[str, list[int]] = {}
_sent = 0


@events.init_command_line_parser.add_listener
def _arguments(parser) -> None:
    parser.add_argument("--scene-data", env_var="SAML_LOAD_DATA", default="",
                        help="shard folder of simulation windows (default data/sim-highway, else data/sim-highway-20k)")
    parser.add_argument("--scene-size", env_var="SAML_LOAD_SIZE", choices=["mix", *SIZES], default="mix")
    parser.add_argument("--user-rate", env_var="SAML_LOAD_USER_RATE", type=float, default=5.0,
                        help="requests per second per user (default 5)")
    parser.add_argument("--max-requests", env_var="SAML_LOAD_MAX_REQUESTS", type=int, default=10000,
                        help="stop after this many requests (default 10000)")
    parser.add_argument("--max-seconds", env_var="SAML_LOAD_MAX_SECONDS", type=float, default=300.0,
                        help="run time when -t is not given (default 300)")


def _data_path(option: str) -> Path:
    candidates = [Path(option)] if option else [REPO / d for d in DEFAULT_DATA]
    for p in candidates:
        if p.is_dir():
            return p
    raise FileNotFoundError(f"no scene data at {', '.join(map(str, candidates))}: pass --scene-data DIR or run "
                            f"`saml simulate --profile highway --scenes 200 --seed 0 --out data/sim-highway`")


@events.init.add_listener
def _check_and_load(environment, **_kwargs) -> None:
    """Refuse a non-loopback host before any request; load the scenes once per process."""
    opts = environment.parsed_options
    if opts is None:
        return
    try:
        require_loopback_url(opts.host or environment.host or "")
        from load_tests.scenes import SceneBank

        bank = SceneBank(_data_path(opts.scene_data))
        for size in MIX if opts.scene_size == "mix" else [opts.scene_size]:
            _bodies[size] = bank.bodies(size)
            _targets[size] = [len(json.loads(b)["targets"]) for b in _bodies[size]]
    except (ValueError, FileNotFoundError) as e:
        log.error("%s", e)
        sys.exit(2)
    if not opts.run_time:  # read by locust's headless start after this event (seconds)
        opts.run_time = int(opts.max_seconds)


@events.test_start.add_listener
def _bound_web_runs(environment, **_kwargs) -> None:
    """A run started from the web UI ends after ``run_time`` too."""
    import gevent

    opts = environment.parsed_options
    if opts is not None and not opts.headless and environment.runner is not None:
        gevent.spawn_later(opts.run_time, environment.runner.quit)


@events.request.add_listener
def _count(**_kwargs) -> None:
    global _sent
    _sent += 1


class PredictUser(FastHttpUser):
    """Posts simulation scenes to ``/predict`` and checks every answer forecasts every target."""

    def wait_time(self):  # noqa: D102 - locust hook
        return constant_throughput(self.environment.parsed_options.user_rate)(self)

    def on_start(self) -> None:
        self._i = 0
        self._rng = random.Random(id(self))

    def _post(self, size: str) -> None:
        opts = self.environment.parsed_options
        if _sent >= opts.max_requests:
            self.environment.runner.quit()
            return
        j = self._i % len(_bodies[size])
        body, want = _bodies[size][j], _targets[size][j]
        self._i += 1
        with self.client.post("/predict", data=body, headers={"content-type": "application/json"},
                              name=f"/predict [{size}]", catch_response=True) as r:
            if r.status_code != 200:
                r.failure(f"HTTP {r.status_code}: {(r.text or '')[:200]}")
                return
            got = len(r.json().get("predictions", []))
            if got != want:
                r.failure(f"{got} predictions for {want} targets")

    @task
    def predict(self) -> None:
        size = self.environment.parsed_options.scene_size
        if size == "mix":
            size = self._pick()
        self._post(size)

    def _pick(self) -> str:
        return self._rng.choices(list(MIX), weights=list(MIX.values()))[0]
