"""The ``ray`` backend: one Ray task per job on a Ray cluster, retried when its worker process dies.

Ray is an optional extra (``pip install 'fetch-tidy[ray]'``), imported only when this backend is
chosen. The driver joins the cluster at ``address`` (or the instance ``ray start`` left on this
machine, or starts one), submits every task with the resources it asks for and yields each result
as it arrives; a task whose worker dies (killed, out of memory, node lost) is run again, up to
``retries`` times, while an error raised by the task itself stops the job with that error.
"""

from __future__ import annotations

import os
import socket
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

from fetch_tidy.errors import ConfigError
from fetch_tidy.parallel import Backend, BackendConfig, Resources

#: Environment variables the tasks see as the driver does (object folders, rendering, caches).
FORWARDED_ENV = ("MUJOCO_GL", "PYOPENGL_PLATFORM")


def _ray() -> Any:
    try:
        import ray
    except ImportError:
        raise ConfigError(
            "--backend ray needs Ray, which is not installed: pip install 'fetch-tidy[ray]' (or use --backend local)"
        ) from None
    return ray


def _call(fn: Callable[[Any], Any], job: Any) -> Any:
    return fn(job)


def _forwarded_env() -> dict[str, str]:
    return {k: v for k, v in os.environ.items() if k in FORWARDED_ENV or k.startswith("FETCH_TIDY_")}


def _local_instance(workers: int | None) -> str:
    """Where to run without an address: a live instance that ``ray start`` left on this machine
    (``RAY_ADDRESS``, else the one Ray's temporary folder names), or ``local``, a new instance of
    ``workers`` CPUs. A named instance that no longer answers is passed over (Ray itself would wait
    on it); with ``workers`` given a new instance is always started, of that many CPUs."""
    if workers is not None:
        return "local"
    named = os.environ.get("RAY_ADDRESS")
    if not named:
        try:
            named = (Path(os.environ.get("RAY_TMPDIR", "/tmp")) / "ray" / "ray_current_cluster").read_text().strip()
        except OSError:
            return "local"
    try:
        _reachable(named, timeout=2.0)
    except ConfigError:
        return "local"
    return named


def _reachable(address: str | None, timeout: float = 5.0) -> None:
    """A ``host:port`` address must answer (Ray itself would wait for it for minutes)."""
    if address is None or address in ("auto", "local") or "://" in address:
        return
    host, sep, port = address.rpartition(":")
    if not sep or not port.isdigit():
        raise ConfigError(f"--address {address!r}; expected HOST:PORT, ray://HOST:PORT or auto")
    try:
        socket.create_connection((host, int(port)), timeout=timeout).close()
    except OSError as exc:
        raise ConfigError(
            f"cannot start or join Ray at {address}: nothing answers there ({exc.strerror or exc}); start the head "
            "with `ray start --head` and give its address"
        ) from None


def _check_fits(ray: Any, resources: Resources) -> None:
    """A task no node can hold would wait forever: refuse it with what the cluster has."""
    nodes = [n.get("Resources", {}) for n in ray.nodes() if n.get("Alive")]
    if any(r.get("CPU", 0) >= resources.cpus and r.get("GPU", 0) >= resources.gpus for r in nodes):
        return
    have = ", ".join(f"{r.get('CPU', 0):g} CPUs and {r.get('GPU', 0):g} GPUs" for r in nodes) or "no live node"
    raise ConfigError(
        f"each task needs {resources.cpus:g} CPUs and {resources.gpus:g} GPUs on one node, but the cluster's nodes "
        f"have {have}; add such a node, or ask for less (--workers, --gpus-per-task, torch threads)"
    )


class RayBackend(Backend):
    """Runs tasks on a Ray cluster (see the module's notes)."""

    name = "ray"

    def __init__(self, cfg: BackendConfig) -> None:
        ray = _ray()
        self.cfg = cfg
        self._owns = not ray.is_initialized()
        if self._owns:
            address = cfg.address or _local_instance(cfg.workers)
            kwargs: dict[str, Any] = {"address": address, "include_dashboard": False, "log_to_driver": False}
            if address == "local":  # its workers inherit this process's environment
                kwargs["num_cpus"] = cfg.workers
            else:  # another's workers get the variables the tasks read (a third slower to start)
                kwargs["runtime_env"] = {"env_vars": _forwarded_env()}
            _reachable(address)
            try:
                ray.init(**kwargs)
            except (ConnectionError, ValueError, RuntimeError) as exc:
                where = cfg.address or "a local Ray instance"
                raise ConfigError(f"cannot start or join Ray at {where}: {exc}") from None

    def _run(
        self, fn: Callable[[Any], Any], jobs: Sequence[Any], resources: Resources, fresh_process: bool
    ) -> Iterator[tuple[int, Any]]:
        ray = _ray()
        _check_fits(ray, resources)
        task = ray.remote(
            num_cpus=resources.cpus,
            num_gpus=resources.gpus,
            max_retries=self.cfg.retries,
            retry_exceptions=False,
            max_calls=1 if fresh_process else 0,
        )(_call).options(name=getattr(fn, "__name__", "task"))  # workers show it: `ray::_make_shard`
        fn_ref = ray.put(fn)
        index = {task.remote(fn_ref, job): i for i, job in enumerate(jobs)}
        pending = list(index)
        try:
            while pending:
                done, pending = ray.wait(pending, num_returns=1)
                for ref in done:
                    yield index[ref], ray.get(ref)
        finally:
            for ref in pending:  # the driver stopped early (an error, Ctrl-C): stop what is still queued
                ray.cancel(ref, force=True)

    def describe(self) -> dict[str, Any]:
        ray = _ray()
        nodes = [n for n in ray.nodes() if n.get("Alive")]
        res = ray.cluster_resources()
        return {
            "backend": self.name,
            "address": self.cfg.address or "local",
            "nodes": len(nodes),
            "cpus": res.get("CPU", 0.0),
            "gpus": res.get("GPU", 0.0),
        }

    def close(self) -> None:
        if self._owns:
            _ray().shutdown()
            self._owns = False
