"""The ``local`` backend: spawned worker processes on this machine, or the calling process.

A task that asks for a fresh process gets one of its own; the others share a pool of workers. A
worker that ends without a result (killed for memory, a crash in native code) ends the run with a
:class:`~fetch_tidy.errors.WorkerDiedError` naming the task, never a wait without end: the results
that arrived are the driver's, and a rerun resumes after them.
"""

from __future__ import annotations

import multiprocessing as mp
import os
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from multiprocessing.connection import Connection, wait
from typing import Any

from fetch_tidy.errors import WorkerDiedError
from fetch_tidy.parallel import Backend, BackendConfig, Resources


def _child(fn: Callable[[Any], Any], job: Any, send: Connection) -> None:
    """Run one task in a process of its own and send back (True, result) or (False, the exception)."""
    try:
        try:
            message: tuple[bool, Any] = (True, fn(job))
        except BaseException as exc:  # noqa: BLE001 - handed to the driver, which raises it
            message = (False, exc)
        try:
            send.send(message)
        except Exception as exc:  # noqa: BLE001 - an exception (or result) that does not pickle
            send.send((False, RuntimeError(f"the task's outcome could not be sent back: {exc!r}")))
    finally:
        send.close()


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
        if fresh_process:
            yield from _one_process_each(ctx, fn, jobs, width)
            return
        with ProcessPoolExecutor(width, mp_context=ctx) as pool:
            futures = {pool.submit(fn, job): i for i, job in enumerate(jobs)}
            try:
                for future in as_completed(futures):
                    yield futures[future], future.result()
            except BrokenProcessPool:
                running = sorted(i for f, i in futures.items() if not f.done() or f.exception() is not None)
                raise WorkerDiedError(_died(running[:1] or [-1], None)) from None
            finally:
                for future in futures:
                    future.cancel()

    def describe(self) -> dict[str, Any]:
        return {"backend": self.name, "nodes": 1, "cpus": os.cpu_count(), "workers": self.workers}


def _one_process_each(ctx: Any, fn: Callable[[Any], Any], jobs: Sequence[Any], width: int) -> Iterator[tuple[int, Any]]:
    """Each job in a spawned process of its own, ``width`` at a time, results as they finish."""
    pending = list(enumerate(jobs))
    running: dict[Any, tuple[int, Any, Connection]] = {}  # by the process's sentinel
    try:
        while pending or running:
            while pending and len(running) < width:
                i, job = pending.pop(0)
                recv, send = ctx.Pipe(duplex=False)
                process = ctx.Process(target=_child, args=(fn, job, send), daemon=True)
                process.start()
                send.close()
                running[process.sentinel] = (i, process, recv)
            by_conn: dict[Any, Any] = {entry[2]: sentinel for sentinel, entry in running.items()}
            for ready in wait([*running, *by_conn]):
                sentinel = by_conn.get(ready, ready)
                if sentinel not in running:
                    continue
                i, process, recv = running[sentinel]
                message = None
                if recv.poll():
                    try:
                        message = recv.recv()
                    except EOFError:  # the pipe closed without a message: the process ended first
                        message = None
                if message is None and process.is_alive():
                    continue
                del running[sentinel]
                process.join()
                recv.close()
                if message is None:
                    raise WorkerDiedError(_died([i], process.exitcode))
                ok, value = message
                if not ok:
                    raise value
                yield i, value
    finally:
        for _, process, recv in running.values():
            process.terminate()
            process.join()
            recv.close()


def _died(tasks: list[int], exitcode: int | None) -> str:
    code = "" if exitcode is None else f" (exit code {exitcode}{': killed by a signal' if exitcode < 0 else ''})"
    return (
        f"a worker process ended without a result while running task {tasks[0]}{code}: killed (out of memory?) "
        "or crashed in native code; the results that arrived are kept, and rerunning the same command resumes"
    )
