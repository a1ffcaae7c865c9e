"""The stages of :func:`vibroseg.analysis.analyze` (MDAnalysis' per-step functions):
each fills one section of the :class:`~vibroseg.records.Forces` record, in pipeline
order, from the prepared run (:mod:`vibroseg.analysis.prepare`) and the sections
before it:

    rise -> windows -> profile -> gradient -> forces -> plateau, then errors

Each is short enough to read at once and returns frozen values; none keeps state.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import pandas as pd

from vibroseg.analysis import averaged as av
from vibroseg.analysis import balance as bz
from vibroseg.analysis import estimates as ez
from vibroseg.analysis import forces as fz
from vibroseg.analysis.prepare import PreparedRun, averaging
from vibroseg.analysis.profile import CycleBlocks, cycle_blocks, profile_frame
from vibroseg.analysis.steady import force_window, whole_cycles
from vibroseg.errors import AnalysisError, ConfigError
from vibroseg.records import (
    Errors,
    ErrorTaus,
    ForceTerms,
    Gradient,
    GradientFit,
    Plateau,
    ProfileSection,
    RiseSection,
    RiseStatus,
    RunInfo,
    Window,
    Windows,
)
from vibroseg.rundir import RunDir
from vibroseg.stats import LONG_RUN_SE

ALPHA_EQ_NOTE = (
    "alpha_eq = m g / F_p on the intruder's plateau (after the rise, when plateau_reached), "
    "where the mean drag vanishes and no lambda is needed; it is NOT Eq. 8's alpha: on the "
    "plateau the intruder sits at the free surface, and F_p there misses the support of the "
    "bed below (at k = 6 alpha_eq ~ 2 against alpha ~ 0.7)"
)


def run_info(r: PreparedRun) -> RunInfo:
    """The run analysed and its bed."""
    p = r.scene.particles
    return RunInfo(
        run_dir=str(r.rd.path),
        run_id=r.rd.meta.get("run_id"),
        k=p.size_ratio,
        D=r.D if r.has_intruder else None,
        d=r.d,
        g=r.g,
        rho_small=p.density_small,
        mass_model=p.mass_model,
        intruder_mass=r.intruder_mass,
    )


def rise(r: PreparedRun) -> tuple[RiseSection, dict[str, Any]]:
    """The rise by today's rule, as the section and as the rule's own record."""
    rule = ez.rise_of(r.rd, r.has_intruder)
    window = rule.get("window")  # a list when read back from meta.json
    section = RiseSection(
        U=rule.get("speed"),
        U_err=rule.get("speed_err"),
        rise_status=RiseStatus(rule.get("status", RiseStatus.NO_INTRUDER)),
        rise_window=None if window is None else (window[0], window[1]),
        plateau_reached=rule.get("plateau_reached"),
    )
    return section, rule


def windows(r: PreparedRun, rise: RiseSection) -> Windows:
    """The steady state, the profile's window and the force window (None when no rule
    gives one). The rise window is used whenever the intruder climbed (also when U is
    within 2 standard errors of 0: the window still marks where it rose)."""
    opt, avg = r.opt, r.avg
    rise_window = rise.rise_window if rise.rise_status.climbed and rise.rise_window else None
    fwin = None
    if avg.steady.window is not None or rise_window is not None or opt.window is not None:
        fwin = force_window(
            avg.steady.window,
            r.scene.period,
            rise_window=rise_window,
            user_window=opt.window,
            available=whole_cycles(avg.cycle),
            rule=opt.force_window_rule,
        )
        if fwin is None and opt.window is not None:
            raise ConfigError(
                f"window={opt.window} holds fewer than 3 whole cycles of the run",
                parameter="window",
            )
    return Windows(
        steady_state=avg.steady,
        profile_window=avg.profile_window,
        force_window=fwin,
        force_window_rule=opt.force_window_rule,
    )


def profile(r: PreparedRun) -> tuple[ProfileSection, pd.DataFrame, CycleBlocks]:
    """The slab profile over the profile window: the section, profile.csv's frame and
    the cycle blocks it averages."""
    avg = r.avg
    blocks = cycle_blocks(
        avg.sums, avg.cycle, avg.profile_window.cycles(), avg.grid, g=r.g, streaming=r.opt.streaming
    )
    section = ProfileSection(
        slab_height=avg.grid.h, n_slabs=avg.grid.n, streaming_mean=r.opt.streaming
    )
    return section, profile_frame(blocks, avg.grid), blocks


@dataclass(frozen=True, slots=True)
class GradientWork:
    """The gradient stage's section and the estimates the later stages use."""

    section: Gradient
    blocks: CycleBlocks | None
    balance: bz.BalanceSeries | None
    fits: dict[str, dict[str, Any] | None]
    cv: dict[str, Any] | None
    engine: dict[str, Any] | None


def _window_fits(r: PreparedRun, fwin: Window) -> dict[str, Any]:
    """The force window's estimates (:func:`vibroseg.analysis.estimates.window_estimates`),
    the momentum-balance series and the reference run's fit."""
    s, sc = r.samples, r.scene
    bal = bz.balance_series(s, r.avg.grid, r.g, sc.damping.cundall)
    est = ez.window_estimates(
        r.avg.sums,
        r.avg.cycle,
        r.avg.grid,
        bal,
        fwin,
        s["x"][:, 0, 1],
        r.half_width,
        g=r.g,
        streaming=r.opt.streaming,
        floor_top=sc.vibration.amplitude,
    )
    reference = None
    if r.opt.reference_run is not None:
        reference = _reference_gradient(r, est["y"])
    return {**est, "balance": bal, "reference": reference}


def _engine_estimate(r: PreparedRun, fwin: Window, y_i: float) -> dict[str, Any] | None:
    """dp/dy from the engine's time-averaged slab stress over the force window."""
    sc = r.scene
    return av.window_gradient(
        r.samples,
        timestep=sc.numerics.timestep,
        period=sc.period,
        width=sc.geometry.width,
        window=fwin,
        y_centre=y_i,
        half_width=r.half_width,
        g=r.g,
        floor_top=sc.vibration.amplitude,
        streaming=r.opt.streaming,
    )


def gradient(r: PreparedRun, fwin: Window | None) -> GradientWork:
    """-dP/dy at the intruder over the force window, from every source, and the one
    Eq. 6 uses (``gradient`` source by ``gradient_estimator``)."""
    opt = r.opt
    est: dict[str, Any] = {}
    if r.has_intruder and fwin is not None:
        est = _window_fits(r, fwin)
    fits: dict[str, dict[str, Any] | None] = {
        "pressure": est.get("pressure"),
        "hydrostatic": est.get("hydrostatic"),
        "reference": est.get("reference"),
    }
    cv, y_i, src = est.get("cv"), est.get("y"), opt.gradient_source
    cv_chosen = cv if src == "pressure" and opt.gradient_estimator == "control-variate" else None
    used = cv_chosen or fits[src] or {}
    eng = _engine_estimate(r, fwin, y_i) if y_i is not None and fwin is not None else None
    if src == "pressure" and opt.gradient_estimator in av.ENGINE_ESTIMATORS:
        ok = av.has_average(r.samples) and opt.streaming == "pooled"
        used = av.chosen(eng, opt.gradient_estimator, available=ok)
    fit = fits[src]

    def value(name: str, key: str) -> Any:
        return (fits[name] or {}).get(key)

    section = Gradient(
        gradient_estimator=opt.gradient_estimator,
        intruder_height=y_i,
        intruder_height_std=est.get("y_std"),
        dpdy=used.get("value"),
        dpdy_err=used.get("err"),
        dpdy_source=src,
        dpdy_fit=GradientFit(**{k: fit[k] for k in ez.FIT_KEYS}) if fit else None,
        dpdy_pressure=value("pressure", "value"),
        dpdy_hydrostatic=value("hydrostatic", "value"),
        dpdy_reference=value("reference", "value"),
        dpdy_pressure_err=value("pressure", "err"),
        dpdy_hydrostatic_err=value("hydrostatic", "err"),
        dpdy_reference_err=value("reference", "err"),
        dpdy_control_variate=(cv or {}).get("value"),
        dpdy_control_variate_err=(cv or {}).get("err"),
        momentum_balance=ez.momentum_balance(cv, est.get("balance")),
        engine_average=av.summary(eng),
        reference_run=None if opt.reference_run is None else str(opt.reference_run),
    )
    return GradientWork(section, est.get("blocks"), est.get("balance"), fits, cv, eng)


def nu_max(r: PreparedRun, work: GradientWork) -> dict[str, Any]:
    """nu_max near the intruder over the force window ({} when undefined)."""
    y_i = work.section.intruder_height
    if work.blocks is None or y_i is None:
        return {}
    return fz.nu_max_near(work.blocks, r.avg.grid, y_i, r.D, r.d) or {}


def forces(
    r: PreparedRun, rise: RiseSection, fwin: Window | None, grad: Gradient, nu: dict[str, Any]
) -> ForceTerms:
    """Buoyancy, drag, weight, net force and alpha (Eq. 6, 8-11) with alpha's status."""
    opt = r.opt
    terms = fz.buoyancy_and_alpha(
        D=r.D,
        d=r.d,
        rho_small=r.scene.particles.density_small,
        m_large=r.intruder_mass,
        g=r.g,
        U=rise.U,
        U_err=rise.U_err,
        rise_status=rise.rise_status,
        steady=fwin is not None,
        dpdy=grad.dpdy,
        dpdy_err=grad.dpdy_err,
        nu_max=nu.get("value"),
        nu_max_err=nu.get("err"),
        lam=opt.lam,
        exponent=opt.exponent,
        L=opt.cylinder_length,
        froude_range=opt.froude_range,
    )
    return ForceTerms(
        nu_max=nu.get("value"),
        nu_max_err=nu.get("err"),
        nu_max_height=nu.get("height"),
        nu_max_rule=fz.NU_MAX_RULE,
        **{**terms, "warnings": tuple(terms["warnings"])},
        lam=opt.lam,
        cd_froude_exponent=opt.exponent,
        L=opt.cylinder_length,
        froude_range=opt.froude_range,
    )


def plateau(
    r: PreparedRun, rise: RiseSection, rise_rule: dict[str, Any], work: GradientWork
) -> Plateau:
    """alpha_eq on the intruder's plateau after the rise window."""
    tc, yc = ez.intruder_cycle_means(r.rd, r.has_intruder)
    return ez.alpha_eq(
        sums=r.avg.sums,
        cycle=r.avg.cycle,
        grid=r.avg.grid,
        bal=work.balance,
        rise=rise_rule,
        rise_status=rise.rise_status,
        t_cycle=tc,
        y_cycle=yc,
        y_intruder=r.samples["x"][:, 0, 1],
        period=r.scene.period,
        D=r.D,
        half_width=r.half_width,
        g=r.g,
        streaming=r.opt.streaming,
        estimator=r.opt.gradient_estimator,
        floor_top=r.scene.vibration.amplitude,
        m_large=r.intruder_mass,
        note=ALPHA_EQ_NOTE,
    )


def errors(work: GradientWork, nu: dict[str, Any]) -> Errors:
    """How each error of the record was computed, with the series' tau [cycles]."""

    def tau(name: str) -> Any:
        return (work.fits[name] or {}).get("tau")

    return Errors(
        method=LONG_RUN_SE,
        series="one value per whole vibration cycle of the window",
        tau=ErrorTaus(
            dpdy_pressure=tau("pressure"),
            dpdy_hydrostatic=tau("hydrostatic"),
            dpdy_reference=tau("reference"),
            dpdy_control_variate=(work.cv or {}).get("tau"),
            dpdy_engine=((work.engine or {}).get("plain") or {}).get("tau"),
            nu_max=nu.get("tau"),
        ),
        n_cycles=(work.fits["pressure"] or {}).get("n_cycles"),
        U="rise rule (vibroseg.analysis.rise): long-run variance of the per-cycle height "
        "increments x sqrt(6/5)",
        forces="first order (delta method) from the errors of dpdy, U and nu_max, taken as "
        "independent",
        dpdy_control_variate=bz.CONTROL_VARIATE_ERROR,
        between_seeds=ez.BETWEEN_SEEDS,
    )


def _reference_gradient(r: PreparedRun, y_i: float) -> dict[str, Any]:
    """The Eq. 5 gradient of ``reference_run`` (the same bed without the intruder) over
    its steady state, in the band at the intruder's height ``y_i`` [m]."""
    opt = r.opt
    ref = RunDir(opt.reference_run)  # type: ignore[arg-type]
    rs, sc = ref.scene, r.scene
    if rs.geometry.width != sc.geometry.width or rs.particles.d_small != sc.particles.d_small:
        raise ConfigError(
            f"reference_run={ref.path} is not the same bed (width or d differ)",
            parameter="reference_run",
        )
    avg = averaging(ref, opt.slab_height or r.d)
    if avg.steady.window is None:
        raise AnalysisError(
            f"reference_run={ref.path} has no steady state", parameter="reference_run"
        )
    blocks = cycle_blocks(
        avg.sums, avg.cycle, avg.steady.window.cycles(), avg.grid, g=r.g, streaming=opt.streaming
    )
    fit = fz.gradient_fit(blocks, avg.grid, "P", y_i, r.half_width)
    fit["n_large"] = rs.particles.n_large
    return fit
