"""Does the engine's time-averaged slab stress pay? (issue 10, section 3, first bullet)

    python scripts/engine_average.py RUNS_ROOT

Reads the three sweeps of the study, RUNS_ROOT/k6avg_e10, k6avg_e50 and k6avg_e0, each
made by ``vibroseg sweep --campaign docs/results/precision-k6/k6avg_eN.toml --out
RUNS_ROOT/k6avg_eN`` (the command in each campaign file's header):
``k6avg_e10`` and ``k6avg_e50`` (8 seeds each, the engine's slab average every 10 and 50
steps) and ``k6avg_e0`` (2 seeds, averaging off: the cost baseline), all k = 6, preset
fast, 10 s, 16 snapshots per cycle, made by the campaign files beside this script. The
engine's average does not change the trajectory (checked here, sample by sample), so the
16-snapshot estimators of the same runs are today's estimators on the same beds.

The engine gives each contact's f (x) b half to each of its discs' slabs (LAMMPS'
per-atom virial), the snapshot analysis shares it along the branch segment. To tell the
averaging from that convention, the snapshots of the force window are also binned the
engine's way ("snapshots 16/cycle, atom-centred"), and a hybrid keeps the engine's
average with the snapshots' correction of the convention, per cycle:
engine + (segment - atom-centred), both of the same snapshots.

For each dp/dy estimator (snapshot P gradient, snapshot control variates = today's
default, snapshot atom-centred P gradient, engine P gradient, engine + sum-rule control
variate, hybrid) it writes, from each run's samples, forces.json (the sweep's analysis)
and meta.json:

- ``engine_average.csv``: n, mean, variance between seeds, mean within-run se^2, the
  chi2 ratio sum (x - mean)^2 / se^2 / (n - 1), the CPU seconds per run (cpu_time_s) and
  both variances x CPU, with the efficiency against today's default (higher is better),
  for dp/dy and for alpha (lambda = -0.346, ratio of means over seeds, delta method from
  the net force F_p - |F_d| as in the precision study's run_study.py at commit 45a5f41);
- ``engine_average.json``: the same, the costs, the trajectory check, the commit;
- ``engine_average.md``: the short report.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import subprocess
from pathlib import Path

import numpy as np
import pandas as pd

from vibroseg.analysis import averaged as av
from vibroseg.analysis import balance as bz
from vibroseg.analysis import forces as fz
from vibroseg.analysis.forces import buoyancy_and_alpha
from vibroseg.analysis.profile import cycle_blocks, per_cycle_means
from vibroseg.analysis.slabs import SlabGrid
from vibroseg.analysis.steady import Window, cycle_of_samples
from vibroseg.analysis.stress import _tensor, contact_sample_index, slab_sums
from vibroseg.rundir import RunDir
from vibroseg.stats import long_run_se

OUT = Path(__file__).resolve().parents[1] / "docs" / "results" / "precision-k6"
LAMBDA = -0.346
EVERY = (10, 50)
#: estimator label -> how to read (value, err) from forces.json
SNAPSHOT = {
    "snapshots 16/cycle: P gradient": ("dpdy_pressure", "dpdy_pressure_err"),
    "snapshots 16/cycle: + control variates (today's default)": (
        "dpdy_control_variate",
        "dpdy_control_variate_err",
    ),
}
ENGINE = {"P gradient": "plain", "+ sum-rule control variate": "control_variate"}
DEFAULT = "snapshots 16/cycle: + control variates (today's default)"


def label_of(d: pd.DataFrame, key: str) -> str:
    """The estimator label of ``d`` whose slug is ``key``."""
    return next(lab for lab in d.estimator.unique() if slug(lab) == key)


def slug(label: str) -> str:
    """A short key of an estimator label (for docs' src markers): snap_plain, snap_cv,
    snap_sr (sum-rule variate only), snap_atom_plain, e10_plain, e10_sr, e10_hybrid_plain,
    e10_hybrid_sr, ..."""
    if label.startswith("snapshots"):
        head = "snap_atom" if "atom-centred" in label else "snap"
        head = "snap8" if "8/cycle" in label else head
    else:
        head = "e" + label.split()[2].rstrip(":")
    kind = "plain" if label.endswith("P gradient") else "sr" if "sum-rule" in label else "cv"
    return f"{head}_hybrid_{kind}" if "convention correction" in label else f"{head}_{kind}"


def runs(root: Path, every: int) -> list[RunDir]:
    folder = root / f"k6avg_e{every}" / "runs"
    # complete runs only (a sweep may still be running)
    found = [
        RunDir(p)
        for p in sorted(folder.iterdir())
        if p.is_dir() and RunDir(p, require_complete=False).is_complete
    ]
    found = [r for r in found if r.has_forces]
    return sorted(found, key=lambda r: r.scene.numerics.seed)


def net_force(f: dict, dpdy: float | None, err: float | None) -> tuple[float, float]:
    """F_p - |F_d| and its error with ``dpdy`` in Eq. 6 and lambda = LAMBDA."""
    if dpdy is None:
        return math.nan, math.nan
    out = buoyancy_and_alpha(
        D=f["D"],
        d=f["d"],
        rho_small=f["rho_small"],
        m_large=f["intruder_mass"],
        g=f["g"],
        U=f["U"],
        U_err=f["U_err"],
        rise_status=f["rise_status"],
        steady=f["force_window"] is not None,
        dpdy=dpdy,
        dpdy_err=err,
        nu_max=f["nu_max"],
        nu_max_err=f["nu_max_err"],
        lam=LAMBDA,
        exponent=f["cd_froude_exponent"],
        L=f["L"],
        froude_range=tuple(f["froude_range"]),
    )
    nf, ne = out["net_force"], out["net_force_err"]
    return (math.nan, math.nan) if nf is None else (nf, ne if ne is not None else math.nan)


def window_samples(s: dict, keep: np.ndarray) -> dict:
    """The samples ``keep`` (a contiguous boolean range) with their contacts."""
    idx = np.flatnonzero(keep)
    i0, i1 = int(idx[0]), int(idx[-1]) + 1
    c0, c1 = int(s["c_ptr"][i0]), int(s["c_ptr"][i1])
    out = {k: s[k] for k in ("radius", "mass", "kind")}
    for k in ("t", "step", "floor_y", "x", "v", "engine_stress"):
        out[k] = s[k][i0:i1]
    for k in ("c_i", "c_j", "c_f", "c_b"):
        out[k] = s[k][c0:c1]
    out["c_ptr"] = s["c_ptr"][i0 : i1 + 1] - c0
    return out


def thin(s: dict, keep: np.ndarray) -> dict:
    """The samples ``keep`` (any boolean mask) with their contacts, as samples.npz keys."""
    counts = np.diff(s["c_ptr"])
    rows = np.repeat(keep, counts)
    out = {k: s[k][keep] for k in ("t", "step", "floor_y", "x", "v", "engine_stress")}
    out.update({k: s[k][rows] for k in ("c_i", "c_j", "c_f", "c_b")})
    out["c_ptr"] = np.concatenate([[0], np.cumsum(counts[keep])])
    return out


def atom_centred(sub: dict, grid: SlabGrid) -> np.ndarray:
    """(S, B, 3) collisional sums with each pair contact's f (x) b half in the slab of each
    of its discs and a wall contact's in its disc's slab (LAMMPS' per-atom convention)."""
    S, B = sub["t"].size, grid.n
    si = contact_sample_index(sub["c_ptr"])
    ci, cj, f, b = sub["c_i"], sub["c_j"], sub["c_f"], sub["c_b"]
    fb = _tensor(f[:, 0], f[:, 1], b[:, 0], b[:, 1])
    k = grid.index(sub["x"][..., 1])
    pair = cj >= 0
    out = np.zeros((S * B, 3))
    parts = ((si * B + k[si, ci], np.where(pair, 0.5, 1.0)),)
    parts += ((si[pair] * B + k[si[pair], cj[pair]], np.full(int(pair.sum()), 0.5)),)
    rows = (slice(None), pair)
    for (flat, w), r in zip(parts, rows, strict=True):
        for c in range(3):
            out[:, c] += np.bincount(flat, weights=w * fb[r, c], minlength=S * B)
    return out.reshape(S, B, 3)


def series(run: RunDir) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Per-cycle dp/dy series over the force window: (cycles, slopes) of the snapshot P
    gradient (segment, atom-centred) and of the engine's (plain)."""
    sc, s, f = run.scene, run.samples, run.forces.to_json()
    fw = f["force_window"]
    win = Window(fw["first"], fw["last"], fw["t_start"], fw["t_end"], fw["source"])
    cyc = cycle_of_samples(s["t"], sc.period, sc.numerics.samples_per_cycle)
    keep = np.isin(cyc, win.cycles())
    sub = window_samples(s, keep)
    top = float((s["x"][..., 1] + s["radius"][None, :]).max())
    grid = SlabGrid.covering(-sc.vibration.amplitude, top, sc.particles.d_small, sc.geometry.width)
    sums = slab_sums(sub, grid)
    y, w = f["intruder_height"], f["D"] / 2 + f["d"]
    band = fz.band_mask(grid, y, w)
    out = {}
    bal = bz.balance_series(sub, grid, f["g"], sc.damping.cundall)
    for name, ss in (
        ("segment", sums),
        ("atom", dataclasses.replace(sums, collisional=atom_centred(sub, grid))),
    ):
        bl = cycle_blocks(ss, cyc[keep], win.cycles(), grid, g=f["g"])
        p = fz.band_slopes(bl.values["P"], grid, band)
        out[name] = (bl.cycles, p)
        # the sum-rule variate alone, as the engine has it (the band lies above y = A here)
        d_above = per_cycle_means(bal.damping_above, cyc[keep], bl.cycles)
        hyd_d = bl.values["hydrostatic"] - d_above / grid.width
        cv = fz.band_slopes(bl.values["sigma"][..., 1] - hyd_d, grid, band)
        out[f"{name}_cv"] = (bl.cycles, bz.control_variate_fit(p, cv[:, None])[1])
    # every other sample: the 8 snapshots per cycle of the campaigns before 16
    half = np.zeros(s["t"].size, bool)
    half[::2] = True
    cyc8 = cycle_of_samples(s["t"][half], sc.period, sc.numerics.samples_per_cycle // 2)
    keep8 = np.isin(cyc8, win.cycles())
    sub8 = window_samples({**s, **thin(s, half)}, keep8)
    bl = cycle_blocks(slab_sums(sub8, grid), cyc8[keep8], win.cycles(), grid, g=f["g"])
    out["segment8"] = (bl.cycles, fz.band_slopes(bl.values["P"], grid, band))
    bc = av.block_cycles(s, sc.numerics.timestep, sc.period)
    sel = np.isin(bc, win.cycles())
    prof = av.window_profile(s, sel, sc.geometry.width, f["g"])
    edges = s[av.AVERAGE_KEY + "_edges"]
    egrid = SlabGrid(y0=edges[0], h=edges[1] - edges[0], n=edges.size - 1, width=grid.width)
    eband = fz.band_mask(egrid, y, w)
    p = fz.band_slopes(prof["P"], egrid, eband)
    out["engine"] = (bc[sel], p)
    cv = fz.band_slopes(prof["sigma_yy"] - prof["hydrostatic_damped"], egrid, eband)
    _beta, resid = bz.control_variate_fit(p, cv[:, None])
    out["engine_cv"] = (bc[sel], resid)
    return out


def hybrid(ser: dict, eng: str, seg: str, atom: str) -> np.ndarray:
    """The engine's series plus the snapshots' (segment - atom-centred), cycle by cycle."""
    c, ie, isg = np.intersect1d(ser[eng][0], ser[seg][0], return_indices=True)
    _, _, ia = np.intersect1d(c, ser[atom][0], return_indices=True)
    return ser[eng][1][ie] + ser[seg][1][isg] - ser[atom][1][ia]


def estimate(x: np.ndarray) -> tuple[float, float]:
    mean, se, _tau = long_run_se(x)
    return float(mean), float(se)


def per_run_rows(root: Path) -> pd.DataFrame:
    rows = []
    for every in EVERY:
        for run in runs(root, every):
            f, meta = run.forces.to_json(), run.meta
            base = {
                "every": every,
                "seed": run.scene.numerics.seed,
                "run_id": meta["run_id"],
                "cpu_time_s": meta["cpu_time_s"],
                "mg": f["intruder_mass"] * f["g"],
                "status": f["status"],
            }
            ests = {lab: (f[v], f[e]) for lab, (v, e) in SNAPSHOT.items()}
            eng = f["engine_average"] or {}
            # the sum-rule variate's window mean: 0 when sigma_yy obeys the plane balance
            mb = (f["momentum_balance"] or {}).get("cv_sum_rule") or {}
            ev = eng.get("cv_sum_rule") or {}
            base.update(
                cv_sum_snap=mb.get("value"),
                cv_sum_snap_err=mb.get("err"),
                cv_sum_engine=ev.get("value"),
                cv_sum_engine_err=ev.get("err"),
            )
            for lab, key in ENGINE.items():
                e = eng.get(key) or {}
                ests[f"engine every {every}: {lab}"] = (e.get("value"), e.get("err"))
            ser = series(run)

            ests["snapshots 16/cycle, atom-centred: P gradient"] = estimate(ser["atom"][1])
            ests["snapshots 8/cycle (every other sample): P gradient"] = estimate(
                ser["segment8"][1]
            )
            # engine average with the snapshots' correction of the convention, cycle by cycle
            both, ie, isg = np.intersect1d(ser["engine"][0], ser["segment"][0], return_indices=True)
            _, _, ia = np.intersect1d(both, ser["atom"][0], return_indices=True)
            # how much of the engine's per-cycle gradient 16 snapshots already see
            base["corr_engine_atom"] = float(
                np.corrcoef(ser["engine"][1][ie], ser["atom"][1][ia])[0, 1]
            )
            ests[f"engine every {every} + snapshot convention correction: P gradient"] = estimate(
                hybrid(ser, "engine", "segment", "atom")
            )
            ests[
                f"engine every {every} + snapshot convention correction: + sum-rule control variate"
            ] = estimate(hybrid(ser, "engine_cv", "segment_cv", "atom_cv"))
            ests["snapshots 16/cycle: + sum-rule control variate"] = estimate(ser["segment_cv"][1])
            ests["snapshots 16/cycle, atom-centred: + sum-rule control variate"] = estimate(
                ser["atom_cv"][1]
            )
            for lab, (v, e) in ests.items():
                nf, ne = net_force(f, v, e)
                rows.append(
                    {**base, "estimator": lab, "dpdy": v, "dpdy_err": e, "net": nf, "net_err": ne}
                )
    return pd.DataFrame(rows)


def precision(x: np.ndarray, se: np.ndarray, cost: float, *, mg: float | None = None) -> dict:
    """Variances between seeds and within runs (of alpha = mg / mean(x) when ``mg``)."""
    ok = np.isfinite(x) & np.isfinite(se)
    x, se = x[ok], se[ok]
    n = int(ok.sum())
    vb, vw = float(np.var(x, ddof=1)), float(np.mean(se**2))
    chi2 = float(np.sum((x - x.mean()) ** 2 / se**2) / (n - 1))
    mean = float(x.mean())
    if mg is not None:
        a = mg / mean
        vb, vw, mean = vb * (a / mean) ** 2, vw * (a / mean) ** 2, a
    return {
        "n": n,
        "mean": mean,
        "var_between": vb,
        "var_within": vw,
        "chi2_ratio": chi2,
        "cost_cpu_s": cost,
        "var_between_x_cpu": vb * cost,
        "var_within_x_cpu": vw * cost,
    }


def trajectories_identical(root: Path) -> dict:
    """Seeds of the averaging-off sweep against the same seeds with averaging on."""
    off = {r.scene.numerics.seed: r for r in runs(root, 0)}
    out = {}
    for every in EVERY:
        for r in runs(root, every):
            o = off.get(r.scene.numerics.seed)
            if o is not None:
                same = all(np.array_equal(o.samples[k], r.samples[k]) for k in ("x", "v", "c_f"))
                out[f"e{every}_s{r.scene.numerics.seed}"] = bool(same)
    return out


def main(root: str) -> None:
    rootp = Path(root)
    global EVERY
    EVERY = tuple(e for e in EVERY if (rootp / f"k6avg_e{e}" / "runs").is_dir())
    df = per_run_rows(rootp)
    cost = {0: float(np.mean([r.meta["cpu_time_s"] for r in runs(rootp, 0)]))}
    for every in EVERY:
        cost[every] = float(df[df.every == every].groupby("seed").cpu_time_s.first().mean())
    # paired overhead: the same seed with and without the average
    off = {r.scene.numerics.seed: r.meta["cpu_time_s"] for r in runs(rootp, 0)}
    overhead = {
        every: [
            float(c / off[s] - 1)
            for s, c in df[df.every == every].groupby("seed").cpu_time_s.first().items()
            if s in off
        ]
        for every in EVERY
    }
    table = []
    ref_runs = df[(df.every == EVERY[0]) & (df.estimator == DEFAULT)].set_index("seed")
    for every in EVERY:
        d = df[df.every == every]
        for lab in d.estimator.unique():
            e = d[d.estimator == lab].set_index("seed")
            snap = lab.startswith("snapshots")
            if snap and every != EVERY[0]:
                continue  # the same trajectories as the first sweep's: the same values
            c = cost[0] if snap else cost[every]
            name = f"{lab} (runs of every {every})" if snap else lab
            mg = float(e.mg.iloc[0])
            for quantity, col, kw in (
                ("dp/dy [Pa/m]", "dpdy", {}),
                (f"alpha (lambda {LAMBDA}), ratio of means", "net", {"mg": mg}),
            ):
                x, se = e[col].astype(float), e[f"{col}_err"].astype(float)
                row = precision(x.to_numpy(), se.to_numpy(), c, **kw)
                # the default on the same seeds (the same beds): the efficiency is paired
                seeds = x.index[np.isfinite(x) & np.isfinite(se)]
                ref = precision(
                    ref_runs.loc[seeds, col].to_numpy(float),
                    ref_runs.loc[seeds, f"{col}_err"].to_numpy(float),
                    cost[0],
                    **kw,
                )
                table.append(
                    {
                        "quantity": quantity,
                        "estimator": name,
                        "slug": slug(lab),
                        **row,
                        "efficiency_between_vs_default": ref["var_between_x_cpu"]
                        / row["var_between_x_cpu"],
                        "efficiency_within_vs_default": ref["var_within_x_cpu"]
                        / row["var_within_x_cpu"],
                    }
                )
    tab = pd.DataFrame(table)
    # how well n seeds know the efficiency between seeds: a bootstrap over the seeds,
    # resampling the same seeds for the estimator and the default (they share the beds)
    rng = np.random.default_rng(1)
    for i, r in tab.iterrows():
        every = EVERY[0] if r.slug.startswith("snap") else int(r.slug.split("_")[0][1:])
        d = df[df.every == every]
        col = "dpdy" if r.quantity.startswith("dp/dy") else "net"
        x = d[d.estimator == label_of(d, r.slug)].set_index("seed")[col]
        ref = df[(df.every == EVERY[0]) & (df.estimator == DEFAULT)].set_index("seed")[col]
        seeds = np.intersect1d(x.dropna().index, ref.dropna().index)
        xs, rs = x.loc[seeds].to_numpy(float), ref.loc[seeds].to_numpy(float)
        idx = rng.integers(0, seeds.size, size=(4000, seeds.size))
        vx, vr = xs[idx].var(axis=1, ddof=1), rs[idx].var(axis=1, ddof=1)
        if col == "net":  # alpha = mg / mean(net): the delta-method scale of each
            vx, vr = vx / xs[idx].mean(axis=1) ** 4, vr / rs[idx].mean(axis=1) ** 4
        c_ref = cost[0]
        with np.errstate(invalid="ignore", divide="ignore"):  # a resample of one seed
            eff = (vr * c_ref) / (vx * r.cost_cpu_s)
        eff = eff[np.isfinite(eff)]
        tab.loc[i, "eff_between_lo"], tab.loc[i, "eff_between_hi"] = np.percentile(eff, [2.5, 97.5])
    tab.to_csv(OUT / "engine_average.csv", index=False, float_format="%.4g")
    # paired differences of the engine's dp/dy from the snapshot P gradient (bias check)
    paired = {}
    for every in EVERY:
        d = df[df.every == every].pivot(index="seed", columns="estimator", values="dpdy")
        diff = d[f"engine every {every}: P gradient"] - d["snapshots 16/cycle: P gradient"]
        paired[f"e{every}"] = {
            "mean": float(diff.mean()),
            "se": float(diff.std(ddof=1) / math.sqrt(diff.size)),
            "relative": float(diff.mean() / d["snapshots 16/cycle: P gradient"].mean()),
        }
    headline = {"cost_overhead": {}, "corr_engine_atom": {}, "paired": {}, "sum_rule_variate": {}}
    first = df[df.every == EVERY[0]].groupby("seed").first()
    for name in ("snap", "engine"):
        v, e = first[f"cv_sum_{name}"].astype(float), first[f"cv_sum_{name}_err"].astype(float)
        headline["sum_rule_variate"][name] = {
            "mean": float(v.mean()),
            "se": float(np.sqrt((e**2).sum()) / v.size),
            "chi2_vs_zero": float(((v / e) ** 2).mean()),
        }
    for every in EVERY:
        c = df[df.every == every].groupby("seed").corr_engine_atom.first()
        headline["corr_engine_atom"][f"e{every}"] = {"mean": float(c.mean()), "min": float(c.min())}
        d = df[df.every == every].pivot(index="seed", columns="estimator", values="dpdy")
        seg, sr = "snapshots 16/cycle: P gradient", "snapshots 16/cycle: + sum-rule control variate"
        for name, col, ref in (
            (f"e{every}_minus_snap", f"engine every {every}: P gradient", seg),
            ("atom_minus_snap", "snapshots 16/cycle, atom-centred: P gradient", seg),
            ("snap8_minus_snap", "snapshots 8/cycle (every other sample): P gradient", seg),
            (f"e{every}_sr_minus_snap_sr", f"engine every {every}: + sum-rule control variate", sr),
            (
                "atom_sr_minus_snap_sr",
                "snapshots 16/cycle, atom-centred: + sum-rule control variate",
                sr,
            ),
        ):
            if not name.startswith("e") and every != EVERY[0]:
                continue  # snapshot-only pairs: from the first sweep's seeds
            diff = d[col] - d[ref]
            headline["paired"][name] = {
                "mean": float(diff.mean()),
                "se": float(diff.std(ddof=1) / math.sqrt(diff.size)),
                "relative": float(diff.mean() / d[ref].mean()),
            }
    for every in EVERY:
        headline["cost_overhead"][f"e{every}"] = cost[every] / cost[0] - 1
    short = {"dp/dy [Pa/m]": "dpdy", f"alpha (lambda {LAMBDA}), ratio of means": "alpha"}
    for r in tab.itertuples():
        headline.setdefault(short[r.quantity], {})[r.slug] = {
            "sd_between": math.sqrt(r.var_between),
            "se_within": math.sqrt(r.var_within),
            "chi2_ratio": r.chi2_ratio,
            "eff_between": r.efficiency_between_vs_default,
            "eff_within": r.efficiency_within_vs_default,
            "eff_between_lo": r.eff_between_lo,
            "eff_between_hi": r.eff_between_hi,
            "mean": r.mean,
            "n": r.n,
        }
    commit = subprocess.run(
        ["git", "-C", str(OUT), "rev-parse", "HEAD"], capture_output=True, text=True
    ).stdout.strip()
    study = {
        "root": str(rootp),
        "runs_commit": (rootp / "COMMIT").read_text().strip()
        if (rootp / "COMMIT").exists()
        else None,
        "script_commit": commit,
        "lambda": LAMBDA,
        "cost_cpu_s": {f"e{k}": v for k, v in cost.items()},
        "overhead_paired": {f"e{k}": v for k, v in overhead.items()},
        "trajectories_identical": trajectories_identical(rootp),
        "paired_engine_minus_snapshot_dpdy": paired,
        "headline": headline,
        "precision": tab.to_dict(orient="records"),
        "per_run": df.to_dict(orient="records"),
    }
    (OUT / "engine_average.json").write_text(json.dumps(study, indent=1) + "\n")
    (OUT / "engine_average.md").write_text(report(study, tab) + "\n")


def report(study: dict, tab: pd.DataFrame) -> str:
    lines = [
        "# The engine-averaged slab stress at k = 6 (fast, 10 s, 16 snapshots per cycle)",
        "",
        "Regenerate: `python scripts/engine_average.py RUNS_ROOT` (do not edit). Runs made "
        "at commit "
        f"{study['runs_commit']}; costs are `cpu_time_s` (the engine thread's CPU seconds).",
        "",
        "Cost per run [CPU s]: "
        + ", ".join(f"{k}: {v:.1f}" for k, v in study["cost_cpu_s"].items())
        + " (e0: averaging off, the snapshot estimators' cost).",
        "",
        "| quantity | estimator | n | mean | var between | mean se^2 | chi2 | CPU s "
        "| eff. between (95 % bootstrap) | eff. within |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in tab.itertuples():
        lines.append(
            f"| {r.quantity} | {r.estimator} | {r.n} | {r.mean:.4g} | {r.var_between:.3g} | "
            f"{r.var_within:.3g} | {r.chi2_ratio:.2f} | {r.cost_cpu_s:.1f} | "
            f"{r.efficiency_between_vs_default:.2f} ({r.eff_between_lo:.2f}-{r.eff_between_hi:.2f}) | "
            f"{r.efficiency_within_vs_default:.2f} |"
        )
    lines += [
        "",
        "Efficiency: (variance x CPU s) of today's default (snapshot control variates) over "
        "the estimator's; above 1 pays. Trajectories with the average on equal those with it "
        f"off: {all(study['trajectories_identical'].values()) if study['trajectories_identical'] else 'not checked'} "
        f"({len(study['trajectories_identical'])} seed pairs).",
    ]
    return "\n".join(lines)


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs_root", help="the folder holding k6avg_e0, k6avg_e10, k6avg_e50")
    main(ap.parse_args().runs_root)
