"""One seeded SUMO run through libsumo: demand, events, and a per-step recording of every vehicle.

A run is fully described by a ``RunSpec`` and reproducible from it (SUMO's ``--seed`` and the
numpy generator both come from ``RunSpec.seed``). libsumo holds one simulation per process, so
runs go in parallel over processes, never threads.

Recorded per vehicle and 0.1 s step: front bumper x, y, speed, SUMO angle, lane, odometer. A
vehicle that collides (``--collision.action warn`` leaves the two overlapping), teleports or
jumps (``JUMP_TOLERANCE_M``) is *tainted*: its recording stops the step before, so no window ever
shows the overlap or the jump, and it is never a window's target.
"""

from __future__ import annotations

import contextlib
import io
import tempfile
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

from model.data.sim.demand import Demand, highway_demand, urban_demand
from model.data.sim.events import Eligibility, Event, EventRates
from model.data.sim.injector import EventInjector
from model.data.sim.kinematics import vehicle_kinematics
from model.data.sim.maps import PROFILE_NETWORKS, network_path
from model.data.sim.traffic import TrafficParams

STEP_S = 0.1
LANE_CHANGE_DURATION_S = 3.0
TIME_TO_TELEPORT_S = 120.0
INJECT_EVERY_S = 1.0
# SUMO resets the lateral offset of a vehicle that enters a junction in the middle of a lane
# change: its front jumps sideways by up to ~0.3 m in one step. A recording ends before a step
# that moves the front further than its speed allows (plus this slack), like a teleport.
JUMP_TOLERANCE_M = 0.15


@lru_cache(maxsize=None)
def load_libsumo():
    """The ``libsumo`` module (the 'sim' extra), imported quietly.

    libsumo prints a warning when the installed pyarrow differs from the one SUMO was built
    against; pyarrow only matters for SUMO's parquet outputs, which are not used here.
    """
    with contextlib.redirect_stdout(io.StringIO()):
        import libsumo
    return libsumo


def derive_seed(seed: int, run: int) -> int:
    """Seed of run ``run`` of a data set seeded with ``seed`` (fits SUMO's 31-bit seed)."""
    state = np.random.SeedSequence([int(seed) & 0xFFFFFFFF, int(run)]).generate_state(1)[0]
    return int(state) % (2**31 - 1)


@dataclass(frozen=True)
class RunSpec:
    """Everything that determines one simulation run.

    Attributes:
        run: run index in the data set (also names its vehicles: ``run0007/<vid>``).
        seed: derived run seed (``derive_seed``).
        profile: ``highway`` or ``urban``.
        duration_s: simulated seconds.
        rates: event rates.
        eligibility: insertion-transient crop used for event picking and window targets.
        traffic: demand and driver calibration (defaults: the built-in traffic).
    """

    run: int
    seed: int
    profile: str
    duration_s: float
    rates: EventRates
    eligibility: Eligibility
    traffic: TrafficParams = TrafficParams()

    @property
    def name(self) -> str:
        return f"run{self.run:04d}"


@dataclass
class VehicleTrack:
    """One vehicle's recording, contiguous steps ``k`` (time ``k * STEP_S``).

    Attributes:
        id, type_id: SUMO vehicle and vType ids.
        length, width: metres.
        k: ``[T]`` int step indices.
        front_x, front_y, angle: ``[T]`` SUMO's raw front bumper (m) and angle (deg CW from N).
        x, y, vx, vy, heading: ``[T]`` centre (m), velocity (m/s), heading (rad CCW from +x).
        speed: ``[T]`` SUMO speed, m/s.
        odometer: ``[T]`` distance driven since insertion, m.
        lane: ``[T]`` int codes into ``RunRecording.lane_ids``.
        depart_s: insertion time.
        tainted_s: time of its first collision or teleport, or None.
    """

    id: str
    type_id: str
    length: float
    width: float
    k: np.ndarray
    front_x: np.ndarray
    front_y: np.ndarray
    angle: np.ndarray
    x: np.ndarray
    y: np.ndarray
    vx: np.ndarray
    vy: np.ndarray
    heading: np.ndarray
    speed: np.ndarray
    odometer: np.ndarray
    lane: np.ndarray
    depart_s: float
    tainted_s: float | None = None

    @property
    def t(self) -> np.ndarray:
        return self.k * STEP_S


@dataclass
class RunRecording:
    """The outcome of one run."""

    spec: RunSpec
    network: str
    demand: Demand
    vehicles: dict[str, VehicleTrack]
    lane_ids: list[str]
    events: list[Event]
    n_steps: int
    collisions: int = 0  # vehicles involved in a collision
    teleports: int = 0  # vehicles teleported
    jumps: int = 0  # vehicles whose recording ended at a position jump
    info: dict[str, float] = field(default_factory=dict)

    def lane_edge_and_index(self) -> tuple[np.ndarray, np.ndarray]:
        """Per lane code: an edge code and the lane's index on its edge."""
        edges: dict[str, int] = {}
        edge_code = np.zeros(len(self.lane_ids), dtype=np.int64)
        index = np.zeros(len(self.lane_ids), dtype=np.int64)
        for c, lane_id in enumerate(self.lane_ids):
            edge, _, idx = lane_id.rpartition("_")
            edge_code[c] = edges.setdefault(edge, len(edges))
            index[c] = int(idx)
        return edge_code, index


def choose_network(profile: str, seed: int) -> str:
    nets = PROFILE_NETWORKS.get(profile)
    if nets is None:
        raise ValueError(f"profile {profile!r} has no simulation network; "
                         f"choose one of {sorted(PROFILE_NETWORKS)}")
    return nets[int(np.random.default_rng([seed, 1]).integers(len(nets)))]


def sumo_command(net: Path, routes: Path, spec: RunSpec) -> list[str]:
    return ["sumo", "-n", str(net), "-r", str(routes),
            "--begin", "0", "--end", f"{spec.duration_s:.1f}", "--step-length", f"{STEP_S}",
            "--seed", str(spec.seed), "--lanechange.duration", f"{LANE_CHANGE_DURATION_S}",
            "--collision.action", "warn", "--collision.check-junctions", "true",
            "--time-to-teleport", f"{TIME_TO_TELEPORT_S}", "--no-step-log", "true",
            "--no-warnings", "true", "--xml-validation", "never", "--duration-log.disable", "true"]


def scale_green_phases(ts: Any, scale: float) -> None:
    """Every traffic light's green phases ``scale`` times as long (at least 1 s); yellow and
    all-red phases, which safety sets, keep their durations."""
    for tls in ts.trafficlight.getIDList():
        for logic in ts.trafficlight.getAllProgramLogics(tls):
            phases = [ts.trafficlight.Phase(max(1.0, p.duration * scale) if _is_green(p.state)
                                            else p.duration, p.state)
                      for p in logic.phases]
            ts.trafficlight.setProgramLogic(
                tls, ts.trafficlight.Logic(logic.programID, logic.type, 0, phases))


def _is_green(state: str) -> bool:
    return "y" not in state.lower() and any(c in "Gg" for c in state)


def run_simulation(spec: RunSpec) -> RunRecording:
    """Simulate ``spec`` with libsumo and return the recording."""
    ts = load_libsumo()
    tc = ts.constants
    rng = np.random.default_rng(spec.seed)
    network = choose_network(spec.profile, spec.seed)
    demand = (highway_demand(rng, spec.rates.stop_and_go, spec.traffic) if network == "highway"
              else urban_demand(network, rng, spec.traffic))
    injector = EventInjector(ts, spec.rates, spec.eligibility, rng,
                             red_lights=network != "highway", waves=demand.regime == "congested")
    variables = [tc.VAR_POSITION, tc.VAR_SPEED, tc.VAR_ANGLE, tc.VAR_LANE_ID, tc.VAR_LANE_INDEX,
                 tc.VAR_DISTANCE]
    rows: dict[str, list[tuple]] = {}
    meta: dict[str, tuple[str, float, float, float]] = {}
    depart: dict[str, float] = {}
    tainted: dict[str, float] = {}
    lane_codes: dict[str, int] = {}
    collided: set[str] = set()
    teleported: set[str] = set()
    n_steps = int(round(spec.duration_s / STEP_S))
    inject_every = int(round(INJECT_EVERY_S / STEP_S))
    with tempfile.TemporaryDirectory(prefix="saml-sim-") as tmp:
        routes = Path(tmp) / "routes.rou.xml"
        routes.write_text(demand.route_xml(spec.duration_s, spec.traffic))
        ts.start(sumo_command(network_path(network), routes, spec))
        try:
            if spec.traffic.green_scale != 1.0:
                scale_green_phases(ts, spec.traffic.green_scale)
            for k in range(1, n_steps + 1):
                ts.simulationStep()
                t = k * STEP_S
                for vid in ts.simulation.getDepartedIDList():
                    ts.vehicle.subscribe(vid, variables)
                    meta[vid] = (ts.vehicle.getTypeID(vid), ts.vehicle.getLength(vid),
                                 ts.vehicle.getWidth(vid), t)
                    depart[vid] = t
                    rows[vid] = []
                for vid in ts.simulation.getCollidingVehiclesIDList():
                    tainted.setdefault(vid, t)
                    collided.add(vid)
                for vid in ts.simulation.getStartingTeleportIDList():
                    tainted.setdefault(vid, t)
                    teleported.add(vid)
                state = ts.vehicle.getAllSubscriptionResults()
                for vid, s in state.items():
                    lane = s[tc.VAR_LANE_ID]
                    if vid in tainted or not lane:
                        continue
                    code = lane_codes.setdefault(lane, len(lane_codes))
                    x, y = s[tc.VAR_POSITION]
                    rows[vid].append((k, x, y, s[tc.VAR_SPEED], s[tc.VAR_ANGLE], code,
                                      s[tc.VAR_DISTANCE]))
                live = {v: s for v, s in state.items() if v not in tainted and s[tc.VAR_LANE_ID]}
                injector.step(t, live)
                if k % inject_every == 0:
                    injector.inject(t, live, depart, INJECT_EVERY_S)
            injector.close_all(n_steps * STEP_S)
        finally:
            ts.close()
    vehicles = {vid: tr for vid, r in rows.items() if len(r) >= 2
                and len((tr := _track(vid, r, meta[vid], tainted.get(vid))).k) >= 2}
    jumps = sum(1 for v, tr in vehicles.items() if tr.tainted_s is not None and v not in tainted)
    return RunRecording(spec, network, demand, vehicles, list(lane_codes), injector.events,
                        n_steps, collisions=len(collided), teleports=len(teleported),
                        jumps=jumps, info={"vehicles": float(len(meta))})


def _track(vid: str, rows: list[tuple], meta: tuple[str, float, float, float],
           tainted_s: float | None) -> VehicleTrack:
    a = np.asarray(rows, dtype=np.float64)
    step = np.hypot(np.diff(a[:, 1]), np.diff(a[:, 2]))
    jumps = np.flatnonzero(step > a[1:, 3] * STEP_S + JUMP_TOLERANCE_M)
    if jumps.size:
        first = int(jumps[0]) + 1
        jump_s = float(a[first, 0] * STEP_S)
        tainted_s = jump_s if tainted_s is None else min(tainted_s, jump_s)
        a = a[:first]
    k = a[:, 0].astype(np.int64)
    if np.any(np.diff(k) != 1):
        raise AssertionError(f"vehicle {vid}: recording has gaps")  # tainted vehicles stop early
    type_id, length, width, depart_s = meta
    kin = vehicle_kinematics(k * STEP_S, a[:, 1], a[:, 2], a[:, 4], length)
    return VehicleTrack(vid, type_id, float(length), float(width), k, a[:, 1], a[:, 2], a[:, 4],
                        kin["x"], kin["y"], kin["vx"], kin["vy"], kin["heading"], a[:, 3],
                        a[:, 6], a[:, 5].astype(np.int32), depart_s, tainted_s)
