"""The dask worker plugin of a sweep on a cluster (``coarsen sweep --scheduler``): a worker that
is told to close checkpoints the coarsen runs it has (imported only where dask.distributed is)."""

from __future__ import annotations

import asyncio
import time

from distributed import WorkerPlugin

from coarsen.engine import stop


class CheckpointOnClose(WorkerPlugin):
    """When its worker closes (SIGTERM or SIGINT to ``dask worker``, ``client.retire_workers``,
    a batch system ending the worker's job), the coarsen runs in that worker process stop at
    their next kernel-call boundary and write a checkpoint of the state reached (``coarsen.engine.stop``),
    before the worker goes on closing (at most ``stop.CLOSE_GRACE`` seconds); the sweep's
    driver then starts each such run again on another worker, which resumes it from its file.
    A worker that is killed instead (SIGKILL, the OOM killer, a lost machine) checkpoints
    nothing: dask reschedules its task and the run resumes from its last periodic checkpoint."""

    name = "coarsen-checkpoint-on-close"

    async def teardown(self, worker):
        status = str(getattr(worker, "status", ""))
        if "clos" not in status:  # removed from a worker that goes on: nothing to do
            return
        stop.request(stop.Reason("worker", 0, stop.WORKER_CLOSING))
        end = time.monotonic() + stop.CLOSE_GRACE
        while stop.running() and time.monotonic() < end:
            await asyncio.sleep(0.05)
