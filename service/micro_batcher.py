"""Calls that reach the forward together share it: a combining micro-batcher.

Each inference thread pre-processes its own call (``Predictor.prepare``) and then queues it. The
first thread to find no batch being gathered becomes its *leader*: it waits, at most ``wait_s``
and only while other calls are still on their way (admitted to the pool, not yet queued), for
more to join, takes every queued call, runs one forward per group of calls that can share one
(same Monte Carlo flag and lane-cache use; ``Predictor.run_prepared`` pads a group to its
largest scene) and hands each call its own predictions. The other threads wait for theirs. While
a leader runs its forward the next arrivals gather the next batch, so a busy server pipelines
pre-processing with the forward, and an idle one never waits: a lone call runs at once.

There is no thread of its own, and nothing is batched with ``workers = 1`` (one call at a time
reaches the forward); ``ServiceSettings.batch_wait_ms = 0`` turns batching off altogether.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field
from typing import Callable

from model.inference.predictor import PreparedCall, Predictor, TargetPrediction, Timing
from model.scene import Scene


@dataclass
class _Slot:
    call: PreparedCall
    done: threading.Event = field(default_factory=threading.Event)
    result: list[TargetPrediction] | None = None
    error: BaseException | None = None
    timing: Timing = field(default_factory=Timing)
    batch_targets: int = 0


class MicroBatcher:
    """Share forwards between concurrent calls (see the module doc).

    Args:
        wait_s: the longest a leader waits for more calls (the added latency, at most).
        max_targets: a batch stops gathering once it holds this many targets.
        running: how many calls the inference threads are running now (the data plane's
            count); a leader waits only while some of them are not here yet.
    """

    def __init__(self, wait_s: float, max_targets: int, running: Callable[[], int]) -> None:
        if wait_s < 0 or max_targets < 1:
            raise ValueError(f"MicroBatcher: wait_s must be >= 0 and max_targets >= 1, got {wait_s}, {max_targets}")
        self.wait_s, self.max_targets, self._running = wait_s, max_targets, running
        self._cond = threading.Condition()
        self._queue: list[_Slot] = []
        self._gathering = False
        self._inside = 0  # calls between queueing here and getting their answer

    def run(self, predictor: Predictor, scene: Scene, targets: list[str], num_modes: int | None,
            mc: bool, timing: Timing | None = None) -> tuple[list[TargetPrediction], int]:
        """``predictor.predict(scene, targets, num_modes, mc)``, its forward possibly shared; also
        how many targets that forward ran over. Raises what ``predict`` raises."""
        slot = _Slot(predictor.prepare(scene, targets, num_modes, mc))
        with self._cond:
            self._queue.append(slot)
            self._inside += 1
            lead = not self._gathering
            self._gathering = True
            self._cond.notify_all()
        try:
            if lead:
                self._execute(predictor, self._gather())
            slot.done.wait()
        finally:
            with self._cond:
                self._inside -= 1
        if timing is not None:
            timing.preprocess = slot.call.preprocess_s + slot.timing.preprocess
            timing.inference, timing.postprocess = slot.timing.inference, slot.timing.postprocess
        if slot.error is not None:
            raise slot.error
        assert slot.result is not None
        return slot.result, slot.batch_targets

    def _gather(self) -> list[_Slot]:
        until = time.perf_counter() + self.wait_s
        with self._cond:
            while True:
                queued = sum(len(s.call.targets) for s in self._queue)
                left = until - time.perf_counter()
                if queued >= self.max_targets or left <= 0 or self._running() <= self._inside:
                    break
                self._cond.wait(left)
            batch, self._queue, self._gathering = self._queue, [], False
        return batch

    def _execute(self, predictor: Predictor, batch: list[_Slot]) -> None:
        groups: dict[tuple[bool, bool], list[_Slot]] = {}
        for s in batch:
            groups.setdefault((s.call.mc, s.call.lane_shapes is None), []).append(s)
        for slots in groups.values():
            try:
                timing = Timing()
                results = predictor.run_prepared([s.call for s in slots], timing)
                targets = sum(len(s.call.targets) for s in slots)
                for s, r in zip(slots, results, strict=True):
                    s.result, s.timing, s.batch_targets = r, timing, targets
            except BaseException as e:  # noqa: BLE001 - every waiting call gets the failure
                for s in slots:
                    s.error = e
            finally:
                for s in slots:
                    s.done.set()
