"""Built-in data source: a SUMO traffic simulation that contains the long tail on purpose.

The real traffic simulator SUMO runs through ``libsumo`` (no ``SUMO_HOME`` needed; the ``sim``
extra: ``libsumo`` + ``sumolib``) on committed networks (``networks/``): a 3-lane highway with
an on-ramp merge, a signalised intersection and a small signalised grid. Heterogeneous IDM
drivers (normal, aggressive, calm, truck), seeded Poisson demand, and injected long-tail events
(hard braking, forced cut-ins, breakdowns, red-light runners; congested runs for stop-and-go
waves), recorded at 0.1 s and cut into labelled windows at the profile's step.

    from model.data.sim import simulate
    card = simulate("highway", 20000, seed=0, out="data/sim-highway")

Modules: ``maps`` (networks and lane geometry), ``drivers`` (vTypes), ``demand`` (flows),
``events`` + ``injector`` (long tail), ``runner`` (one libsumo run), ``kinematics`` (SUMO state ->
canonical), ``windows`` (recording -> samples + labels), ``settings``, ``datacard``,
``simulate`` (processes, shards), ``traffic`` + ``presets`` + ``calibrate`` (traffic fitted to
recorded data, ``saml simulate --preset NAME``).
"""

from model.data.sim.events import EVENT_KINDS, EventRates
from model.data.sim.settings import SimConfig
from model.data.sim.simulate import simulate, split_of_run
from model.data.sim.windows import LABEL_NAMES, WindowConfig

__all__ = ["simulate", "EventRates", "SimConfig", "WindowConfig", "EVENT_KINDS", "LABEL_NAMES",
           "split_of_run"]
