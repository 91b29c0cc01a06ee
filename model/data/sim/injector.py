"""Injects the long-tail events of ``events.py`` into the running libsumo simulation.

``EventInjector.inject`` is called once per second of simulated time and draws new events;
``EventInjector.step`` is called every step and follows the events that are going on (restores
a vehicle's decel / lane-change mode / speed mode, decides whether an event was realised).
All randomness comes from the run's ``numpy`` generator, and candidates are visited in sorted
id order, so a run is reproducible.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from model.data.sim.events import (LC_MODE_FORCED, SPEED_MODE_DEFAULT, SPEED_MODE_RUNNER,
                                   Eligibility, Event, EventRates)

HARD_BRAKE_DECEL = (4.5, 7.5)  # m/s^2
HARD_BRAKE_SPEED_FRACTION = (0.2, 0.6)
CUT_IN_GAP_M = (3.0, 15.0)
CUT_IN_LEADER_GAP_M = 8.0
CUT_IN_TIMEOUT_S = 5.0
CUT_IN_AFTER_S = 3.0  # the cut-in keeps acting on the follower for this long after the change
STOP_DURATION_S = (10.0, 30.0)
STOP_COMFORT_DECEL = 2.5
RED_LIGHT_DISTANCE_M = (12.0, 45.0)
RED_LIGHT_TIMEOUT_S = 10.0
RED_LIGHT_AFTER_S = 2.0
WAVE_SPEED = (5.0, 22.0)  # m/s: dense traffic, not free flow and not already queuing
WAVE_LEADER_M = 50.0
WAVE_TARGET_SPEED = (0.5, 2.0)
WAVE_DECEL = (2.5, 3.5)
MAX_TRIES = 30


class EventInjector:
    """Draws and follows injected events for one run.

    Args:
        traci: the ``libsumo`` module (a started simulation).
        rates: event rates.
        eligibility: insertion-transient crop and minimum speed for picked vehicles.
        rng: the run's generator.
        red_lights: whether the network has signals worth running.
        waves: whether to trigger stop-and-go waves (congested highway runs).
    """

    def __init__(self, traci: Any, rates: EventRates, eligibility: Eligibility,
                 rng: np.random.Generator, red_lights: bool, waves: bool = False) -> None:
        self.ts = traci
        self.tc = traci.constants
        self.rates, self.elig, self.rng = rates, eligibility, rng
        self.red_lights, self.waves = red_lights, waves
        self.events: list[Event] = []
        self.busy: set[str] = set()  # vehicles with an event going on
        self._open: list[Event] = []
        self._considered_red: set[tuple[str, str]] = set()
        self._lane_counts: dict[str, int] = {}

    # -- drawing new events -------------------------------------------------------------
    def inject(self, t: float, state: dict[str, dict[int, Any]], depart: dict[str, float],
               interval: float) -> None:
        """Draw the events of the next ``interval`` seconds among the eligible vehicles.

        The number of each kind is Poisson with mean rate x eligible vehicle-hours; a draw that
        finds no suitable vehicle (e.g. no cut-in gap) among ``MAX_TRIES`` candidates is
        dropped, so realised rates can be lower than the nominal ones (the data card counts
        what was injected).
        """
        eligible = [v for v in sorted(state) if v not in self.busy
                    and self._eligible(state[v], t - depart[v])]
        if not eligible:
            return
        hours = len(eligible) * interval / 3600.0
        order = list(self.rng.permutation(len(eligible)))
        kinds = [(self.rates.hard_brake, self._start_hard_brake),
                 (self.rates.cut_in, self._start_cut_in),
                 (self.rates.stopped_vehicle, self._start_stop)]
        if self.waves:
            kinds.append((self.rates.wave, self._start_wave))
        for rate, start in kinds:
            wanted = int(self.rng.poisson(rate * hours))
            tries = 0
            while wanted > 0 and order and tries < MAX_TRIES:
                tries += 1
                vid = eligible[order.pop()]
                if vid in self.busy:
                    continue
                if start(t, vid, state[vid]):
                    wanted -= 1
        if self.red_lights and self.rates.red_light > 0:
            for vid in eligible:
                if vid not in self.busy:
                    self._maybe_start_red_light(t, vid, state[vid])

    def _eligible(self, s: dict[int, Any], age: float) -> bool:
        tc = self.tc
        return (age >= self.elig.min_age_s and s[tc.VAR_DISTANCE] >= self.elig.min_odometer_m
                and s[tc.VAR_SPEED] >= self.elig.min_speed
                and not s[tc.VAR_LANE_ID].startswith(":"))

    def _open_event(self, ev: Event) -> None:
        self.events.append(ev)
        self._open.append(ev)
        self.busy.add(ev.vehicle)
        if ev.other is not None:
            self.busy.add(ev.other)

    def _start_hard_brake(self, t: float, vid: str, s: dict[int, Any]) -> bool:
        v = s[self.tc.VAR_SPEED]
        decel = float(self.rng.uniform(*HARD_BRAKE_DECEL))
        v_target = v * float(self.rng.uniform(*HARD_BRAKE_SPEED_FRACTION))
        duration = max((v - v_target) / decel, 0.5)
        original = self.ts.vehicle.getDecel(vid)
        self.ts.vehicle.setDecel(vid, decel + 1.0)
        self.ts.vehicle.slowDown(vid, v_target, duration)
        x, y = s[self.tc.VAR_POSITION]
        self._open_event(Event("hard_brake", vid, t, t + duration, x=x, y=y, realised=True,
                               state={"restore_decel": original, "due": t + duration}))
        return True

    def _start_wave(self, t: float, vid: str, s: dict[int, Any]) -> bool:
        v = s[self.tc.VAR_SPEED]
        if not WAVE_SPEED[0] <= v <= WAVE_SPEED[1]:
            return False
        leader = self.ts.vehicle.getLeader(vid, WAVE_LEADER_M)
        if leader is None or not leader[0]:
            return False
        v_target = float(self.rng.uniform(*WAVE_TARGET_SPEED))
        duration = max((v - v_target) / float(self.rng.uniform(*WAVE_DECEL)), 0.5)
        self.ts.vehicle.slowDown(vid, v_target, duration)
        x, y = s[self.tc.VAR_POSITION]
        self._open_event(Event("wave", vid, t, t + duration, x=x, y=y, realised=True,
                               state={"due": t + duration}))
        return True

    def _lane_count(self, lane_id: str) -> int:
        edge = self.ts.lane.getEdgeID(lane_id)
        if edge not in self._lane_counts:
            self._lane_counts[edge] = self.ts.edge.getLaneNumber(edge)
        return self._lane_counts[edge]

    def _start_cut_in(self, t: float, vid: str, s: dict[int, Any]) -> bool:
        tc, veh = self.tc, self.ts.vehicle
        lane_index, speed = s[tc.VAR_LANE_INDEX], s[tc.VAR_SPEED]
        n_lanes = self._lane_count(s[tc.VAR_LANE_ID])
        sides = [(+1, veh.getLeftFollowers, veh.getLeftLeaders),
                 (-1, veh.getRightFollowers, veh.getRightLeaders)]
        for k in self.rng.permutation(2):
            direction, followers_of, leaders_of = sides[int(k)]
            target = lane_index + direction
            if not 0 <= target < n_lanes:
                continue
            followers = [(f, g) for f, g in followers_of(vid) if f not in self.busy]
            if not followers:
                continue
            follower, gap = min(followers, key=lambda fg: fg[1])
            if not CUT_IN_GAP_M[0] <= gap <= CUT_IN_GAP_M[1]:
                continue
            if veh.getLaneIndex(follower) != target or veh.getSpeed(follower) < speed - 1.0:
                continue  # a follower itself changing lanes is no cut-in victim
            if any(g < CUT_IN_LEADER_GAP_M for _, g in leaders_of(vid)):
                continue
            mode = veh.getLaneChangeMode(vid)
            veh.setLaneChangeMode(vid, LC_MODE_FORCED)
            veh.changeLane(vid, target, CUT_IN_TIMEOUT_S)
            x, y = s[tc.VAR_POSITION]
            self._open_event(Event("cut_in", vid, t, t + CUT_IN_TIMEOUT_S, other=follower,
                                   x=x, y=y, state={"restore_mode": mode, "target": target,
                                                    "from_lane": s[tc.VAR_LANE_ID],
                                                    "due": t + CUT_IN_TIMEOUT_S}))
            return True
        return False

    def _start_stop(self, t: float, vid: str, s: dict[int, Any]) -> bool:
        tc = self.tc
        lane_id, speed = s[tc.VAR_LANE_ID], s[tc.VAR_SPEED]
        pos = self.ts.vehicle.getLanePosition(vid)
        stop_at = pos + speed * speed / (2 * STOP_COMFORT_DECEL) + 10.0
        if stop_at > self.ts.lane.getLength(lane_id) - 15.0:
            return False
        duration = float(self.rng.uniform(*STOP_DURATION_S))
        try:
            self.ts.vehicle.setStop(vid, self.ts.lane.getEdgeID(lane_id), stop_at,
                                    s[tc.VAR_LANE_INDEX], duration)
        except self.ts.TraCIException:
            return False
        x, y = s[tc.VAR_POSITION]
        self._open_event(Event("stopped_vehicle", vid, t, t + 60.0, x=x, y=y,
                               state={"stopped": False, "due": t + 60.0 + duration}))
        return True

    def _maybe_start_red_light(self, t: float, vid: str, s: dict[int, Any]) -> None:
        nxt = self.ts.vehicle.getNextTLS(vid)
        if not nxt:
            return
        tls, _, dist, light = nxt[0]
        if light not in "rR" or not RED_LIGHT_DISTANCE_M[0] <= dist <= RED_LIGHT_DISTANCE_M[1]:
            return
        key = (vid, tls)
        if key in self._considered_red:
            return
        self._considered_red.add(key)
        if self.rng.random() >= self.rates.red_light:
            return
        leader = self.ts.vehicle.getLeader(vid, dist + 5.0)
        if leader is not None and leader[0] and leader[1] < dist:
            return  # a queue is waiting at the line: nobody can run this red
        self.ts.vehicle.setSpeedMode(vid, SPEED_MODE_RUNNER)
        x, y = s[self.tc.VAR_POSITION]
        self._open_event(Event("red_light", vid, t, t + RED_LIGHT_TIMEOUT_S, x=x, y=y,
                               state={"tls": tls, "light": light, "entered": False,
                                      "due": t + RED_LIGHT_TIMEOUT_S}))

    # -- following open events ------------------------------------------------------------
    def step(self, t: float, state: dict[str, dict[int, Any]]) -> None:
        """Follow the open events one step; closes those that are over."""
        still_open = []
        for ev in self._open:
            present = ev.vehicle in state
            done = self._follow(ev, t, state[ev.vehicle]) if present else True
            if done:
                self._close(ev, t, present)
            else:
                still_open.append(ev)
        self._open = still_open

    def _follow(self, ev: Event, t: float, s: dict[int, Any]) -> bool:
        tc = self.tc
        if ev.kind in ("hard_brake", "wave"):
            return t >= ev.state["due"]
        if ev.kind == "cut_in":
            if not ev.realised and s[tc.VAR_LANE_INDEX] == ev.state["target"] \
                    and s[tc.VAR_LANE_ID] != ev.state["from_lane"]:
                ev.realised = True
                ev.t_end = t + CUT_IN_AFTER_S
                ev.state["due"] = ev.t_end
            return t >= ev.state["due"]
        if ev.kind == "stopped_vehicle":
            stopped = s[tc.VAR_SPEED] < 0.1 and self.ts.vehicle.isStopped(ev.vehicle)
            if stopped:
                ev.realised = True
                ev.state["stopped"] = True
                ev.t_end = t
                return False
            return ev.state["stopped"] or t >= ev.state["due"]
        if ev.kind == "red_light":
            lane = s[tc.VAR_LANE_ID]
            if not ev.state["entered"]:
                if lane.startswith(":"):
                    ev.state["entered"] = True
                    ev.realised = ev.state["light"] in "rR"
                    ev.t_end = t + RED_LIGHT_AFTER_S
                    ev.state["due"] = ev.t_end
                    return False
                nxt = self.ts.vehicle.getNextTLS(ev.vehicle)
                ev.state["light"] = nxt[0][3] if nxt else ev.state["light"]
                return t >= ev.state["due"]
            return t >= ev.state["due"] and not lane.startswith(":")
        raise AssertionError(ev.kind)

    def _close(self, ev: Event, t: float, present: bool) -> None:
        veh = self.ts.vehicle
        if present:
            if ev.kind == "hard_brake":
                veh.setDecel(ev.vehicle, ev.state["restore_decel"])
            elif ev.kind == "cut_in":
                veh.setLaneChangeMode(ev.vehicle, ev.state["restore_mode"])
            elif ev.kind == "red_light":
                veh.setSpeedMode(ev.vehicle, SPEED_MODE_DEFAULT)
        if not ev.realised:
            ev.t_end = t
        elif ev.kind == "red_light":
            ev.t_end = max(ev.t_end, t)  # until it has left the junction
        self.busy.discard(ev.vehicle)
        if ev.other is not None:
            self.busy.discard(ev.other)
        ev.state = {}

    def close_all(self, t: float) -> None:
        for ev in self._open:
            self._close(ev, t, present=False)
        self._open = []
