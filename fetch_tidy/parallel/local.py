"""The ``local`` backend: a pool of spawned worker processes on this machine, or the calling process."""

from __future__ import annotations

import multiprocessing as mp
import os
from collections.abc import Callable, Iterator, Sequence
from typing import Any

from fetch_tidy.parallel import Backend, BackendConfig, Resources


def _indexed(job: tuple[Callable[[Any], Any], int, Any]) -> tuple[int, Any]:
    fn, i, payload = job
    return i, fn(payload)


class LocalBackend(Backend):
    """Runs tasks in ``workers`` spawned processes (one task per process when a task asks for a fresh one);
    with one worker (or one job) and no fresh process asked for, in the calling process."""

    name = "local"

    def __init__(self, cfg: BackendConfig) -> None:
        self.workers = cfg.workers or 1

    def _run(
        self, fn: Callable[[Any], Any], jobs: Sequence[Any], resources: Resources, fresh_process: bool
    ) -> Iterator[tuple[int, Any]]:
        width = min(self.workers, len(jobs))
        if width == 1 and not fresh_process:
            for i, job in enumerate(jobs):
                yield i, fn(job)
            return
        ctx = mp.get_context("spawn")
        with ctx.Pool(width, maxtasksperchild=1 if fresh_process else None) as pool:
            yield from pool.imap_unordered(_indexed, [(fn, i, job) for i, job in enumerate(jobs)])

    def describe(self) -> dict[str, Any]:
        return {"backend": self.name, "nodes": 1, "cpus": os.cpu_count(), "workers": self.workers}
