"""Where a job's tasks run: worker processes on this machine (``local``) or a Ray cluster (``ray``).

The benchmark (one task per episode), the dataset generator (one per shard) and the imagination
evaluation (one per chunk of scenes) hand their tasks to a :class:`Backend` and take the results
back in the driver, which alone writes what outlives the run (episode records, shards, manifests,
summaries), atomically, as each result arrives. A task therefore writes nothing, so a task that a
backend runs twice (Ray retries one whose worker died) cannot leave a duplicate, and a rerun of an
interrupted job skips what the driver had written.

A new backend is one module with a class taking :class:`BackendConfig`, plus one registration in
:data:`BACKENDS` (or an entry point in the ``fetch_tidy.backends`` group).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any, TypeVar

from fetch_tidy.errors import ConfigError
from fetch_tidy.plugins import Registry

J = TypeVar("J")
R = TypeVar("R")


@dataclass(frozen=True)
class Resources:
    """What one task needs: CPU cores and GPUs (fractions allowed, as Ray takes them)."""

    cpus: float = 1.0
    gpus: float = 0.0

    def __post_init__(self) -> None:
        if self.cpus <= 0 or self.gpus < 0:
            raise ConfigError(f"a task needs cpus > 0 and gpus >= 0; got cpus={self.cpus}, gpus={self.gpus}")


@dataclass(frozen=True)
class BackendConfig:
    """How to run a job's tasks.

    Attributes:
        name: a name of :data:`BACKENDS` (``local`` or ``ray``).
        workers: local: worker processes (1: tasks run in the calling process unless they need a
            fresh one each). ray: start a local Ray instance of this many CPUs; not allowed with
            ``address``, whose cluster has its own.
        address: ray only: the cluster to join (``host:port``, ``ray://host:port`` or ``auto``);
            None: the live Ray instance ``ray start`` left on this machine, else a new local one
            with all of this machine's CPUs (or ``workers``, which always starts a new one).
        retries: ray only: how often a task whose worker process died is run again.
    """

    name: str = "local"
    workers: int | None = None
    address: str | None = None
    retries: int = 3

    def __post_init__(self) -> None:
        names = BACKENDS.names()
        if self.name not in names:
            raise ConfigError(f"backend {self.name!r}; allowed: {', '.join(names)}")
        if self.workers is not None and self.workers < 1:
            raise ConfigError(f"workers={self.workers}; need at least 1")
        if self.retries < 0:
            raise ConfigError(f"retries={self.retries}; need 0 or more")
        if self.name == "local" and self.address is not None:
            raise ConfigError("an address is for --backend ray; the local backend runs on this machine")
        if self.address is not None and self.workers is not None:
            raise ConfigError(
                "give --address (join a cluster, which has its own CPUs) or --workers (the CPUs of a local Ray "
                "instance), not both"
            )

    def make(self) -> Backend:
        """A started backend (use it as a context manager, or call ``close``)."""
        return BACKENDS.get(self.name)(self)


class Backend(ABC):
    """Runs tasks and yields their results as they finish; a context manager that closes itself."""

    name: str

    def run(
        self,
        fn: Callable[[J], R],
        jobs: Sequence[J],
        resources: Resources = Resources(),
        fresh_process: bool = False,
    ) -> Iterator[tuple[int, R]]:
        """``(i, fn(jobs[i]))`` for every job, in the order they finish.

        ``fn`` must be a module-level function and the jobs picklable. ``fresh_process``: each task
        runs in a process of its own (a result that must not depend on what ran before it)."""
        if jobs:
            yield from self._run(fn, jobs, resources, fresh_process)

    @abstractmethod
    def _run(
        self, fn: Callable[[Any], Any], jobs: Sequence[Any], resources: Resources, fresh_process: bool
    ) -> Iterator[tuple[int, Any]]:
        """:meth:`run` for at least one job."""

    @abstractmethod
    def describe(self) -> dict[str, Any]:
        """What ran the job: ``backend``, ``nodes``, ``cpus`` (and ``gpus``, ``address``), for its summary."""

    def close(self) -> None:
        """Release what the backend started."""
        return None

    def __enter__(self) -> Backend:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


BACKENDS: Registry[Callable[[BackendConfig], Backend]] = Registry("backend", group="fetch_tidy.backends")
BACKENDS.register("local", "fetch_tidy.parallel.local:LocalBackend")
BACKENDS.register("ray", "fetch_tidy.parallel.ray_backend:RayBackend")
