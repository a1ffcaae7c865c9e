"""What a campaign runs: its spec (size ratios x axes x seeds, how to execute), read
from a campaign file or given as parameters, the grid, and each run's identity.
The axes (any scene key, or a derived quantity) are in :mod:`.axes`."""

from __future__ import annotations

import itertools
import math
import os
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

from vibroseg.campaign import axes as _axes
from vibroseg.campaign import packaged as campaigns
from vibroseg.campaign.cluster import JOBQUEUE_EXECUTORS, check_cluster_options
from vibroseg.engine import DEFAULT_ENGINE, engine_names, get_engine
from vibroseg.errors import ConfigError
from vibroseg.run.execute import run_id
from vibroseg.scene.io import load_toml
from vibroseg.scene.model import Scene

EXECUTORS = ("local", "dask", *JOBQUEUE_EXECUTORS)
#: Times a run whose worker process died is run again before it is recorded as
#: ``worker_died`` (a run that kills its worker every time costs 1 + this many attempts).
DEFAULT_RETRIES = 2
ROLE_SWEEP, ROLE_VERIFY = "sweep", "verify"
K_HELP = "k takes 'START:STOP[:STEP]' (or 'START:STOP' with step=...) or 'K1,K2,...'; every k > 1"
#: Step of a ``START:STOP`` range given without one [-].
DEFAULT_K_STEP = 0.5
_CAMPAIGN_KEYS = (
    "k",
    "k_step",
    "seeds",
    "workers",
    "verify_k",
    "vary",
    "analysis",
    "engine",
    "executor",
    "scheduler",
    "scheduler_file",
    "retries",
    "cluster",
    "checkpoint_every",
)


# ----------------------------------------------------------------- the spec
def parse_k(text: str | Sequence[float], step: float | None = None) -> tuple[float, ...]:
    """Size ratios from ``"3.5:8"`` (with ``step``), ``"3.5:8:0.25"``, ``"3.8,4.3"``
    or a list; STOP is included when the step lands on it. Sorted, unique.

    Raises
    ------
    ConfigError
        Empty or malformed, a step <= 0, or a k <= 1 (one line naming k).
    """
    if not isinstance(text, str):
        values = _numbers(list(text), text)
    elif ":" in text:
        parts = text.split(":")
        if len(parts) not in (2, 3) or (len(parts) == 3 and step is not None):
            raise ConfigError(f"{K_HELP}; got {text!r}", parameter="k")
        start, stop, *rest = _numbers(parts, text)
        st = rest[0] if rest else (DEFAULT_K_STEP if step is None else step)
        if not (math.isfinite(st) and st > 0):
            raise ConfigError(f"k step must be > 0; got {st:g} ({K_HELP})", parameter="k")
        if stop < start:
            raise ConfigError(f"k range {text!r} is empty: STOP < START ({K_HELP})", parameter="k")
        n = int(math.floor((stop - start) / st + 1e-9))
        values = [round(start + i * st, 10) for i in range(n + 1)]
    else:
        values = _numbers([p for p in text.split(",") if p.strip()], text)
    if not values:
        raise ConfigError(f"k is empty ({K_HELP}); got {text!r}", parameter="k")
    bad = [v for v in values if not (math.isfinite(v) and v > 1)]
    if bad:
        raise ConfigError(
            f"k values must be > 1 (the intruder is the larger particle); got {bad[0]:g}",
            parameter="k",
        )
    return tuple(sorted(set(values)))


def _numbers(parts: list[Any], text: Any) -> list[float]:
    try:
        return [float(p) for p in parts]
    except (TypeError, ValueError):
        raise ConfigError(f"{K_HELP}; got {text!r}", parameter="k") from None


def parse_seeds(value: int | Sequence[int]) -> tuple[int, ...]:
    """``N`` means seeds 1..N; a list is taken as given."""
    if isinstance(value, bool) or (isinstance(value, int) and value < 1):
        raise ConfigError(
            f"seeds must be an integer >= 1 or a list of seeds; got {value!r}", parameter="seeds"
        )
    seeds = tuple(range(1, value + 1)) if isinstance(value, int) else tuple(value)
    if not seeds or not all(
        isinstance(s, int) and not isinstance(s, bool) and s >= 1 for s in seeds
    ):
        raise ConfigError(
            f"seeds must be an integer >= 1 or a list of seeds >= 1; got {value!r}",
            parameter="seeds",
        )
    return tuple(sorted(set(seeds)))


@dataclass(frozen=True, slots=True, kw_only=True)
class CampaignSpec:
    """What to run: size ratios ``k`` [-] x the axes ``vary`` (``{section.key:
    values}``, :mod:`.axes`) x ``seeds``, held-out ``verify_k`` [-], options passed
    to the per-run analysis, and how to execute (``workers`` processes, ``executor``
    local or dask at ``scheduler``)."""

    k: tuple[float, ...] = ()
    seeds: tuple[int, ...] = (1,)
    verify_k: tuple[float, ...] = ()
    vary: dict[str, tuple[Any, ...]] = field(default_factory=dict)
    analysis: dict[str, Any] = field(default_factory=dict)
    workers: int | None = None
    engine: str = DEFAULT_ENGINE
    executor: str = "local"
    scheduler: str | None = None
    scheduler_file: str | None = None
    retries: int = DEFAULT_RETRIES
    cluster: dict[str, Any] = field(default_factory=dict)
    #: simulated seconds between restart points of each run (0: none; docs/long-runs.md)
    checkpoint_every: float = 0.0

    def __post_init__(self) -> None:
        if self.executor not in EXECUTORS:
            raise ConfigError(
                f"executor must be one of {', '.join(EXECUTORS)}; got {self.executor!r}",
                parameter="executor",
            )
        if self.engine not in engine_names():
            raise ConfigError(
                f"engine must be one of {', '.join(engine_names())}; got {self.engine!r}",
                parameter="engine",
            )
        if self.workers is not None and not (isinstance(self.workers, int) and self.workers >= 1):
            raise ConfigError(
                f"workers must be an integer >= 1; got {self.workers!r}", parameter="workers"
            )
        self._check_execution()
        c = self.checkpoint_every
        if isinstance(c, bool) or not (isinstance(c, int | float) and math.isfinite(c) and c >= 0):
            raise ConfigError(
                f"checkpoint_every must be a number of simulated seconds >= 0 (0: none); got {c!r}",
                parameter="checkpoint_every",
            )

    def _check_execution(self) -> None:
        r = self.retries
        if not (isinstance(r, int) and not isinstance(r, bool) and 0 <= r <= 100):
            raise ConfigError(f"retries must be an integer 0..100; got {r!r}", parameter="retries")
        if self.scheduler is not None and self.scheduler_file is not None:
            raise ConfigError(
                "scheduler and scheduler_file are two ways to name one scheduler; give one",
                parameter="scheduler_file",
            )
        if (self.scheduler or self.scheduler_file) and self.executor != "dask":
            which = "scheduler" if self.scheduler else "scheduler_file"
            raise ConfigError(
                f"{which} needs executor='dask'; got executor={self.executor!r}", parameter=which
            )
        if not isinstance(self.cluster, dict):
            raise ConfigError(
                f"cluster must be a table of batch-job options; got {self.cluster!r}",
                parameter="cluster",
            )
        check_cluster_options(self.cluster)
        given = [k for k, v in self.cluster.items() if v is not None]
        if given and self.executor not in JOBQUEUE_EXECUTORS:
            raise ConfigError(
                f"{given[0]} needs executor='slurm' or executor='pbs'; "
                f"got executor={self.executor!r}",
                parameter=given[0],
            )

    @property
    def n_workers(self) -> int:
        """``workers``, or one per core available to this process."""
        if self.workers:
            return self.workers
        return (
            len(os.sched_getaffinity(0))
            if hasattr(os, "sched_getaffinity")
            else os.cpu_count() or 1
        )

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    def points(self) -> list[dict[str, Any]]:
        """Every combination of the axes' values (one empty point without axes)."""
        keys = list(self.vary)
        return [
            dict(zip(keys, combo, strict=True)) for combo in itertools.product(*self.vary.values())
        ]

    def validate(self, scene: Scene, ks: Iterable[float] | None = None) -> None:
        """Build every scene of the grid (k x axes) before anything runs; the first
        refused value raises one ConfigError naming it (each axis value alone first,
        so that the message names the value rather than a combination)."""
        ks = tuple(self.k if ks is None else ks) or (scene.particles.size_ratio,)
        for k in ks:
            base = scene.with_overrides({"particles.size_ratio": float(k)})
            for key, values in self.vary.items():
                for value in values:
                    _axes.apply(base, {key: value})
            for point in self.points():
                _axes.apply(base, point)


def load_campaign(path: str | Path) -> tuple[CampaignSpec, Scene]:
    """Read a campaign file (a path, or a packaged campaign's name such as ``"quick"``):
    its ``[campaign]`` table and its ``[scene]`` tables."""
    path = campaigns.find(path)
    data = load_toml(path)
    table = data.get("campaign", {})
    unknown = sorted(set(table) - set(_CAMPAIGN_KEYS))
    if unknown:
        raise ConfigError(
            f"{path}: unknown [campaign] key {unknown[0]!r}; "
            f"valid keys: {', '.join(_CAMPAIGN_KEYS)}"
        )
    kw: dict[str, Any] = {}
    if "k" in table:
        kw["k"] = parse_k(table["k"], table.get("k_step"))
    if "verify_k" in table:
        kw["verify_k"] = parse_k(table["verify_k"])
    if "seeds" in table:
        kw["seeds"] = parse_seeds(table["seeds"])
    if "vary" in table:
        if not isinstance(table["vary"], dict):
            raise ConfigError(f"{path}: [campaign.vary] must be a table of key = values")
        kw["vary"] = _axes.parse_vary(table["vary"])
    if not isinstance(table.get("analysis", {}), dict):
        raise ConfigError(f"{path}: [campaign.analysis] must be a table of option = value")
    for key in ("analysis", "workers", "engine", "executor", "scheduler", "scheduler_file"):
        if key in table:
            kw[key] = table[key]
    for key in ("retries", "cluster", "checkpoint_every"):  # checked by CampaignSpec
        if key in table:
            kw[key] = table[key]
    return CampaignSpec(**kw), Scene.from_toml(path)


def spec_from_options(
    campaign: str | Path | None = None,
    *,
    k: str | None = None,
    step: float | None = None,
    seeds: int | None = None,
    vary: Sequence[str] | Mapping[str, Any] | None = None,
    checkpoint_every: float | None = None,
    workers: int | None = None,
    engine: str | None = None,
    executor: str | None = None,
    scheduler: str | None = None,
    scheduler_file: str | None = None,
    retries: int | None = None,
    cluster: Mapping[str, Any] | None = None,
) -> CampaignSpec:
    """The campaign file's spec with the command-line options that were given
    (``vary`` axes are added to the file's; an axis given in both takes the option's
    values)."""
    spec = load_campaign(campaign)[0] if campaign is not None else CampaignSpec()
    if k is None and step is not None:
        raise ConfigError(f"step needs a range k='START:STOP' ({K_HELP})", parameter="step")
    changes: dict[str, Any] = {}
    if k is not None:
        changes["k"] = parse_k(k, step)
    if seeds is not None:
        changes["seeds"] = parse_seeds(seeds)
    if vary:
        given = _axes.parse_vary(vary)
        changes["vary"] = _axes.parse_vary(
            {**{k: v for k, v in spec.vary.items() if k not in given}, **given}
        )
    if scheduler is not None:
        changes["scheduler"], changes["executor"] = scheduler, "dask"
    if scheduler_file is not None:
        changes["scheduler_file"], changes["executor"] = str(scheduler_file), "dask"
    if retries is not None:
        changes["retries"] = retries
    if checkpoint_every is not None:
        changes["checkpoint_every"] = checkpoint_every
    given = {key: v for key, v in (cluster or {}).items() if v is not None}
    if given:  # the options given override the file's, one by one
        changes["cluster"] = {**spec.cluster, **given}
    for key, value in (("workers", workers), ("engine", engine), ("executor", executor)):
        if value is not None:
            changes[key] = value
    spec = replace(spec, **changes)
    if not spec.k:
        raise ConfigError(
            f"no size ratios: give k or a campaign file with k ({K_HELP})", parameter="k"
        )
    return spec


# ----------------------------------------------------------------- identity
@dataclass(frozen=True, slots=True)
class RunTask:
    """One run of a campaign: its (k, axis values, seed), scene and identity.
    ``values`` holds every axis value and, for a derived axis, the scene value it set."""

    k: float
    seed: int
    scene: Scene
    run_id: str
    dirname: str
    roles: tuple[str, ...] = (ROLE_SWEEP,)
    values: tuple[tuple[str, Any], ...] = ()

    @property
    def key(self) -> str:
        """The run's key in index.json: ``"k,seed"``, then ``;axis=value`` per axis."""
        tail = "".join(f";{k}={_axes.format_value(v)}" for k, v in self.values)
        return f"{self.k:g},{self.seed}{tail}"


def plan_runs(
    scene: Scene,
    ks: Iterable[float],
    seeds: Iterable[int],
    engine_info: dict[str, Any],
    *,
    engine: str = DEFAULT_ENGINE,
    role: str = ROLE_SWEEP,
    vary: Mapping[str, Sequence[Any]] | None = None,
) -> list[RunTask]:
    """One task per (k, axis values, seed): the scene with that size ratio, those
    values (:func:`.axes.apply`) and seed, its run id (:func:`vibroseg.run.execute.run_id`:
    scene, rendered deck, engine version) and its directory name
    ``k<k>[-<axis values>]-s<seed>-<id>`` (:func:`.axes.tag`)."""
    eng = get_engine(engine)
    keys = list(vary or {})
    points = [dict(zip(keys, c, strict=True)) for c in itertools.product(*(vary or {}).values())]
    tasks = []
    for k in ks:
        for point in points:
            base = scene.with_overrides({"particles.size_ratio": float(k)})
            at, recorded = _axes.apply(base, point)
            name = f"k{k:g}-" + (f"{_axes.tag(recorded, keys)}-" if keys else "")
            values = tuple((c, recorded[c]) for c in _axes.columns(point))
            for seed in seeds:
                s = at.with_overrides({"numerics.seed": int(seed)})
                rid = run_id(s, engine_info, eng.render(s))
                tasks.append(
                    RunTask(float(k), int(seed), s, rid, f"{name}s{seed}-{rid}", (role,), values)
                )
    return tasks
