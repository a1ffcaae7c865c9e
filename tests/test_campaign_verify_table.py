"""verify's comparison (vibroseg.campaign.verify.verify_table, verify_markdown) on
synthetic campaign directories: held-out runs with a meta.json and a forces.json each,
an alpha_fit.json, read back through Campaign and RunDir as for real runs. The engine
end to end is tests/test_campaign_verify.py."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from vibroseg import paper
from vibroseg.campaign import SUMMARY_COLUMNS, SUMMARY_FILE, Campaign
from vibroseg.campaign.spec import ROLE_VERIFY
from vibroseg.campaign.verify import VERIFY_COLUMNS, verify_markdown, verify_table
from vibroseg.constants import RUN_SCHEMA

from _forces import forces_json

# the table is written with 6 significant digits (float_format "%.6g")
CSV_REL = 1e-5


def _write(directory: Path, runs: list[dict], fit: dict | None, lam: dict | None) -> None:
    """Held-out runs given as dicts of k, seed, W, F_p, F_d (None: did not rise), U,
    their forces computed at the paper's lambda; alpha_fit.json with ``fit``."""
    rows = []
    for r in runs:
        name = f"runs/k{r['k']:g}-s{r['seed']}"
        run = directory / name
        run.mkdir(parents=True)
        (run / "meta.json").write_text(json.dumps({"schema": RUN_SCHEMA, "status": "complete"}))
        rose = r["F_d"] is not None
        forces = forces_json(G=-r["W"], F_p=r["F_p"], F_d=r["F_d"], **{"lambda": paper.LAMBDA})
        forces["U"] = r["U"] if rose else None
        (run / "forces.json").write_text(json.dumps(forces))
        rows.append(
            {
                "k": r["k"],
                "seed": r["seed"],
                "run_id": f"{r['k']:g}-{r['seed']}",
                "role": r.get("role", ROLE_VERIFY),
                "status": r.get("status", "complete"),
                "U": forces["U"] if rose else "",
                "dir": name,
            }
        )
    with (directory / SUMMARY_FILE).open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=SUMMARY_COLUMNS)
        w.writeheader()
        for row in rows:
            w.writerow({c: row.get(c, "") for c in SUMMARY_COLUMNS})
    record = {"status": "ok" if fit else "insufficient", "fit": fit}
    if lam:
        record["lambda"] = lam
    (directory / Campaign.ALPHA_FIT_FILE).write_text(json.dumps(record))


RUNS = [
    # k = 3.8: three seeds that rose
    {"k": 3.8, "seed": 1, "W": 2.0, "F_p": 3.0, "F_d": -0.5, "U": 0.004},
    {"k": 3.8, "seed": 2, "W": 2.0, "F_p": 3.4, "F_d": -0.7, "U": 0.006},
    {"k": 3.8, "seed": 3, "W": 2.0, "F_p": 2.9, "F_d": -0.6, "U": 0.005},
    # k = 4.3: two rose, one did not (counted, not used)
    {"k": 4.3, "seed": 1, "W": 3.0, "F_p": 4.5, "F_d": -1.0, "U": 0.010},
    {"k": 4.3, "seed": 2, "W": 3.0, "F_p": 4.9, "F_d": -1.2, "U": 0.014},
    {"k": 4.3, "seed": 3, "W": 3.0, "F_p": 1.0, "F_d": None, "U": None},
    # not held out, or not complete: never used
    {"k": 3.8, "seed": 9, "W": 2.0, "F_p": 90.0, "F_d": -1.0, "U": 9.0, "role": "sweep"},
    {"k": 4.3, "seed": 9, "W": 3.0, "F_p": 90.0, "F_d": -1.0, "U": 9.0, "status": "failed"},
    # a k that is not asked for
    {"k": 6.0, "seed": 1, "W": 9.0, "F_p": 9.0, "F_d": -1.0, "U": 0.05},
]
FIT = {"a": 0.1, "k_break": 7.0, "k_min": 3.5}


def _alpha_r(k: float, lam: float) -> float:
    """The ratio of means over the seeds that rose, with F_d rescaled to ``lam``."""
    used = [
        r
        for r in RUNS
        if r["k"] == k and r["F_d"] is not None and r.get("role") is None and "status" not in r
    ]
    scale = 10.0 ** (lam - paper.LAMBDA)
    net = [r["F_p"] - abs(r["F_d"]) * scale for r in used]
    return float(np.mean([r["W"] for r in used]) / np.mean(net))


def test_verify_table_compares_measured_alpha_with_the_fit_and_table_2(tmp_path) -> None:
    lam = {"value": 0.3, "source": "calibrated"}
    _write(tmp_path, RUNS, FIT, lam)
    out = verify_table(Campaign(tmp_path), (3.8, 4.3))
    t = out["table"]
    assert out["status"] == "ok" and out["reason"] is None
    assert list(t.columns) == list(VERIFY_COLUMNS)
    assert t["k"].tolist() == [3.8, 4.3]
    assert t["n_runs"].tolist() == [3, 3] and t["n_defined"].tolist() == [3, 2]
    # alpha_r: the fit's lambda, not the paper's the forces were computed with
    for i, k in enumerate((3.8, 4.3)):
        assert t["alpha_r"][i] == pytest.approx(_alpha_r(k, 0.3), rel=1e-12)
        assert t["alpha_r"][i] != pytest.approx(_alpha_r(k, paper.LAMBDA), rel=1e-3)
        # the Fieller interval brackets the ratio of means
        assert t["alpha_r_lo"][i] < t["alpha_r"][i] < t["alpha_r_hi"][i]
    # v: the mean rise speed over the seeds with a U
    assert t["v"].tolist() == pytest.approx([0.005, 0.012], rel=1e-12)
    # alpha_p: 1 + a min(k - k_break, 0)
    alpha_p = 1 + 0.1 * (np.array([3.8, 4.3]) - 7.0)
    assert t["alpha_p"].to_numpy() == pytest.approx(alpha_p, rel=1e-12)
    s = np.abs(alpha_p - t["alpha_r"].to_numpy()) / t["alpha_r"].to_numpy()
    assert t["s_alpha"].to_numpy() == pytest.approx(s, rel=1e-12)
    assert t["alpha_eq12"].to_numpy() == pytest.approx(paper.eq12([3.8, 4.3]), rel=1e-12)
    t2 = paper.table2().set_index("k")
    for col in ("v_m_per_s", "alpha_p", "alpha_r", "s_alpha"):
        assert t[f"paper_{col}"].tolist() == t2.loc[[3.8, 4.3], col].tolist()
    # verify.csv holds the table to 6 significant digits
    back = pd.read_csv(tmp_path / Campaign.VERIFY_CSV)
    assert list(back.columns) == list(VERIFY_COLUMNS)
    for col in VERIFY_COLUMNS:
        assert back[col].to_numpy(float) == pytest.approx(t[col].to_numpy(float), rel=CSV_REL)
    md = (tmp_path / Campaign.VERIFY_MD).read_text()
    assert "Note: alpha with lambda = 0.3 (calibrated, as in the fit)." in md
    assert f"Paper's Table 2 from {paper.TABLE2_SOURCE}." in md
    # verify.csv with 6 significant digits
    row = (tmp_path / Campaign.VERIFY_CSV).read_text().splitlines()[1].split(",")
    assert all(len(v.lstrip("-").replace(".", "").split("e")[0].lstrip("0")) <= 6 for v in row if v)
    assert f"| 4.3 | 2/3 | {t['v'][1]:.4f} | {alpha_p[1]:.4f} |" in md


def test_verify_table_without_a_fit_uses_the_papers_lambda(tmp_path) -> None:
    _write(tmp_path, RUNS, None, None)
    out = verify_table(Campaign(tmp_path), (3.8, 4.3, 5.0))
    t = out["table"]
    assert out["status"] == "no_fit"
    assert out["reason"] == (
        f"no alpha fit in {Campaign.ALPHA_FIT_FILE} (fit the campaign first, or too few k)"
    )
    assert t["alpha_p"].isna().all() and t["s_alpha"].isna().all()
    assert t["alpha_r"][0] == pytest.approx(_alpha_r(3.8, paper.LAMBDA), rel=1e-12)
    # k = 5.0 has no run and is not in Table 2: a row of blanks but its Eq. 12 value
    row = t.iloc[2]
    assert row["k"] == 5.0 and math.isnan(row["n_runs"]) and math.isnan(row["paper_alpha_r"])
    assert row["alpha_eq12"] == pytest.approx(float(paper.eq12(5.0)), rel=1e-12)
    md = (tmp_path / Campaign.VERIFY_MD).read_text()
    assert f"Note: {out['reason']}; alpha with lambda = {paper.LAMBDA:.4g} (paper" in md


def test_verify_table_predicts_no_alpha_below_the_rise_threshold(tmp_path) -> None:
    _write(tmp_path, RUNS, FIT, None)
    t = verify_table(Campaign(tmp_path), (3.0, 3.8))["table"]
    # the fit's k_min = 3.5: no rise, so no alpha, below it
    assert math.isnan(t["alpha_p"][0]) and t["alpha_p"][1] == pytest.approx(1 + 0.1 * (3.8 - 7))


def test_verify_table_with_no_held_out_run(tmp_path) -> None:
    _write(tmp_path, [r for r in RUNS if r.get("role") == "sweep"], FIT, None)
    t = verify_table(Campaign(tmp_path), (3.8,))["table"]
    assert t["k"].tolist() == [3.8]
    assert math.isnan(t["alpha_r"][0]) and math.isnan(t["v"][0])
    assert t["alpha_p"][0] == pytest.approx(1 + 0.1 * (3.8 - 7.0), rel=1e-12)


def test_verify_markdown_formats_each_cell_and_blanks_undefined_ones() -> None:
    row = {c: math.nan for c in VERIFY_COLUMNS}
    row.update(
        k=4.3, n_runs=3.0, n_defined=2.0, v=0.0123456, alpha_p=0.8, alpha_r=0.75, s_alpha=0.0667
    )
    row.update(alpha_eq12=0.81234, paper_v_m_per_s=0.0116, paper_alpha_p=0.825)
    row.update(paper_alpha_r=0.8594, paper_s_alpha=0.04)
    blank = dict.fromkeys(VERIFY_COLUMNS, math.nan) | {"k": 9.0, "n_runs": 1.0, "n_defined": 0}
    blank["v"] = None
    md = verify_markdown(pd.DataFrame([row, blank]), "SRC", "a note")
    lines = md.splitlines()
    assert lines[0].startswith("| k | runs | v (m/s) | α_p (our fit) | α_r (measured) | s_α |")
    assert lines[1] == "|---|---|---|---|---|---|---|---|---|---|---|"
    assert lines[2] == (
        "| 4.3 | 2/3 | 0.0123 | 0.8000 | 0.7500 | 6.67% | 0.8123 | 0.0116 | 0.8250 "
        "| 0.8594 | 4.00% |"
    )
    assert lines[3] == "| 9 | 0/1 | – | – | – | – | – | – | – | – | – |"
    assert lines[4] == ""
    assert lines[5].startswith("s_α = |α_p − α_r| / α_r;") and lines[5].endswith(
        "Paper's Table 2 from SRC."
    )
    assert lines[6] == "Note: a note."
    assert md.endswith("\n") and len(lines) == 7
    assert "Note:" not in verify_markdown(pd.DataFrame([row]), "SRC")
