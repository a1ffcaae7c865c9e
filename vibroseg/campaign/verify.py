"""verify: the held-out size ratios run and compared with our fit (``alpha_fit.json``)
and the paper's Table 2 (embedded in :mod:`vibroseg.paper`); writes verify.csv and verify.md."""

from __future__ import annotations

import io
import math
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from vibroseg import paper
from vibroseg.campaign.directory import Campaign
from vibroseg.campaign.executor import sweep
from vibroseg.campaign.fit import complete_runs, fit_record, net_force, run_forces
from vibroseg.campaign.spec import ROLE_VERIFY
from vibroseg.fitting import alpha_per_k, predict_alpha
from vibroseg.records import FitStatus
from vibroseg.stats import per_k_mean

VERIFY_CSV, VERIFY_MD = Campaign.VERIFY_CSV, Campaign.VERIFY_MD

VERIFY_COLUMNS = (
    "k",
    "n_runs",
    "n_defined",
    "v",
    "alpha_p",
    "alpha_r",
    "alpha_r_lo",
    "alpha_r_hi",
    "s_alpha",
    "alpha_eq12",
    "paper_v_m_per_s",
    "paper_alpha_p",
    "paper_alpha_r",
    "paper_s_alpha",
)


def verify_campaign(
    directory: str | Path | Campaign,
    ks: tuple[float, ...] | None = None,
    *,
    analyze: Any = None,
    progress: bool = True,
    workers: int | None = None,
) -> dict[str, Any]:
    """Run the held-out ``ks`` (default the campaign's verify_k, else Table 2's k)
    with the campaign's scene and seeds if missing, and compare them with our fit
    (``alpha_fit.json``) and the paper's Table 2. Writes verify.csv and verify.md.

    Returns ``{"table", "status", "reason", "sweep"}``; ``status`` is
    ``no_fit`` when alpha_fit.json has no fit (the alpha_p column is then empty).
    A campaign with axes besides k is verified per group of axis values against the
    group's fit (:func:`verify_groups`); ``directory`` may be a group's handle.
    """
    camp = directory if isinstance(directory, Campaign) else Campaign(directory)
    if camp.axes and not camp.where:
        return verify_groups(camp, ks, analyze=analyze, progress=progress, workers=workers)
    spec, scene = camp.spec, camp.scene
    table2 = paper.table2()
    ks = tuple(ks or spec.verify_k or tuple(table2["k"]))
    spec = replace(spec, verify_k=ks, workers=workers) if workers else replace(spec, verify_k=ks)
    result = sweep(
        camp.path, spec, scene, ks=ks, role=ROLE_VERIFY, analyze=analyze, progress=progress
    )
    return {**verify_table(camp, ks), "sweep": result}


def verify_table(camp: Campaign, ks: tuple[float, ...]) -> dict[str, Any]:
    """The comparison of :func:`verify_campaign` from the complete held-out runs already
    in ``camp`` (nothing is run): writes verify.csv and verify.md and returns
    ``{"table", "status", "reason"}``."""
    table2 = paper.table2()
    record = fit_record(camp)
    fit_rec = record["fit"] if record else None
    df = complete_runs(camp, ROLE_VERIFY)
    df = df[df["k"].isin(ks)]
    lam = (record or {}).get("lambda") or {"value": paper.LAMBDA, "source": "paper"}
    # measured alpha at the held-out k: the same estimator and lambda as the fit
    f = run_forces(camp, df)
    net = net_force(f, lam["value"]) if not df.empty else pd.Series(dtype=float)
    alpha = alpha_per_k(df["k"], f["W"] if not df.empty else [], net, confidence=0.95)
    speed = per_k_mean(df, "U")
    table = pd.DataFrame({"k": list(ks)}).merge(alpha, on="k", how="left")
    table = table.rename(
        columns={
            "alpha": "alpha_r",
            "alpha_lo": "alpha_r_lo",
            "alpha_hi": "alpha_r_hi",
            "n": "n_runs",
        }
    )
    table["v"] = table["k"].map(dict(zip(speed["k"], speed["mean"], strict=True)))
    table["alpha_p"] = (
        predict_alpha(
            table["k"].to_numpy(float), fit_rec["a"], fit_rec["k_break"], fit_rec.get("k_min")
        )
        if fit_rec
        else np.nan
    )
    table["s_alpha"] = (table["alpha_p"] - table["alpha_r"]).abs() / table["alpha_r"]
    table["alpha_eq12"] = paper.eq12(table["k"])
    table = table.merge(
        table2.rename(columns={c: f"paper_{c}" for c in paper.TABLE2_COLUMNS if c != "k"}),
        on="k",
        how="left",
    )
    table = table[list(VERIFY_COLUMNS)]
    buf = io.StringIO()
    table.to_csv(buf, index=False, float_format="%.6g")
    camp.write_text(VERIFY_CSV, buf.getvalue())
    status = FitStatus.OK if fit_rec else FitStatus.NO_FIT
    reason = (
        None
        if fit_rec
        else f"no alpha fit in {Campaign.ALPHA_FIT_FILE} (fit the campaign first, or too few k)"
    )
    lam_note = (
        f"alpha with lambda = {lam['value']:.4g} ({lam.get('source', 'paper')}, as in the fit)"
        if lam
        else None
    )
    note = "; ".join(n for n in (reason, lam_note) if n) or None
    camp.write_text(VERIFY_MD, verify_markdown(table, paper.TABLE2_SOURCE, note))
    return {"table": table, "status": status, "reason": reason}


def verify_groups(camp: Campaign, ks: tuple[float, ...] | None, **options: Any) -> dict[str, Any]:
    """:func:`verify_campaign` per group of axis values (the held-out runs of every
    group are run by the first; the others find them done), each written to its group's
    tagged verify files; verify.csv stacks the groups' tables with the axis columns in
    front, verify.md has one section per group."""
    tables, sections, statuses, result = [], [], [], None
    for values in camp.groups():
        out = verify_campaign(camp.group(values), ks, **options)
        result = result or out["sweep"]
        table = out["table"].copy()
        for i, (key, value) in enumerate(values.items()):
            table.insert(i, key, value)
        tables.append(table)
        statuses.append(out["status"])
        what = ", ".join(
            f"{k} = {v:g}" if isinstance(v, float) else f"{k} = {v}" for k, v in values.items()
        )
        sections += [
            f"### {what}",
            "",
            (camp.group(values).read_text(VERIFY_MD) or "").rstrip(),
            "",
        ]
    table = pd.concat(tables, ignore_index=True)
    buf = io.StringIO()
    table.to_csv(buf, index=False, float_format="%.6g")
    camp.write_text(VERIFY_CSV, buf.getvalue())
    camp.write_text(VERIFY_MD, "\n".join(sections))
    status = FitStatus.OK if FitStatus.OK in statuses else FitStatus.NO_FIT
    reason = (
        None if status == FitStatus.OK else "no group has an alpha fit (fit the campaign first)"
    )
    return {"table": table, "status": status, "reason": reason, "sweep": result}


_MD_COLUMNS = (
    ("v", ".4f"),
    ("alpha_p", ".4f"),
    ("alpha_r", ".4f"),
    ("s_alpha", ".2%"),
    ("alpha_eq12", ".4f"),
    ("paper_v_m_per_s", ".4f"),
    ("paper_alpha_p", ".4f"),
    ("paper_alpha_r", ".4f"),
    ("paper_s_alpha", ".2%"),
)


def verify_markdown(table: pd.DataFrame, source: str, note: str | None = None) -> str:
    """Table 2 as Markdown: ours (v, alpha_p from our fit, alpha_r measured, s_alpha)
    beside the paper's."""

    def f(v: Any, fmt: str) -> str:
        return (
            "–" if v is None or (isinstance(v, float) and not math.isfinite(v)) else format(v, fmt)
        )

    lines = [
        "| k | runs | v (m/s) | α_p (our fit) | α_r (measured) | s_α | α (Eq. 12) "
        "| paper v | paper α_p | paper α_r | paper s_α |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in table.to_dict(orient="records"):
        cells = [format(r["k"], "g"), f"{f(r['n_defined'], '.0f')}/{f(r['n_runs'], '.0f')}"]
        cells += [f(r[c], fmt) for c, fmt in _MD_COLUMNS]
        lines.append("| " + " | ".join(cells) + " |")
    tail = [
        "",
        "s_α = |α_p − α_r| / α_r; α_r is the ratio of means ΣG / Σ(F_p − |F_d|) over the "
        "seeds that climbed (at least one small diameter, with a measured rise speed and "
        "gradient: `vibroseg.campaign.fit.climbed`; the speed need not be 2 standard errors "
        "from 0); runs: those seeds / the complete runs. "
        f"Paper's Table 2 from {source}.",
    ]
    if note:
        tail.append(f"Note: {note}.")
    return "\n".join(lines + tail) + "\n"
