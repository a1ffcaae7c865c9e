"""``analyze``: one run directory in, the profile and the forces out.

Pattern (used everywhere in :mod:`vibroseg.analysis`): plain functions taking a
run and frozen options, returning frozen results; no hidden state.

    from vibroseg.analysis import analyze, AnalysisOptions, load_profile, load_forces
    result = analyze("runs/k6", AnalysisOptions(slab_height=0.01))
    result.profile      # pandas DataFrame, one row per slab (profile.csv)
    result.forces       # dict (forces.json)
    result.write()      # profile.csv and forces.json, atomically
"""

from __future__ import annotations

import dataclasses
import io
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from vibroseg.analysis import averaged as av
from vibroseg.analysis import balance as bz
from vibroseg.analysis import estimates as ez
from vibroseg.analysis import forces as fz
from vibroseg.analysis.conventions import conventions
from vibroseg.analysis.profile import STREAMING_MEANS, CycleBlocks, cycle_blocks, profile_frame
from vibroseg.analysis.slabs import SlabGrid
from vibroseg.analysis.steady import (
    FORCE_WINDOW_RULES,
    Window,
    cycle_of_samples,
    force_window,
    steady_state,
    whole_cycles,
)
from vibroseg.analysis.stress import SlabSums, slab_sums
from vibroseg.constants import GRAVITY, KIND_LARGE
from vibroseg.errors import AnalysisError, ConfigError
from vibroseg.paper import CD_FROUDE_EXPONENT, FROUDE_RANGE, LAMBDA
from vibroseg.rundir import RunDir
from vibroseg.stats import LONG_RUN_SE

#: Version of the forces.json / profile.csv layout.
ANALYSIS_SCHEMA = 1
GRADIENT_SOURCES = ("pressure", "hydrostatic", "reference")
#: Estimators of the run's own pressure gradient, the first the default
#: (docs/analysis.md, "Momentum balance").
GRADIENT_ESTIMATORS = ("control-variate", "plain", *av.ENGINE_ESTIMATORS)

ALPHA_EQ_NOTE = (
    "alpha_eq = m g / F_p on the intruder's plateau (after the rise, when plateau_reached), "
    "where the mean drag vanishes and no lambda is needed; it is NOT Eq. 8's alpha: on the "
    "plateau the intruder sits at the free surface, and F_p there misses the support of the "
    "bed below (at k = 6 alpha_eq ~ 2 against alpha ~ 0.7)"
)


@dataclass(frozen=True, slots=True, kw_only=True)
class AnalysisOptions:
    """Every choice of the analysis (all recorded in forces.json).

    Parameters
    ----------
    slab_height : slab height [m]; None: one small diameter d.
    streaming : ``"pooled"`` (Campbell, default) or ``"per-sample"`` streaming mean.
    dpdy_half_width : half-width W of the dp/dy fit band [m]; None: D/2 + d.
    gradient : which gradient enters Eq. 6: ``"pressure"`` (Eq. 5 profile of this run),
        ``"hydrostatic"`` (rho_bulk g of this run) or ``"reference"`` (Eq. 5 profile of
        ``reference_run`` at the intruder's height); None: reference when a reference
        run is given, else pressure.
    reference_run : the same bed without the intruder (``particles.n_large = 0``).
    window : user force window (t0, t1) [s]; None: ``force_window_rule``.
    force_window_rule : ``"rise"`` (default: the rise window alone when the intruder
        rose) or ``"rise-and-steady"`` (the rule before issue 10: the rise window within
        the steady state); :mod:`vibroseg.analysis.steady`.
    gradient_estimator : ``"control-variate"`` (the P gradient corrected by two zero-mean
        control variates from exact momentum balance, with the Cundall damping force;
        :mod:`vibroseg.analysis.balance`), ``"plain"`` (the P gradient alone), or from the
        engine's time-averaged slab stress of a run with ``numerics.stress_average_every``
        (:mod:`vibroseg.analysis.averaged`): ``"engine"`` (its P gradient) or
        ``"engine-control-variate"`` (with the sum-rule control variate); used when the
        gradient source is ``"pressure"``.
    lam : lambda of Eq. 11 [-]. cylinder_length : L of Eq. 9 [m] (1 m: per metre of depth).
    exponent : slope of Eq. 11 [-]. froude_range : where Eq. 11 is trusted [-].
    """

    slab_height: float | None = None
    streaming: str = "pooled"
    dpdy_half_width: float | None = None
    gradient: str | None = None
    reference_run: str | Path | None = None
    window: tuple[float, float] | None = None
    force_window_rule: str = FORCE_WINDOW_RULES[0]
    gradient_estimator: str = GRADIENT_ESTIMATORS[0]
    lam: float = LAMBDA
    cylinder_length: float = 1.0
    exponent: float = CD_FROUDE_EXPONENT
    froude_range: tuple[float, float] = FROUDE_RANGE

    def __post_init__(self) -> None:
        def positive(name: str, v: float | None) -> None:
            if v is not None and not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise ConfigError(
                    f"{name} must be a positive number of metres; got {v!r}", parameter=name
                )

        positive("slab_height", self.slab_height)
        positive("dpdy_half_width", self.dpdy_half_width)
        positive("cylinder_length", self.cylinder_length)
        if self.streaming not in STREAMING_MEANS:
            raise ConfigError(
                f"streaming must be one of {', '.join(STREAMING_MEANS)}; got {self.streaming!r}",
                parameter="streaming",
            )
        if self.gradient is not None and self.gradient not in GRADIENT_SOURCES:
            raise ConfigError(
                f"gradient must be one of {', '.join(GRADIENT_SOURCES)}; got {self.gradient!r}",
                parameter="gradient",
            )
        if self.gradient == "reference" and self.reference_run is None:
            raise ConfigError(
                "gradient='reference' needs reference_run (a run directory)",
                parameter="reference_run",
            )
        for name, allowed in (
            ("force_window_rule", FORCE_WINDOW_RULES),
            ("gradient_estimator", GRADIENT_ESTIMATORS),
        ):
            if getattr(self, name) not in allowed:
                raise ConfigError(
                    f"{name} must be one of {', '.join(allowed)}; got {getattr(self, name)!r}",
                    parameter=name,
                )
        if not math.isfinite(self.lam):
            raise ConfigError(f"lam must be a finite number; got {self.lam!r}", parameter="lam")
        if self.window is not None and not (self.window[1] > self.window[0] >= 0):
            raise ConfigError(
                f"window (t0, t1) needs 0 <= t0 < t1 [s]; got {self.window!r}", parameter="window"
            )
        lo, hi = self.froude_range
        if not 0 <= lo < hi:
            raise ConfigError(f"Froude range must satisfy 0 <= lo < hi; got {self.froude_range!r}")

    @property
    def gradient_source(self) -> str:
        return self.gradient or ("reference" if self.reference_run is not None else "pressure")

    def to_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        d["reference_run"] = None if self.reference_run is None else str(self.reference_run)
        d["gradient"] = self.gradient_source
        return d


@dataclass(frozen=True, slots=True)
class Analysis:
    """Result of :func:`analyze`: ``profile`` (DataFrame) and ``forces`` (dict)."""

    run: RunDir
    profile: pd.DataFrame
    forces: dict[str, Any]
    grid: SlabGrid
    blocks: CycleBlocks = field(repr=False)
    force_blocks: CycleBlocks | None = field(repr=False)

    @property
    def alpha(self) -> float | None:
        return self.forces["alpha"]

    @property
    def status(self) -> str:
        return self.forces["status"]

    def write(self, out: str | Path | None = None) -> Path:
        """Write profile.csv and forces.json into ``out`` (default: the run directory),
        each atomically (temporary file + rename); return ``out``. The profile figure is
        the picture stage's (:func:`vibroseg.viz.figures.save_profile`)."""
        out = Path(out) if out is not None else self.run.path
        buf = io.StringIO()
        buf.write(
            "# vibroseg profile: slab y in the lab frame (floor oscillates about y = 0); "
            f"window {self.forces['profile_window']}; see docs/analysis.md\n"
        )
        self.profile.to_csv(buf, index=False, float_format="%.9g")
        self.run.write_analysis(buf.getvalue(), self.forces, out)
        return out


def _as_run(run: RunDir | str | Path) -> RunDir:
    return run if isinstance(run, RunDir) else RunDir(run)


def _grid(run: RunDir, h: float) -> SlabGrid:
    sc = run.scene
    s = run.samples
    if s["t"].size == 0:
        raise AnalysisError(f"{run.path}: samples.npz holds no samples")
    top = float((s["x"][..., 1] + s["radius"][None, :]).max())
    return SlabGrid.covering(-sc.vibration.amplitude, top, h, sc.geometry.width)


@dataclass(frozen=True, slots=True)
class _Prepared:
    grid: SlabGrid
    sums: SlabSums
    cycle: np.ndarray
    steady: Any
    profile_window: Window


def _prepare(run: RunDir, h: float) -> _Prepared:
    sc, s = run.scene, run.samples
    grid = _grid(run, h)
    cycle = cycle_of_samples(s["t"], sc.period, sc.numerics.samples_per_cycle)
    m, v, x = s["mass"], s["v"], s["x"]
    ke = 0.5 * np.einsum("n,snk,snk->s", m, v, v)
    # area-weighted mean height of all discs: it measures the bed's dilation and, unlike the
    # small discs' centre of mass, does not move when the intruder and the small discs swap
    area = np.pi * s["radius"] ** 2
    centroid = x[..., 1] @ area / area.sum()
    steady = steady_state(ke, centroid, cycle, sc.period)
    if steady.window is not None:
        pw = steady.window
    else:
        avail = whole_cycles(cycle)
        avail = avail[avail >= 1] if (avail >= 1).any() else avail
        if avail.size == 0:
            raise AnalysisError(
                f"{run.path}: the run holds no whole vibration cycle to average over"
            )
        pw = Window(
            int(avail[0]),
            int(avail[-1]),
            avail[0] * sc.period,
            (avail[-1] + 1) * sc.period,
            "all_cycles_no_steady_state",
        )
    return _Prepared(grid, slab_sums(s, grid), cycle, steady, pw)


def analyze(run: RunDir | str | Path, options: AnalysisOptions | None = None) -> Analysis:
    """Profile, pressure gradient, buoyancy, drag and alpha of one run.

    Parameters
    ----------
    run : a complete run directory (or its path; incomplete runs are refused with
        :class:`~vibroseg.errors.RunIncompleteError`).
    options : the analysis choices (:class:`AnalysisOptions`).

    Returns
    -------
    Analysis : ``.profile`` (DataFrame, profile.csv), ``.forces`` (dict, forces.json).
    """
    opt = options or AnalysisOptions()
    run = _as_run(run)
    sc, s = run.scene, run.samples
    g = float(run.meta.get("derived", {}).get("gravity", GRAVITY))
    d, D = sc.particles.d_small, sc.d_large
    has_intruder = bool((s["kind"] == KIND_LARGE).any())
    h = opt.slab_height or d
    prep = _prepare(run, h)
    grid, cycle = prep.grid, prep.cycle
    blocks = cycle_blocks(
        prep.sums, cycle, prep.profile_window.cycles(), grid, g=g, streaming=opt.streaming
    )
    profile = profile_frame(blocks, grid)

    rise = ez.rise_of(run, has_intruder)
    rise_status = str(rise.get("status", "no_intruder"))
    # the rise window is used whenever the intruder climbed (also when U is within 2
    # standard errors of 0: the window still marks where it rose)
    rose = rise_status in ("rose", "rise_not_significant") and bool(rise.get("window"))
    steady_ok = prep.steady.window is not None
    fwin = None
    if steady_ok or rose or opt.window is not None:
        fwin = force_window(
            prep.steady.window,
            sc.period,
            rise_window=tuple(rise["window"]) if rose else None,
            user_window=opt.window,
            available=whole_cycles(cycle),
            rule=opt.force_window_rule,
        )
        if fwin is None and opt.window is not None:
            raise ConfigError(
                f"window={opt.window} holds fewer than 3 whole cycles of the run",
                parameter="window",
            )
    forces: dict[str, Any] = {
        "schema": ANALYSIS_SCHEMA,
        "run_dir": str(run.path),
        "run_id": run.meta.get("run_id"),
        "k": sc.particles.size_ratio,
        "D": D if has_intruder else None,
        "d": d,
        "g": g,
        "rho_small": sc.particles.density_small,
        "mass_model": sc.particles.mass_model,
        "intruder_mass": float(s["mass"][0]) if has_intruder else None,
        "U": rise.get("speed"),
        "U_err": rise.get("speed_err"),
        "rise_status": rise_status,
        "rise_window": rise.get("window"),
        "plateau_reached": rise.get("plateau_reached"),
        "steady_state": prep.steady.to_dict(),
        "profile_window": prep.profile_window.to_dict(),
        "force_window": fwin.to_dict() if fwin else None,
        "force_window_rule": opt.force_window_rule,
        "gradient_estimator": opt.gradient_estimator,
        "slab_height": grid.h,
        "n_slabs": grid.n,
        "streaming_mean": opt.streaming,
        "lambda": opt.lam,
        "cd_froude_exponent": opt.exponent,
        "L": opt.cylinder_length,
        "froude_range": list(opt.froude_range),
        "options": opt.to_dict(),
    }
    fblocks = None
    grad: dict[str, Any] = {"pressure": None, "hydrostatic": None, "reference": None}
    cv: dict[str, Any] | None = None
    nu: dict[str, Any] | None = None
    y_i = None
    w = opt.dpdy_half_width or (D / 2 + d)
    bal = None
    if has_intruder and fwin is not None:
        bal = bz.balance_series(s, grid, g, sc.damping.cundall)
        est = ez.window_estimates(
            prep.sums,
            cycle,
            grid,
            bal,
            fwin,
            s["x"][:, 0, 1],
            w,
            g=g,
            streaming=opt.streaming,
            floor_top=sc.vibration.amplitude,
        )
        fblocks, y_i, cv = est["blocks"], est["y"], est["cv"]
        forces["intruder_height_std"] = est["y_std"]
        grad["pressure"], grad["hydrostatic"] = est["pressure"], est["hydrostatic"]
        if opt.reference_run is not None:
            grad["reference"] = _reference_gradient(opt, y_i, w, h, g, run)
        nu = fz.nu_max_near(fblocks, grid, y_i, D, d)
    forces["intruder_height"] = y_i
    forces.setdefault("intruder_height_std", None)
    src = opt.gradient_source
    used = (cv if src == "pressure" and opt.gradient_estimator == "control-variate" else None) or (
        grad[src] or {}
    )
    eng = None
    if y_i is not None and fwin is not None:
        eng = av.window_gradient(
            s,
            timestep=sc.numerics.timestep,
            period=sc.period,
            width=sc.geometry.width,
            window=fwin,
            y_centre=y_i,
            half_width=w,
            g=g,
            floor_top=sc.vibration.amplitude,
            streaming=opt.streaming,
        )
    if src == "pressure" and opt.gradient_estimator in av.ENGINE_ESTIMATORS:
        ok = av.has_average(s) and opt.streaming == "pooled"
        used = av.chosen(eng, opt.gradient_estimator, available=ok)
    nu = nu or {}
    forces.update(
        {
            "dpdy": used.get("value"),
            "dpdy_err": used.get("err"),
            "dpdy_source": src,
            "dpdy_fit": {k: (grad[src] or {}).get(k) for k in ez.FIT_KEYS} if grad[src] else None,
            **{f"dpdy_{name}": (grad[name] or {}).get("value") for name in GRADIENT_SOURCES},
            **{f"dpdy_{name}_err": (grad[name] or {}).get("err") for name in GRADIENT_SOURCES},
            "dpdy_control_variate": (cv or {}).get("value"),
            "dpdy_control_variate_err": (cv or {}).get("err"),
            "momentum_balance": ez.balance_dict(cv, bal),
            "engine_average": av.summary(eng),
            "reference_run": None if opt.reference_run is None else str(opt.reference_run),
            "nu_max": nu.get("value"),
            "nu_max_err": nu.get("err"),
            "nu_max_height": nu.get("height"),
            "nu_max_rule": fz.NU_MAX_RULE,
        }
    )
    forces.update(
        fz.buoyancy_and_alpha(
            D=D,
            d=d,
            rho_small=sc.particles.density_small,
            m_large=forces["intruder_mass"],
            g=g,
            U=forces["U"],
            U_err=forces["U_err"],
            rise_status=rise_status,
            steady=fwin is not None,
            dpdy=forces["dpdy"],
            dpdy_err=forces["dpdy_err"],
            nu_max=forces["nu_max"],
            nu_max_err=forces["nu_max_err"],
            lam=opt.lam,
            exponent=opt.exponent,
            L=opt.cylinder_length,
            froude_range=opt.froude_range,
        )
    )
    tc, yc = ez.intruder_cycle_means(run, has_intruder)
    forces.update(
        ez.alpha_eq(
            sums=prep.sums,
            cycle=cycle,
            grid=grid,
            bal=bal,
            rise=rise,
            t_cycle=tc,
            y_cycle=yc,
            y_intruder=s["x"][:, 0, 1],
            period=sc.period,
            D=D,
            half_width=w,
            g=g,
            streaming=opt.streaming,
            estimator=opt.gradient_estimator,
            floor_top=sc.vibration.amplitude,
            m_large=forces["intruder_mass"],
            note=ALPHA_EQ_NOTE,
        )
    )
    forces["errors"] = {
        "method": LONG_RUN_SE,
        "series": "one value per whole vibration cycle of the window",
        "tau": {
            **{f"dpdy_{n}": (grad[n] or {}).get("tau") for n in GRADIENT_SOURCES},
            "dpdy_control_variate": (cv or {}).get("tau"),
            "dpdy_engine": ((eng or {}).get("plain") or {}).get("tau"),
            "nu_max": nu.get("tau"),
        },
        "n_cycles": (grad["pressure"] or {}).get("n_cycles"),
        "U": "rise rule (vibroseg.analysis.rise): long-run variance of the per-cycle height "
        "increments x sqrt(6/5)",
        "F_p, F_d, net_force, alpha": "first order (delta method) from the errors of dpdy, "
        "U and nu_max, taken as independent",
        "dpdy_control_variate": bz.CONTROL_VARIATE_ERROR,
        "between_seeds": ez.BETWEEN_SEEDS,
    }
    forces["conventions"] = conventions(forces)
    return Analysis(run, profile, forces, grid, blocks, fblocks)


def _reference_gradient(
    opt: AnalysisOptions, y_i: float, w: float, h: float, g: float, run: RunDir
):
    ref = RunDir(opt.reference_run)
    rs, sc = ref.scene, run.scene
    if rs.geometry.width != sc.geometry.width or rs.particles.d_small != sc.particles.d_small:
        raise ConfigError(
            f"reference_run={ref.path} is not the same bed (width or d differ)",
            parameter="reference_run",
        )
    prep = _prepare(ref, h)
    if prep.steady.window is None:
        raise AnalysisError(
            f"reference_run={ref.path} has no steady state", parameter="reference_run"
        )
    blocks = cycle_blocks(
        prep.sums, prep.cycle, prep.steady.window.cycles(), prep.grid, g=g, streaming=opt.streaming
    )
    fit = fz.gradient_fit(blocks, prep.grid, "P", y_i, w)
    fit["n_large"] = rs.particles.n_large
    return fit


def load_profile(run_dir: str | Path) -> pd.DataFrame:
    """Read ``profile.csv`` written by :meth:`Analysis.write`."""
    return RunDir(run_dir, require_complete=False).profile


def load_forces(run_dir: str | Path) -> dict[str, Any]:
    """Read ``forces.json`` written by :meth:`Analysis.write`."""
    return RunDir(run_dir, require_complete=False).forces
