"""Campaign executors on a Dask cluster: an existing scheduler (``scheduler`` address
or ``scheduler_file``), a local one, or SLURM / PBS jobs through dask-jobqueue.

Every run is one task. A worker process that dies while it holds a run (a LAMMPS
segfault, the OOM killer, a lost node) is Dask's to recover: the scheduler
reschedules the task on another worker up to ``distributed.scheduler.allowed-failures``
times (set to the campaign's ``retries`` for the clusters started here; an external
scheduler keeps its own setting), then the task fails with ``KilledWorker`` and the
sweep records the run with reason ``worker_died``. Exceptions the task raises are
retried ``retries`` times (``Client.submit(retries=...)``).

In-process engines (LAMMPS) run one at a time per worker process (a lock in
:mod:`.executor`), so a ``dask worker`` started with several threads is safe; give it
``--nthreads 1 --nworkers N`` for N runs at once (docs/hpc.md).
"""

from __future__ import annotations

import re
from collections.abc import Callable, Iterable, Iterator, Mapping
from typing import Any

from vibroseg.constants import REASON_WORKER_DIED
from vibroseg.errors import ConfigError
from vibroseg.records import RunStatus

JOBQUEUE_EXECUTORS = ("slurm", "pbs")
#: The batch-job options (``[campaign.cluster]``, the CLI flags); unset ones come from jobqueue.yaml.
CLUSTER_KEYS = ("cores", "memory", "walltime", "queue", "account", "max_jobs", "adapt")
_MEMORY = re.compile(r"^\d+(\.\d+)?\s*([KMGT]i?B)$", re.IGNORECASE)
_WALLTIME = re.compile(r"^(\d+-)?\d{1,3}:\d{2}(:\d{2})?$")


def check_cluster_options(options: Mapping[str, Any]) -> dict[str, Any]:
    """The batch-job options, checked: one ConfigError naming the first bad one."""
    unknown = sorted(set(options) - set(CLUSTER_KEYS))
    if unknown:
        raise ConfigError(
            f"unknown cluster option {unknown[0]!r}; valid: {', '.join(CLUSTER_KEYS)}",
            parameter="cluster",
        )
    out = {k: v for k, v in options.items() if v is not None}
    for key in ("cores", "max_jobs"):
        v = out.get(key)
        if v is not None and not (isinstance(v, int) and not isinstance(v, bool) and v >= 1):
            raise ConfigError(f"{key} must be an integer >= 1; got {v!r}", parameter=key)
    v = out.get("memory")
    if v is not None and not (isinstance(v, str) and _MEMORY.match(v.strip())):
        raise ConfigError(
            f"memory must be an amount per job such as '4GB' or '16GiB'; got {v!r}",
            parameter="memory",
        )
    v = out.get("walltime")
    if v is not None and not (isinstance(v, str) and _WALLTIME.match(v.strip())):
        raise ConfigError(
            f"walltime must be [D-]HH:MM[:SS], e.g. '04:00:00'; got {v!r}", parameter="walltime"
        )
    for key in ("queue", "account"):
        v = out.get(key)
        if v is not None and not (isinstance(v, str) and v.strip() and " " not in v.strip()):
            raise ConfigError(f"{key} must be a non-empty name; got {v!r}", parameter=key)
    if "adapt" in out and not isinstance(out["adapt"], bool):
        raise ConfigError(f"adapt must be true or false; got {out['adapt']!r}", parameter="adapt")
    return out


def jobqueue_cluster(
    kind: str,
    options: Mapping[str, Any],
    *,
    scheduler_options: Mapping[str, Any] | None = None,
) -> Any:
    """A dask-jobqueue ``SLURMCluster`` or ``PBSCluster`` (no job submitted yet).

    Options left out come from dask-jobqueue's own configuration
    (``~/.config/dask/jobqueue.yaml``). With ``cores`` given, each job runs that many
    single-threaded worker processes (one LAMMPS instance each).
    """
    if kind not in JOBQUEUE_EXECUTORS:
        raise ConfigError(
            f"executor must be one of {', '.join(JOBQUEUE_EXECUTORS)} for a batch cluster; "
            f"got {kind!r}",
            parameter="executor",
        )
    try:
        import dask_jobqueue
    except ImportError:
        raise ConfigError(
            f"executor {kind!r} needs dask-jobqueue: pip install 'vibroseg[hpc]'",
            parameter="executor",
        ) from None
    opts = check_cluster_options(options)
    kw: dict[str, Any] = {k: opts[k] for k in ("cores", "memory", "walltime", "queue") if k in opts}
    if "account" in opts:
        kw["account"] = opts["account"]
    if "cores" in opts:
        kw["processes"] = opts["cores"]
    if scheduler_options:
        kw["scheduler_options"] = dict(scheduler_options)
    cls = dask_jobqueue.SLURMCluster if kind == "slurm" else dask_jobqueue.PBSCluster
    try:
        return cls(**kw)
    except ValueError as exc:  # cores or memory neither given nor in jobqueue.yaml
        raise ConfigError(
            f"the {kind} cluster needs cores and memory (options or jobqueue.yaml): {exc}",
            parameter="cores",
        ) from None


class DaskExecutor:
    """Runs as Dask tasks: on the scheduler at ``address`` or in ``scheduler_file``, on a
    SLURM/PBS cluster (``kind``), or on a local cluster of ``workers`` processes."""

    def __init__(
        self,
        address: str | None,
        workers: int,
        *,
        scheduler_file: str | None = None,
        kind: str = "dask",
        cluster: Mapping[str, Any] | None = None,
        retries: int = 2,
    ) -> None:
        import dask
        from distributed import Client, LocalCluster

        self.retries = retries
        self.cluster: Any = None
        self.futures: list[Any] = []
        with dask.config.set({"distributed.scheduler.allowed-failures": retries}):
            if kind in JOBQUEUE_EXECUTORS:
                opts = dict(cluster or {})
                self.cluster = jobqueue_cluster(kind, opts)
                if opts.get("adapt"):
                    self.cluster.adapt(minimum_jobs=0, maximum_jobs=opts.get("max_jobs", 1))
                else:
                    self.cluster.scale(jobs=opts.get("max_jobs", 1))
                self.client = Client(self.cluster)
            elif scheduler_file is not None:
                self.client = Client(scheduler_file=scheduler_file)
            elif address is not None:
                self.client = Client(address)
            else:
                self.cluster = LocalCluster(n_workers=workers, processes=True, threads_per_worker=1)
                self.client = Client(self.cluster)

    def submit(self, fn: Callable[..., Any], *args: Any, **kwargs: Any) -> Any:
        fut = self.client.submit(fn, *args, pure=False, retries=self.retries, **kwargs)
        self.futures.append(fut)
        return fut

    def as_completed(self, futures: Iterable[Any]) -> Iterable[Any]:
        from distributed import as_completed

        return as_completed(list(futures))

    def results(self, futures: Mapping[Any, Any]) -> Iterator[tuple[Any, dict[str, Any]]]:
        """``(item, result)`` for every future of ``{future: item}`` as it finishes; a
        task whose workers kept dying (``KilledWorker``) is a ``worker_died`` failure."""
        from distributed import KilledWorker, as_completed

        for fut in as_completed(list(futures)):
            try:
                out = fut.result()
            except KilledWorker as exc:
                why = str(exc).split(". ")[0]  # "... on N different workers, but all ... died"
                out = {
                    "status": RunStatus.FAILED,
                    "reason": f"{REASON_WORKER_DIED}: KilledWorker: {why}",
                }
            except Exception as exc:  # noqa: BLE001 - one task's error fails that run only
                out = {
                    "status": RunStatus.FAILED,
                    "reason": f"worker error: {type(exc).__name__}: {exc}",
                }
            yield futures[fut], out

    def cancel(self) -> None:
        self.client.cancel(self.futures)

    def close(self) -> None:
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()
            self.cluster = None
