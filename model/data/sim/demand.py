"""Seeded traffic demand of one simulation run, written as a SUMO route file.

Flows use ``period="exp(rate)"`` (Poisson arrivals): ``vehsPerHour`` above 3600 / step, or a
fixed ``period`` below 1 s, inserts vehicles in regular platoons, and SUMO refuses a
deterministic period that would put more than one vehicle per second on a lane.

Highway runs are *free*, *dense* or, with probability ``EventRates.stop_and_go``, *congested*:
main-line plus ramp demand above what the merge can take, which builds a queue upstream of the
acceleration lane with stop-and-go waves.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from model.data.sim.drivers import DISTRIBUTION_ID, vtype_distribution_xml
from model.data.sim.traffic import TrafficParams
from model.data.sim.maps import fringe_edges, read_net

# (main line veh/h, ramp veh/h) ranges per highway regime.
HIGHWAY_REGIMES: dict[str, tuple[tuple[float, float], tuple[float, float]]] = {
    "free": ((1800.0, 3200.0), (250.0, 500.0)),
    "dense": ((3200.0, 4400.0), (450.0, 800.0)),
    "congested": ((4600.0, 5400.0), (1400.0, 1800.0)),
}
URBAN_ENTRY_VEH_H = (250.0, 550.0)  # per entry edge


@dataclass(frozen=True)
class Flow:
    """One Poisson flow from ``src`` to ``dst`` (SUMO routes it at insertion)."""

    id: str
    src: str
    dst: str
    veh_per_hour: float
    depart_lane: str = "best"

    def to_xml(self, end: float) -> str:
        rate = self.veh_per_hour / 3600.0
        return (f'    <flow id="{self.id}" type="{DISTRIBUTION_ID}" begin="0" end="{end:.1f}" '
                f'period="exp({rate:.6f})" from="{self.src}" to="{self.dst}" '
                f'departLane="{self.depart_lane}" departSpeed="max"/>')


@dataclass(frozen=True)
class Demand:
    """The flows of one run and a description for the data card."""

    network: str
    regime: str
    flows: tuple[Flow, ...]
    truck_share: float

    @property
    def veh_per_hour(self) -> float:
        return float(sum(f.veh_per_hour for f in self.flows))

    def route_xml(self, end: float, traffic: TrafficParams = TrafficParams()) -> str:
        body = [vtype_distribution_xml(self.truck_share, traffic.driver_types())]
        body += [f.to_xml(end) for f in sorted(self.flows, key=lambda f: f.id)]
        return "<routes>\n" + "\n".join(body) + "\n</routes>\n"


def highway_demand(rng: np.random.Generator, congested_probability: float,
                   traffic: TrafficParams = TrafficParams()) -> Demand:
    """One highway run's flows; ``traffic`` scales the demand and may override the regime
    shares (``congested_share`` replaces ``congested_probability``)."""
    if traffic.congested_share is not None:
        congested_probability = traffic.congested_share
    if rng.random() < congested_probability:
        regime = "congested"
    else:
        regime = "free" if rng.random() < traffic.free_share else "dense"
    (m_lo, m_hi), (r_lo, r_hi) = HIGHWAY_REGIMES[regime]
    scale = traffic.demand_scale
    main, ramp = rng.uniform(m_lo, m_hi) * scale, rng.uniform(r_lo, r_hi) * scale
    flows = (Flow("main", "main_up", "main_down", main, depart_lane="random"),
             Flow("ramp", "ramp", "main_down", ramp))
    return Demand("highway", regime, flows, truck_share=float(rng.uniform(0.05, 0.15)))


def urban_demand(network: str, rng: np.random.Generator,
                 traffic: TrafficParams = TrafficParams()) -> Demand:
    """Flows from every entry edge of an urban net to up to three exits (turns included);
    ``traffic.demand_scale`` scales every entry's veh/h."""
    net = read_net(network)
    entries, exits = fringe_edges(network)
    flows = []
    for src in entries:
        origin = net.getEdge(src).getFromNode().getID()
        # never the exit straight back to where the vehicle came from (u-turns are disabled)
        targets = [e for e in exits if net.getEdge(e).getToNode().getID() != origin]
        picks = sorted(rng.choice(len(targets), size=min(3, len(targets)), replace=False).tolist())
        total = rng.uniform(*URBAN_ENTRY_VEH_H) * traffic.demand_scale
        weights = rng.dirichlet(np.full(len(picks), 2.0))
        for j, w in zip(picks, weights):
            flows.append(Flow(f"{src}__{targets[j]}", src, targets[j], float(total * w)))
    return Demand(network, "urban", tuple(flows), truck_share=float(rng.uniform(0.0, 0.06)))
