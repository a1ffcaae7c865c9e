"""Running a campaign: worker processes, the two executors and the sweep loop.

Every run executes in a fresh spawned process (one LAMMPS instance per process,
one OpenMP thread), locally through ``concurrent.futures.ProcessPoolExecutor``
or on a Dask cluster. Re-running the same command skips the runs that are
complete and analysed, re-analyses complete runs without a valid
``forces.json``, and redoes runs that were cut off (status ``running`` after a
SIGKILL, ``interrupted``, ``failed``). Unstable runs are results (the same
scene goes unstable again) and are kept.

The spec and run identity are in :mod:`.spec`, the index and summary in :mod:`.directory`.
Worker functions stay at module level: spawned processes import them by name.
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
import os
import shutil
import signal
import tempfile
import threading
import uuid
from collections import Counter
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from vibroseg.analysis import AnalysisOptions, analyze
from vibroseg.campaign.cluster import DaskExecutor
from vibroseg.campaign.directory import Campaign
from vibroseg.campaign.resume import plan_states, run_task
from vibroseg.campaign.spec import K_HELP, ROLE_SWEEP, CampaignSpec, RunTask, plan_runs
from vibroseg.constants import REASON_WORKER_DIED
from vibroseg.engine import get_engine
from vibroseg.errors import ConfigError, VibrosegError
from vibroseg.progress import campaign_bar
from vibroseg.records import RunState, RunStatus
from vibroseg.rundir import RunDir
from vibroseg.scene.model import Scene
from vibroseg.viz.figures import save_profile


# ----------------------------------------------------------------- workers
def _worker_init() -> None:
    """One OpenMP thread (before LAMMPS is loaded in this process)."""
    os.environ["OMP_NUM_THREADS"] = "1"


def _local_worker_init() -> None:
    """A local worker: one thread; SIGINT/SIGTERM interrupt the run (``interrupted``)."""
    _worker_init()
    signal.signal(signal.SIGTERM, _interrupt)
    signal.signal(signal.SIGINT, _interrupt)


def _interrupt(_signum: int, _frame: object) -> None:
    # the first SIGINT/SIGTERM interrupts the run; later ones must not cut its last write
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    raise KeyboardInterrupt


def probe_engine(engine: str) -> dict[str, Any]:
    """The engine's description (run in a worker: the parent never loads LAMMPS)."""
    _worker_init()
    return get_engine(engine).info()


def default_analyze(run_dir: Path, options: dict[str, Any]) -> None:
    """Write ``run_dir/forces.json`` with the project's analysis (``vibroseg analyze``)."""
    opts: dict[str, Any] = {k: tuple(v) if isinstance(v, list) else v for k, v in options.items()}
    analysis = analyze(run_dir, AnalysisOptions(**opts))
    analysis.write()
    save_profile(analysis)


def execute_task(
    scene: dict[str, Any],
    out: str,
    *,
    engine: str,
    state: str,
    analysis: dict[str, Any],
    analyze: Callable[[Path, dict[str, Any]], None] | None,
    extra_meta: dict[str, Any],
    source: str | None = None,
    checkpoint_every: float = 0.0,
) -> dict[str, Any]:
    """Run (unless ``state`` is ``analyze``) and analyse one run in this process.

    Returns ``{"status", "reason"}``; an unstable or failed run is recorded (by
    run_scene, in meta.json) and returned, never raised, so the others go on.
    """
    _worker_init()
    path = Path(out)
    if RunState(state).simulates:  # campaign.resume: what each state does
        try:
            with _engine_lock(engine):
                extended = run_task(
                    scene,
                    path,
                    engine=engine,
                    state=state,
                    source=source,
                    checkpoint_every=checkpoint_every,
                    analysis=analysis,
                    extra_meta=extra_meta,
                )
            if extended and analyze is None:  # extend_run redid the default analysis
                return {"status": RunStatus.COMPLETE, "reason": None}
        except VibrosegError as exc:
            return {"status": _status(path), "reason": str(exc).splitlines()[0]}
        except KeyboardInterrupt:  # SIGINT or SIGTERM: run_scene recorded "interrupted"
            return {"status": _status(path), "reason": "interrupted"}
    try:
        (analyze or default_analyze)(path, analysis)
    except Exception as exc:  # noqa: BLE001 - the run stays complete; the row says why
        return {
            "status": RunStatus.COMPLETE,
            "reason": f"analysis failed: {type(exc).__name__}: {exc}",
        }
    return {"status": RunStatus.COMPLETE, "reason": None}


_ENGINE_LOCK = threading.Lock()


class _NoLock:
    def __enter__(self) -> None:
        return None

    def __exit__(self, *exc: object) -> None:
        return None


def _engine_lock(engine: str) -> threading.Lock | _NoLock:
    """One in-process engine (``capabilities.in_process``: LAMMPS, through its library)
    at a time per process: a Dask worker with several threads runs its LAMMPS runs one
    after the other (docs/hpc.md, "Threads"); analyses and engines in a subprocess of
    their own (LIGGGHTS) still overlap."""
    return _ENGINE_LOCK if get_engine(engine).capabilities.in_process else _NoLock()


def _claimed(markers: str, token: str, fn: Callable[..., Any], *args: Any, **kw: Any) -> Any:
    """Run ``fn`` in a local worker between two marker files: ``token.start`` before,
    ``token.end`` after it returns or raises (SIGTERM too). A worker that dies hard
    (SIGKILL, a segfault, the OOM killer) leaves a start without an end."""
    folder = Path(markers)
    (folder / f"{token}.start").touch()
    try:
        return fn(*args, **kw)
    finally:
        (folder / f"{token}.end").touch()


def _status(path: Path) -> str:
    meta = RunDir.read_meta(path)
    return RunStatus.FAILED if meta is None else str(meta.get("status"))


class LocalExecutor:
    """Spawned processes, one run per process (``max_tasks_per_child=1``).

    A worker that dies while it holds a run breaks a ``ProcessPoolExecutor`` (and the
    pool stops its other workers: SIGTERM, their runs record ``interrupted``). The
    pool is then rebuilt and every unfinished run resubmitted; only the run whose
    worker died (a start marker without an end, :func:`_claimed`) counts an attempt,
    and after ``1 + retries`` attempts it is given up with reason ``worker_died``.
    """

    def __init__(self, workers: int, *, retries: int = 2) -> None:
        self.workers = workers
        self.retries = retries
        self.markers = tempfile.mkdtemp(prefix="vibroseg-workers-")
        self.futures: list[cf.Future] = []
        self._calls: dict[cf.Future, tuple[str, Callable[..., Any], tuple, dict]] = {}
        self.pool = self._new_pool()

    def _new_pool(self) -> cf.ProcessPoolExecutor:
        return cf.ProcessPoolExecutor(
            max_workers=self.workers,
            mp_context=multiprocessing.get_context("spawn"),
            initializer=_local_worker_init,
            max_tasks_per_child=1,
        )

    def submit(self, fn: Callable[..., Any], *args: Any, **kwargs: Any) -> cf.Future:
        token = uuid.uuid4().hex
        fut = self.pool.submit(_claimed, self.markers, token, fn, *args, **kwargs)
        self._calls[fut] = (token, fn, args, kwargs)
        self.futures.append(fut)
        return fut

    def as_completed(self, futures: Iterable[Any]) -> Iterable[Any]:
        return cf.as_completed(list(futures))

    def results(self, futures: dict[Any, Any]) -> Iterator[tuple[Any, dict[str, Any]]]:
        """``(item, result)`` for every future of ``{future: item}`` as it finishes;
        runs whose worker died are retried, then returned as ``worker_died``."""
        pending = dict(futures)
        attempts: Counter = Counter()
        while pending:
            broken = False
            for fut in cf.as_completed(list(pending)):
                if isinstance(fut.exception(), cf.process.BrokenProcessPool):
                    broken = True
                    break
                yield pending.pop(fut), _result(fut)
            if broken:
                pending, dead = self._recover(pending, attempts)
                yield from dead

    def _recover(self, pending: dict[Any, Any], attempts: Counter) -> tuple[dict, list]:
        self.pool.shutdown(wait=True)  # every old worker has exited: markers are final
        done = {f: i for f, i in pending.items() if f.done() and not _lost(f)}
        lost = {f: i for f, i in pending.items() if f not in done}
        died = [f for f in lost if self._marked(f, "start") and not self._marked(f, "end")]
        for f in died or list(lost):  # nothing marked: it died before starting; charge all
            attempts[self._calls[f][0]] += 1
        self.pool = self._new_pool()
        out: dict[Any, Any] = {}
        dead = [(i, _result(f)) for f, i in done.items()]
        for f, item in lost.items():
            token, fn, args, kwargs = self._calls.pop(f)
            n = attempts.pop(token, 0)
            if n > self.retries:
                reason = (
                    f"{REASON_WORKER_DIED}: its worker process died on all {n} attempts "
                    "(killed, a segfault or out of memory)"
                )
                dead.append((item, {"status": RunStatus.FAILED, "reason": reason}))
                continue
            new = self.submit(fn, *args, **kwargs)
            attempts[self._calls[new][0]] = n
            out[new] = item
        return out, dead

    def _marked(self, fut: cf.Future, which: str) -> bool:
        return (Path(self.markers) / f"{self._calls[fut][0]}.{which}").exists()

    def cancel(self) -> None:
        """Drop pending runs and stop the running ones (they stay not complete)."""
        for fut in self.futures:
            fut.cancel()
        stopped: set[int] = set()
        for _ in range(10):  # the pool replaces exiting workers: stop those too
            procs = [
                p
                for p in (getattr(self.pool, "_processes", None) or {}).values()
                if p.pid not in stopped
            ]
            if not procs:
                break
            for p in procs:
                p.terminate()  # SIGTERM: the worker records "interrupted" and exits
            for p in procs:
                p.join(timeout=30)
                if p.is_alive():
                    p.kill()
                stopped.add(p.pid)
        self.pool.shutdown(wait=True, cancel_futures=True)

    def close(self) -> None:
        self.pool.shutdown(wait=True)
        shutil.rmtree(self.markers, ignore_errors=True)


def _lost(fut: cf.Future) -> bool:
    return fut.cancelled() or isinstance(fut.exception(), cf.process.BrokenProcessPool)


def _result(fut: cf.Future) -> dict[str, Any]:
    """A finished future's ``{"status", "reason"}``; an exception fails that run only."""
    try:
        return fut.result()
    except Exception as exc:  # noqa: BLE001 - one run's error fails that run, not the sweep
        return {"status": RunStatus.FAILED, "reason": f"worker error: {type(exc).__name__}: {exc}"}


def make_executor(spec: CampaignSpec) -> LocalExecutor | DaskExecutor:
    if spec.executor == "local":
        return LocalExecutor(spec.n_workers, retries=spec.retries)
    return DaskExecutor(
        spec.scheduler,
        spec.n_workers,
        scheduler_file=spec.scheduler_file,
        kind=spec.executor,
        cluster=spec.cluster,
        retries=spec.retries,
    )


# ----------------------------------------------------------------- the sweep
@dataclass(frozen=True, slots=True)
class SweepResult:
    """What a sweep did: run counts by status, failures with their reasons."""

    directory: Path
    n_runs: int
    n_skipped: int
    n_run: int
    counts: dict[str, int]
    failures: list[tuple[float, int, str, str]]

    def summary_line(self) -> str:
        parts = ", ".join(f"{n} {s}" for s, n in sorted(self.counts.items()))
        line = f"{self.n_runs} runs ({parts}); {self.n_run} executed, {self.n_skipped} already done"
        if self.failures:
            why = Counter(r.split(":")[0] for *_, r in self.failures)
            line += "; not complete: " + ", ".join(f"{n}x {w}" for w, n in why.most_common())
        return line


def sweep(
    directory: str | Path,
    spec: CampaignSpec,
    scene: Scene,
    *,
    ks: Sequence[float] | None = None,
    role: str = ROLE_SWEEP,
    analyze: Callable[[Path, dict[str, Any]], None] | None = None,
    progress: bool = True,
    tasks: list[RunTask] | None = None,
) -> SweepResult:
    """Run every (k, seed) of ``spec`` (or ``ks``) that is not done yet, in parallel.

    Parameters
    ----------
    directory : the campaign directory (created).
    spec, scene : what to run; ``scene`` gives everything but k, the axes and the seed.
        Every value of the grid is checked against the scene first
        (:meth:`CampaignSpec.validate`): one bad value refuses the whole grid.
    ks : size ratios to run instead of ``spec.k`` (``verify`` passes ``spec.verify_k``).
    role : ``sweep`` or ``verify``, recorded in the index and summary.
    analyze : ``f(run_dir, options)`` writing forces.json, picklable (module level);
        default :func:`default_analyze`.
    tasks : run these instead of planning them (tests inject a bad scene this way).
    """
    ks = spec.k if ks is None else tuple(ks)
    if not ks and tasks is None:
        raise ConfigError(f"nothing to run: {K_HELP}")
    directory = Path(directory).resolve()  # workers run in the run directory
    if tasks is None:
        spec.validate(scene, ks)  # every value of the grid, before anything starts
    executor = make_executor(spec)
    try:
        info = executor.submit(probe_engine, spec.engine).result()
        if tasks is None:
            tasks = plan_runs(
                scene, ks, spec.seeds, info, engine=spec.engine, role=role, vary=spec.vary
            )
        camp = Campaign(directory)
        camp.write_record(spec, scene, info)
        index = camp.update_index(tasks)
        return _execute(camp, executor, spec, tasks, index, analyze, progress)
    except BaseException:
        executor.cancel()
        raise
    finally:
        executor.close()


def _execute(camp, executor, spec, tasks, index, analyze, progress) -> SweepResult:
    states, sources = plan_states(camp, tasks, spec.engine)
    todo = [t for t in tasks if RunState(states[t.run_id]).todo]
    futures: dict[Any, RunTask] = {}
    notes: dict[str, str] = {}
    bar = campaign_bar(len(tasks), enabled=progress)
    bar.update(len(tasks) - len(todo))
    try:
        for t in todo:
            extra = {"campaign": {"k": t.k, "seed": t.seed, "roles": list(t.roles)}}
            if t.values:
                extra["campaign"]["values"] = dict(t.values)
            fut = executor.submit(
                execute_task,
                t.scene.to_dict(),
                str(camp.run_path(t)),
                engine=spec.engine,
                state=states[t.run_id],
                source=sources.get(t.run_id),
                checkpoint_every=spec.checkpoint_every,
                analysis=dict(spec.analysis),
                analyze=analyze,
                extra_meta=extra,
            )
            futures[fut] = t
        for t, out in executor.results(futures):
            if out.get("reason"):
                notes[t.run_id] = out["reason"]
            bar.update(1)
            camp.write_summary(index, notes)
    except KeyboardInterrupt:
        executor.cancel()
        camp.write_summary(index, notes)
        raise
    finally:
        bar.close()
    rows = camp.write_summary(index, notes)
    mine = {t.run_id for t in tasks}
    rows = [r for r in rows if r["run_id"] in mine]
    failures = [
        (r["k"], r["seed"], r["status"], r["reason"] or "")
        for r in rows
        if r["status"] != RunStatus.COMPLETE
    ]
    return SweepResult(
        camp.path,
        len(rows),
        len(tasks) - len(todo),
        len(todo),
        dict(Counter(r["status"] for r in rows)),
        failures,
    )
