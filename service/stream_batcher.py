"""Stream frames that wait for the inference pool at the same moment go to it as one job.

Each ``StreamPredict`` stream has at most one frame in flight (it answers in order). With many
streams on one core, frames of different streams queue for the one inference thread; run one by
one, each pays a forward's fixed cost (ONNX Runtime's per-node overhead, most of a small scene's
forward). Here the event loop keeps the frames that are waiting and hands the pool all of them
(up to ``max_frames``) as one ``process_frames`` job, with one forward per group of scenes that
can share one. Nothing waits on purpose: a frame that finds the pool idle runs at once, alone,
and the frames that arrive while a job runs make the next job. So batches form only under load,
where they pay, and grow with it.

Everything here runs on the event loop's thread, so the waiting list needs no lock. Each frame is
admitted (``max_pending``) and bounded by its own deadline as a lone call would be.
"""

from __future__ import annotations

import asyncio
import logging

from service.dataplane import DataPlane, Deadline, DeadlineExceeded
from service.streaming import FrameAnswer, FrameJob, process_frames

log = logging.getLogger("saml.service.stream_batcher")


class StreamBatcher:
    """Frames waiting at once share one pool job (see the module doc).

    Args:
        dataplane: the pool, its admission and its deadlines.
        max_frames: frames of one job at most.
    """

    def __init__(self, dataplane: DataPlane, max_frames: int) -> None:
        if max_frames < 1:
            raise ValueError(f"StreamBatcher: max_frames must be >= 1, got {max_frames}")
        self.dataplane, self.max_frames = dataplane, max_frames
        self._waiting: list[tuple[FrameJob, asyncio.Future[FrameAnswer]]] = []
        self._runner: asyncio.Task[None] | None = None

    async def answer(self, job: FrameJob, budget_s: float) -> FrameAnswer:
        """``process_frame`` of ``job`` within ``budget_s`` seconds, in the next job to the pool.

        Raises:
            Overloaded: ``max_pending`` calls and frames are already pending.
            DeadlineExceeded: no answer within the budget (the frame's work is dropped).
        """
        self.dataplane.admit()
        job.deadline = Deadline.after(budget_s)
        answer: asyncio.Future[FrameAnswer] = asyncio.get_running_loop().create_future()
        self._waiting.append((job, answer))
        if self._runner is None:
            self._runner = asyncio.create_task(self._run())
        try:
            return await asyncio.wait_for(asyncio.shield(answer), max(job.deadline.remaining(), 0.0))
        except asyncio.TimeoutError:
            raise DeadlineExceeded(f"no answer within the deadline of {budget_s:.3g} s; the frame was dropped, "
                                   f"retry later") from None

    async def _run(self) -> None:
        batch: list[tuple[FrameJob, asyncio.Future[FrameAnswer]]] = []
        try:
            while self._waiting:
                batch, self._waiting = self._waiting[:self.max_frames], self._waiting[self.max_frames:]
                answers = await self._process([job for job, _ in batch])
                self.dataplane.metrics.stream_batch_frames.observe(len(batch))
                for (_, future), answer in zip(batch, answers, strict=True):
                    future.set_result(answer)  # unread where its waiter gave up at the deadline
                batch = []
        finally:  # normally empty; cancelled (shutdown): nothing will answer these
            self._runner = None
            for _, future in batch + self._waiting:
                future.cancel()
            for _ in self._waiting:
                self.dataplane.release()
            self._waiting = []

    async def _process(self, jobs: list[FrameJob]) -> list[FrameAnswer]:
        try:
            return await self.dataplane.submit(process_frames, jobs, self.dataplane, deadline=False, admit=False)
        except Exception:  # noqa: BLE001 - process_frames answers every frame: this is a bug
            log.exception("a job of %d stream frames failed", len(jobs))
            return [job.error("INTERNAL", "the frame's forecast failed; see the server log") for job in jobs]
        finally:
            for _ in jobs:
                self.dataplane.release()
