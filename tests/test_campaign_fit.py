"""fit-alpha (vibroseg.campaign.fit) on synthetic campaign directories: each run a
meta.json and a forces.json, read back through Campaign and RunDir as for real runs."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest

from vibroseg.campaign import SUMMARY_COLUMNS, SUMMARY_FILE, Campaign
from vibroseg.campaign.fit import fit_campaign
from vibroseg.constants import RUN_SCHEMA
from vibroseg.errors import FitError
from vibroseg.paper import EQ12, LAMBDA, eq12

from _forces import forces_json

ALPHA_FIT_FILE = Campaign.ALPHA_FIT_FILE


def weight(k: float) -> float:
    return 750.0 * 9.81 * math.pi * (0.01 * k) ** 2 / 4


def write_campaign(directory: Path, runs: list[dict]) -> None:
    """Runs given as dicts of k, seed, F_p and F_d (None: did not rise), at lambda LAMBDA."""
    rows = []
    for r in runs:
        name = f"runs/k{r['k']:g}-s{r['seed']}"
        run = directory / name
        run.mkdir(parents=True)
        (run / "meta.json").write_text(json.dumps({"schema": RUN_SCHEMA, "status": "complete"}))
        rose = r["F_d"] is not None
        forces = forces_json(
            G=-weight(r["k"]),
            F_p=r["F_p"],
            F_d=r["F_d"],
            **{"lambda": LAMBDA},
            U=0.03 if rose else None,
            status="ok" if rose else "did_not_rise",
        )
        (run / "forces.json").write_text(json.dumps(forces))
        rows.append(
            {
                "k": r["k"],
                "seed": r["seed"],
                "run_id": f"{r['k']:g}-{r['seed']}",
                "role": "sweep",
                "status": "complete",
                "rise_status": "rose" if rose else "did_not_rise",
                "U": forces["U"] if rose else "",
                "alpha_status": forces["status"],
                "dir": name,
            }
        )
    with (directory / SUMMARY_FILE).open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=SUMMARY_COLUMNS)
        w.writeheader()
        for row in rows:
            w.writerow({c: row.get(c, "") for c in SUMMARY_COLUMNS})


def eq12_runs(rng, ks, seeds, drag_at_lambda0=lambda k: 3.0 * k, cv=0.05, lam=LAMBDA):
    """Runs whose net force at ``lam`` scatters about G / alpha_Eq12(k)."""
    out = []
    for k in ks:
        for s in range(1, seeds + 1):
            fd = drag_at_lambda0(k) * 10**lam
            net = weight(k) / float(eq12(k)) * (1 + cv * rng.standard_normal())
            out.append({"k": k, "seed": s, "F_p": net + fd, "F_d": -fd * 10 ** (LAMBDA - lam)})
    return out


def test_fit_campaign_recovers_eq12(tmp_path) -> None:
    rng = np.random.default_rng(7)
    runs = [{"k": 3.0, "seed": s, "F_p": 5.0, "F_d": None} for s in (1, 2, 3)]
    runs += eq12_runs(rng, (4.0, 5.0, 6.0, 7.0, 8.0, 9.0), 4)
    write_campaign(tmp_path, runs)
    rec = fit_campaign(tmp_path, breakpoint=EQ12["k_break"], n_boot=300)
    assert rec["status"] == "ok" and rec["lambda"] == {"value": LAMBDA, "source": "paper"}
    lo, hi = rec["fit"]["a_ci"]
    assert lo < EQ12["slope"] < hi
    # 5 % scatter over 4 seeds: alpha_k within ~2.5 % per k; the slope within 0.01
    assert rec["fit"]["a"] == pytest.approx(EQ12["slope"], abs=0.01)
    assert 3.0 <= rec["rise_threshold"]["threshold"] <= 4.0
    per_k = {r["k"]: r for r in rec["per_k"]}
    assert per_k[3.0]["n_defined"] == 0 and math.isnan(per_k[3.0]["alpha"] or math.nan)
    assert len(rec["runs"]) == 27 and all("alpha_run" in r for r in rec["runs"])
    assert json.loads((tmp_path / ALPHA_FIT_FILE).read_text())["status"] == "ok"
    assert (tmp_path / "fig6_alpha.png").stat().st_size > 0


def test_calibrated_lambda_is_the_one_that_makes_alpha_one_at_large_k(tmp_path) -> None:
    # the runs are made with lambda = -0.31: the drag at the paper's 0.18 is 10^0.49 too
    # strong, and the closed form must find -0.31 back from k = 8 (alpha = 1 there)
    rng = np.random.default_rng(3)
    runs = eq12_runs(rng, (4.0, 5.0, 6.0, 7.0, 8.0), 6, cv=0.03, lam=-0.31)
    write_campaign(tmp_path, runs)
    rec = fit_campaign(tmp_path, calibrate_lambda=True, n_boot=200)
    lam = rec["lambda"]
    assert lam["source"] == "calibrated" and lam["k_large"] == 8.0
    assert lam["ci"][0] < -0.31 < lam["ci"][1]
    assert lam["value"] == pytest.approx(-0.31, abs=0.05)
    k8 = next(r for r in rec["per_k"] if r["k"] == 8.0)
    assert k8["alpha"] == pytest.approx(1.0, abs=1e-12)  # by construction of the closed form


def test_fit_campaign_too_few_k(tmp_path) -> None:
    rng = np.random.default_rng(1)
    write_campaign(
        tmp_path, eq12_runs(rng, (4.0, 5.0), 3) + [{"k": 3.0, "seed": 1, "F_p": 1.0, "F_d": None}]
    )
    with pytest.raises(FitError, match="at >= 3 k values"):
        fit_campaign(tmp_path, n_boot=10)
    rec = json.loads((tmp_path / ALPHA_FIT_FILE).read_text())
    assert rec["status"] == "insufficient" and "got 2" in rec["reason"]
