"""Every figure of vibroseg (after freud's ``plot`` module): each function takes data
and returns a matplotlib ``Figure``; :func:`save` writes one atomically as PNG.

matplotlib is imported inside the functions (the Agg canvas, no pyplot state), so
importing this module costs nothing and the command line's help stays instant.

- :func:`profile_figure`: a run's stress profile (``profile.png``).
- :func:`rise_curves_figure`, :func:`rise_window_figure`, :func:`alpha_figure`,
  :func:`speed_figure`: a campaign's figures, after the paper's Fig. 3, 4 and 6.
- :func:`engines_figure`, :func:`tradeoff_figure`, :func:`stability_map_figure`: the
  studies' figures.
"""

from __future__ import annotations

import io
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from vibroseg import paper
from vibroseg.constants import PROFILE_FIGURE
from vibroseg.fitting import predict_alpha
from vibroseg.storage import atomic_write_bytes

#: Resolution of every PNG unless a figure asks for another [dots per inch].
DPI = 120


def _figure(**kw: Any):
    from matplotlib.figure import Figure

    return Figure(**kw)


def save(fig: Any, path: str | Path, *, dpi: int = DPI, tight: bool = False) -> Path:
    """Write ``fig`` to ``path`` as PNG through a temporary file and a rename."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, **({"bbox_inches": "tight"} if tight else {}))
    path = Path(path)
    atomic_write_bytes(path, buf.getvalue())
    return path


# ----------------------------------------------------------------- one run
def profile_figure(profile: pd.DataFrame, forces: Mapping[str, Any], *, title: str = ""):
    """The streaming, collisional and total pressure [Pa] and the hydrostatic
    reference against height [m], with the intruder's mean height and the fit band."""
    fig = _figure(figsize=(5.5, 6.0), layout="constrained")
    ax = fig.add_subplot()
    y = profile["y"].to_numpy()
    lines = (
        ("P_s", "streaming $P_s$", "tab:orange"),
        ("P_c", "collisional $P_c$", "tab:green"),
        ("P", "total $P = (\\sigma_{xx}+\\sigma_{yy})/2$", "black"),
        ("sigma_yy", "total $\\sigma_{yy}$", "tab:blue"),
        ("hydrostatic", "$g\\,$(mass above $y$)$/W$", "tab:red"),
    )
    for col, label, colour in lines:
        val = profile[col].to_numpy()
        err = profile[f"{col}_err"].fillna(0).to_numpy()
        style = "--" if col in ("hydrostatic", "sigma_yy") else "-"
        ax.plot(val, y, style, color=colour, label=label, lw=1.4)
        ax.fill_betweenx(y, val - err, val + err, color=colour, alpha=0.2, lw=0)
    h = forces.get("intruder_height")
    if h is not None:
        ax.axhline(h, color="grey", lw=1, label="intruder mean height")
        fit = forces.get("dpdy_fit") or {}
        if fit.get("y_lo") is not None:
            ax.axhspan(
                fit["y_lo"], fit["y_hi"], color="grey", alpha=0.12, lw=0, label="dp/dy fit band"
            )
    ax.axhline(0.0, color="k", lw=0.5, ls=":")
    ax.set_xlabel("stress [Pa]")
    ax.set_ylabel("height $y$ [m] (lab frame; floor oscillates about 0)")
    ax.set_title(title or "cycle-averaged stress profile", fontsize=10)
    rho = profile["rho_bulk"].to_numpy()
    top = y[rho > 0.01 * rho.max()] if rho.max() > 0 else y[:0]
    if top.size:
        ax.set_ylim(
            y[0] - profile["slab_height"].iloc[0], top.max() + 2 * profile["slab_height"].iloc[0]
        )
    ax.legend(fontsize=7, loc="upper right")
    return fig


# ----------------------------------------------------------------- a campaign
def save_profile(analysis: Any, out: str | Path | None = None) -> Path:
    """profile.png of an analysed run (a :class:`vibroseg.analysis.core.Analysis`) into
    ``out`` (default: its run directory), atomically; return its path."""
    out = Path(out) if out is not None else analysis.run.path
    forces = analysis.forces.to_json()
    title = f"{analysis.run.path.name}: k = {forces.get('k')}, {forces['streaming_mean']} streaming"
    return save(profile_figure(analysis.profile, forces, title=title), out / PROFILE_FIGURE)


def rise_curves_figure(curves: Sequence[tuple[str, np.ndarray, np.ndarray]]):
    """Fig. 3: cycle-averaged intruder height [m] against time [s], one
    ``(label, t, height)`` curve each."""
    fig = _figure(figsize=(6, 4))
    ax = fig.add_subplot()
    for label, tm, ym in curves:
        ax.plot(tm, ym, label=label)
    ax.set(
        xlabel="time t [s]",
        ylabel="intruder height, cycle mean [m]",
        title="Rise of the intruder (cf. paper Fig. 3)",
    )
    ax.legend(fontsize=7)
    return fig


def rise_window_figure(
    t: np.ndarray,
    y: np.ndarray,
    tm: np.ndarray,
    ym: np.ndarray,
    rise: Mapping[str, Any],
    *,
    title: str,
):
    """Fig. 4: one run's sampled height ``y`` [m] and cycle means ``ym`` against time
    [s], with the constant-speed window and the fitted speed of ``rise`` (meta.json)."""
    fig = _figure(figsize=(6, 4))
    ax = fig.add_subplot()
    ax.plot(t, y, lw=0.5, color="0.7", label="sampled")
    ax.plot(tm, ym, color="C0", label="cycle mean")
    if rise.get("window"):
        t0, t1 = rise["window"]
        ax.axvspan(t0, t1, color="C1", alpha=0.15, label="constant-speed window")
        if rise.get("speed") is not None:
            inside = (tm >= t0) & (tm <= t1)
            tc = tm[inside].mean()
            yc = ym[inside].mean()
            ax.plot(
                [t0, t1],
                [yc + rise["speed"] * (t0 - tc), yc + rise["speed"] * (t1 - tc)],
                "C3--",
                label=f"U = {rise['speed']:.4g} m/s",
            )
    ax.set(xlabel="time t [s]", ylabel="intruder height [m]", title=title)
    ax.legend(fontsize=7)
    return fig


def alpha_figure(record: Mapping[str, Any]):
    """Fig. 6: alpha per k with error bars, our fit and the paper's Eq. 12, from an
    ``alpha_fit.json`` record."""
    table = pd.DataFrame(
        record.get("per_k") or [], columns=["k", "alpha", "alpha_lo", "alpha_hi"]
    ).astype(float)
    runs = pd.DataFrame(record.get("runs") or [], columns=["k", "alpha_run"]).astype(float)
    fig = _figure(figsize=(6, 4))
    ax = fig.add_subplot()
    if not runs.empty:
        ax.plot(runs["k"], runs["alpha_run"], ".", color="0.7", ms=4, label="single runs")
    if not table.empty:
        top = np.nanmax(np.r_[table["alpha"], 1.5]) * 1.5  # an unbounded interval: to the edge
        hi = np.minimum(table["alpha_hi"], top)
        err = np.vstack([table["alpha"] - table["alpha_lo"], hi - table["alpha"]])
        ax.errorbar(
            table["k"],
            table["alpha"],
            yerr=np.nan_to_num(err),
            fmt="o",
            capsize=3,
            label="per k: ratio of means over seeds, 95% CI",
        )
    lo = min([3.5, *table["k"].dropna()]) if not table.empty else 3.5
    hi = max([8.0, *table["k"].dropna()]) if not table.empty else 8.0
    kk = np.linspace(lo, hi, 200)
    ax.plot(kk, paper.eq12(kk, record.get("paper", {}).get("eq12")), "k--", label="paper Eq. 12")
    fit = record.get("fit")
    if fit:
        ax.plot(
            kk,
            predict_alpha(kk, fit["a"], fit["k_break"]),
            "C3-",
            label=f"our fit: a = {fit['a']:.4f}, k_break = {fit['k_break']:.2f}",
        )
    else:
        ax.text(
            0.02,
            0.02,
            f"no fit: {record.get('reason')}",
            transform=ax.transAxes,
            fontsize=6,
            wrap=True,
        )
    ax.set(
        xlabel="size ratio k = D/d",
        ylabel="reduction coefficient α",
        title="α(k) (cf. paper Fig. 6)",
    )
    ax.legend(fontsize=7)
    return fig


def speed_figure(speed: pd.DataFrame | None, table2: pd.DataFrame):
    """Rise speed [m/s] per k (``speed``: k, mean, lo, hi; None when no run rose)
    beside the paper's Table 2 (``table2``: k, v_m_per_s)."""
    fig = _figure(figsize=(6, 4))
    ax = fig.add_subplot()
    if speed is not None and not speed.empty:
        err = np.nan_to_num(np.vstack([speed["mean"] - speed["lo"], speed["hi"] - speed["mean"]]))
        ax.errorbar(
            speed["k"], speed["mean"], yerr=err, fmt="o", capsize=3, label="ours (runs that rose)"
        )
    ax.plot(table2["k"], table2["v_m_per_s"], "ks", mfc="none", label="paper Table 2")
    ax.set(xlabel="size ratio k = D/d", ylabel="rise speed U [m/s]", title="Rise speed against k")
    ax.legend(fontsize=7)
    return fig


# ----------------------------------------------------------------- the studies
#: Markers of the engines in :func:`engines_figure`, in the order given.
ENGINE_MARKERS = ("o", "s", "^", "D")


def engines_figure(summary: pd.DataFrame, quantities: Mapping[str, str], engines: Sequence[str]):
    """compare-engines: one panel per quantity, mean ± 95 % interval against k for each
    of ``engines`` (``summary``: quantity, k, <engine>_mean, <engine>_ci95), side by
    side 0.1 apart in k."""
    fig = _figure(figsize=(4 * len(quantities), 3.4))
    axes = fig.subplots(1, len(quantities), squeeze=False)[0]
    shifts = [0.1 * (i - (len(engines) - 1) / 2) for i in range(len(engines))]
    for ax, q in zip(axes, quantities, strict=True):
        sub = summary[summary["quantity"] == q]
        for i, (e, dx) in enumerate(zip(engines, shifts, strict=True)):
            ax.errorbar(
                sub["k"] + dx,
                sub[f"{e}_mean"],
                yerr=sub[f"{e}_ci95"].fillna(0.0),
                fmt=ENGINE_MARKERS[i % len(ENGINE_MARKERS)],
                capsize=3,
                label=e,
            )
        ax.set_xlabel("k = D/d")
        ax.set_title(quantities[q], fontsize=8)
    axes[0].legend()
    fig.tight_layout()
    return fig


def tradeoff_figure(
    table: Sequence[Mapping[str, Any]],
    ks: Sequence[float],
    metrics: Sequence[str],
    tolerance: float,
    cost: str = "cost_per_sim_s",
):
    """Relative error (with its CI, asymmetric where the rows give ``rel_lo``,
    ``rel_hi``) against ``cost`` (``cost_per_sim_s`` or ``cost_s``, the CPU seconds of
    the estimate), one panel per (k, metric), one point per setting (a cross when some
    of its runs failed); Pareto-front points ringed and joined; the tolerance shaded."""
    panels = [
        (k, m)
        for k in ks
        for m in metrics
        if any(r["k"] == k and r["metric"] == m and r["n"] > 0 for r in table)
    ]
    if not panels:
        panels = [(ks[0], metrics[0])]
    ncols = min(2, len(panels))
    nrows = -(-len(panels) // ncols)
    fig = _figure(figsize=(7 * ncols, 4.6 * nrows))
    axes = fig.subplots(nrows, ncols, squeeze=False)
    for ax in axes.flat[len(panels) :]:
        ax.set_visible(False)
    for ax, (k, metric) in zip(axes.flat, panels, strict=False):
        sel = [r for r in table if r["k"] == k and r["metric"] == metric and r["n"] > 0]
        ax.axhspan(-tolerance, tolerance, color="0.9", label=f"±{tolerance:.0%}")
        ax.axhline(0, color="0.5", lw=0.8)
        for r in sel:
            err = r["rel_error_ci"] if np.isfinite(r["rel_error_ci"]) else 0.0
            lo, hi = r.get("rel_lo", math.nan), r.get("rel_hi", math.nan)
            if np.isfinite(lo) and np.isfinite(hi):
                err = [[r["rel_error"] - lo], [hi - r["rel_error"]]]
            fmt = "x" if r["n_failed"] else "o"  # x: some runs of the setting failed
            ax.errorbar(r[cost], r["rel_error"], yerr=err, fmt=fmt, ms=4, capsize=2)
            ax.annotate(
                r["setting"],
                (r[cost], r["rel_error"]),
                fontsize=6,
                xytext=(3, 3),
                textcoords="offset points",
            )
        front = sorted((r for r in sel if r["pareto"]), key=lambda r: r[cost])
        if front:
            ax.plot(
                [r[cost] for r in front],
                [r["rel_error"] for r in front],
                "o--",
                mfc="none",
                mec="k",
                ms=9,
                color="k",
                lw=0.8,
                label="Pareto front",
            )
        ax.set_xscale("log")
        ax.set_xlabel(
            "cost: CPU s of the estimate (all its seeds)"
            if cost == "cost_s"
            else "cost: s per simulated s of one run x seeds used"
        )
        ax.set_ylabel(f"relative error of {metric} vs reference (95% CI)")
        ax.set_title(f"k = {k:g}, {metric}", fontsize=9)
        ax.legend(fontsize=7)
    fig.tight_layout()
    return fig


def stability_map_figure(
    cells: Sequence[Any],
    colours: Mapping[str, str],
    *,
    dark: Sequence[str],
    tolerance: float,
):
    """One panel per bed: dt/t_c (x) against stiffness scale (y), coloured by
    verdict (``colours``; white labels on the ``dark`` verdicts). ``cells`` are
    :class:`vibroseg.studies.stability_map.Cell`; ``tolerance`` is the restitution
    tolerance named in the title."""
    from matplotlib.patches import Rectangle

    beds = list(dict.fromkeys(c.bed for c in cells))
    fig = _figure(figsize=(9, 3.2 * len(beds)))
    axes = fig.subplots(len(beds), 1, squeeze=False)
    for ax, bed in zip(axes[:, 0], beds, strict=True):
        mine = [c for c in cells if c.bed == bed]
        ratios = sorted({c.dt_over_tc for c in mine})
        scales = sorted({c.stiffness_scale for c in mine})
        for c in mine:
            i, j = ratios.index(c.dt_over_tc), scales.index(c.stiffness_scale)
            ax.add_patch(
                Rectangle((i - 0.45, j - 0.45), 0.9, 0.9, color=colours.get(c.verdict, "grey"))
            )
            label = (
                c.reason.replace("_", "\n")
                if c.verdict == "caught"
                else ("MISS" if c.detector_miss else f"{c.e_small_small:.2f}")
            )
            ax.text(
                i,
                j,
                label,
                ha="center",
                va="center",
                fontsize=6,
                color="white" if c.verdict in dark else "black",
            )
        refuse = 1.0 / mine[0].min_steps_per_contact
        for x, text in (
            (refuse, f"run refuses (< {mine[0].min_steps_per_contact:g} steps/contact)"),
            (2 / math.pi, "Verlet 2t_c/pi"),
        ):
            pos = np.interp(x, ratios, range(len(ratios)))
            ax.axvline(pos, color="k", ls="--", lw=0.8)
            ax.text(pos, len(scales) - 0.4, text, fontsize=7, rotation=0, ha="left")
        ax.set_xticks(range(len(ratios)), [f"{r:.3g}" for r in ratios], fontsize=7)
        ax.set_yticks(range(len(scales)), [f"{s:g}" for s in scales])
        ax.set_xlim(-0.5, len(ratios) - 0.5)
        ax.set_ylim(-0.5, len(scales) + 0.1)
        ax.set_xlabel("time step / shortest contact duration t_c")
        ax.set_ylabel("contact.stiffness_scale")
        ax.set_title(
            f"bed {bed}: green sane (label: small-small e), yellow inaccurate "
            f"(|e - e0| > {tolerance:.0%}), red caught, black MISS",
            fontsize=8,
        )
    fig.tight_layout()
    return fig


# The segregation map (vibroseg.campaign.maps): a heat map over two campaign axes, each
# cell's mean, interval and seed counts written in it.
def _map_label(v: Any) -> str:
    return format(v, "g") if isinstance(v, int | float) and not isinstance(v, bool) else str(v)


def _map_fmt(v: float) -> str:
    return "–" if not math.isfinite(v) else f"{v:.3g}"


def map_figure(
    table: pd.DataFrame, *, x_label: str, y_label: str, z_label: str, confidence: float = 0.95
):
    """Heat map of ``table`` (columns of :data:`vibroseg.campaign.maps.MAP_COLUMNS`): cells
    on a grid of the distinct x and y values, coloured by ``mean``; each cell says
    mean, [lo, hi] and ``rose/complete``; a thick black line separates cells whose
    rise fraction lies on either side of 1/2 (the rise boundary)."""
    xs = sorted(set(table["x"]))
    ys = sorted(set(table["y"]))
    grid = np.full((len(ys), len(xs)), np.nan)
    rises = np.full((len(ys), len(xs)), np.nan)
    fig = _figure(figsize=(1.3 * len(xs) + 2.5, 1.0 * len(ys) + 2.0), layout="constrained")
    ax = fig.add_subplot()
    for r in table.itertuples():
        i, j = ys.index(r.y), xs.index(r.x)
        grid[i, j] = r.mean
        rises[i, j] = r.rise_fraction
    mesh = ax.pcolormesh(
        np.arange(len(xs) + 1) - 0.5,
        np.arange(len(ys) + 1) - 0.5,
        np.ma.masked_invalid(grid),
        cmap="viridis",
        shading="flat",
    )
    fig.colorbar(mesh, ax=ax, label=z_label)
    for r in table.itertuples():
        i, j = ys.index(r.y), xs.index(r.x)
        text = f"{_map_fmt(r.mean)}\n[{_map_fmt(r.lo)}, {_map_fmt(r.hi)}]\nrose {r.n_rose}/{r.n_complete}"
        ax.text(
            j,
            i,
            text,
            ha="center",
            va="center",
            fontsize=7,
            color="white",
            bbox={"facecolor": "black", "alpha": 0.35, "pad": 1, "linewidth": 0},
        )
    up = rises >= 0.5
    known = np.isfinite(rises)
    for i in range(len(ys)):
        for j in range(len(xs)):
            if j + 1 < len(xs) and known[i, j] and known[i, j + 1] and up[i, j] != up[i, j + 1]:
                ax.plot([j + 0.5, j + 0.5], [i - 0.5, i + 0.5], color="black", lw=3)
            if i + 1 < len(ys) and known[i, j] and known[i + 1, j] and up[i, j] != up[i + 1, j]:
                ax.plot([j - 0.5, j + 0.5], [i + 0.5, i + 0.5], color="black", lw=3)
    ax.set_xticks(range(len(xs)), [_map_label(v) for v in xs])
    ax.set_yticks(range(len(ys)), [_map_label(v) for v in ys])
    ax.set_xlabel(x_label)
    ax.set_ylabel(y_label)
    ax.set_title(
        f"mean over seeds, [{confidence:.0%} t interval], seeds rose/complete;\n"
        "black line: rise boundary (half the seeds rose on one side)",
        fontsize=8,
    )
    return fig
