"""A small real campaign through the command line: sweep, ``fit-alpha --calibrate-lambda``,
``verify`` and ``report``; then every number the outputs state checked against the runs
they came from (the lambda a table names is the lambda that was used; report.md says what
alpha_fit.json and verify.csv say).

The campaign: the tiny bed at k = 2, 2.5, 3 (three seeds, 2 s) and a held-out k = 2.75.
Its small intruders climb the 5-layer bed; the larger ones of the tiny bed sit at the
surface, where the buoyancy alone falls short of the weight and no lambda can make
alpha 1 (fit-alpha says so), so these are the k that reach a fit.
"""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys

import numpy as np
import pytest

from vibroseg import paper
from vibroseg.campaign import Campaign
from vibroseg.campaign.fit import climbed
from vibroseg.campaign.report import CLIMBED_HEADER, CLIMBED_LEGEND, ROSE_LEGEND
from vibroseg.viz.figures import alpha_figure

pytestmark = pytest.mark.engine

K, SEEDS, VERIFY_K = "2,2.5,3", "3", "2.75"
#: report.md and verify.md print 4 significant digits: half a unit of the 4th digit
PRINTED = 5e-4


def _cli(*args, cwd) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "vibroseg", *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=600,
    )


@pytest.fixture(scope="module")
def campaign(tmp_path_factory):
    root = tmp_path_factory.mktemp("pipeline")
    codes = {}
    for step, args in (
        (
            "sweep",
            (
                "sweep", "--preset", "tiny", "--k", K, "--seeds", SEEDS,
                "--set", "numerics.duration=2", "--workers", "1", "--out", "camp",
                "--no-progress",
            ),
        ),
        ("fit-alpha", ("fit-alpha", "camp", "--n-boot", "200", "--calibrate-lambda")),
        ("verify", ("verify", "camp", "--k", VERIFY_K, "--workers", "1", "--no-progress")),
        ("report", ("report", "camp")),
    ):  # fmt: skip
        proc = _cli(*args, cwd=root)
        codes[step] = (proc.returncode, proc.stderr)
    return Campaign(root / "camp"), codes


def _forces(camp: Campaign, k: float):
    """forces.json of the complete runs at k."""
    df = camp.complete_runs()
    return [camp.run(row).forces.to_json() for _, row in df[df["k"] == k].iterrows()]


def _ratio_of_means(forces, lam: float) -> float:
    """alpha_k = sum G / sum (F_p - |F_d(lam)|) over the runs with a drag (U > 0): each
    F_d is proportional to 10^lambda (Eq. 11), so it moves from its run's lambda to lam."""
    rose = [f for f in forces if f["F_d"] is not None and f["F_p"] is not None]
    weight = sum(-f["G"] for f in rose)
    net = sum(f["F_p"] - abs(f["F_d"]) * 10 ** (lam - f["lambda"]) for f in rose)
    return weight / net


def _num(cell: str) -> float | None:
    cell = cell.strip().rstrip("%")
    return None if cell in ("–", "") else float(cell)


def _table_after(text: str, heading: str) -> list[list[str]]:
    """Rows (cells) of the first Markdown table after the line ``heading``."""
    lines = text[text.index(heading) :].splitlines()
    start = next(i for i, ln in enumerate(lines) if ln.startswith("| "))
    rows = []
    for ln in lines[start + 2 :]:
        if not ln.startswith("|"):
            break
        rows.append([c.strip() for c in ln.strip("|").split("|")])
    return rows


def test_every_step_exits_0(campaign):
    _, codes = campaign
    assert {s: c for s, (c, _) in codes.items()} == {
        "sweep": 0,
        "fit-alpha": 0,
        "verify": 0,
        "report": 0,
    }, codes


def test_calibrated_lambda_is_the_closed_form_of_its_runs(campaign):
    camp, _ = campaign
    rec = camp.alpha_fit
    lam = rec["lambda"]
    assert rec["status"] == "ok" and lam["source"] == "calibrated"
    # 10^lambda = sum(F_p - W) / sum |F_d(lambda = 0)| over the runs at k >= k_large with a
    # drag: alpha = 1 there as a ratio of means (fitting/calibration.py)
    at = [f for k in (2.0, 2.5, 3.0) if k >= lam["k_large"] for f in _forces(camp, k)]
    at = [f for f in at if f["F_d"] is not None]
    num = sum(f["F_p"] + f["G"] for f in at)
    den = sum(abs(f["F_d"]) * 10 ** -f["lambda"] for f in at)
    assert lam["value"] == pytest.approx(math.log10(num / den), rel=1e-9)
    # and at that lambda alpha at k_large is 1: the calibration's defining property
    assert _ratio_of_means(at, lam["value"]) == pytest.approx(1.0, rel=1e-9)


def test_per_k_alpha_is_the_ratio_of_means_at_the_stated_lambda(campaign):
    camp, _ = campaign
    rec = camp.alpha_fit
    lam = rec["lambda"]["value"]
    assert rec["per_k"], rec.get("reason")
    for row in rec["per_k"]:
        assert row["alpha"] == pytest.approx(
            _ratio_of_means(_forces(camp, row["k"]), lam), rel=1e-9
        )
    # the fit passes through the model it states: alpha = 1 + a min(k - k_break, 0)
    fit = rec["fit"]
    assert fit["b"] == pytest.approx(1 - fit["a"] * fit["k_break"], rel=1e-9, abs=1e-12)


def test_verify_predicts_with_the_fit_and_measures_at_its_lambda(campaign):
    camp, _ = campaign
    rec = camp.alpha_fit
    fit, lam = rec["fit"], rec["lambda"]["value"]
    table = camp.read_text(Campaign.VERIFY_CSV)
    rows = [ln.split(",") for ln in table.splitlines() if not ln.startswith("#")]
    head, (row,) = rows[0], rows[1:]
    v = dict(zip(head, row, strict=True))
    k = float(v["k"])
    assert k == float(VERIFY_K) and int(v["n_runs"]) == int(SEEDS)
    predicted = 1 + fit["a"] * min(k - fit["k_break"], 0.0)
    assert float(v["alpha_p"]) == pytest.approx(predicted, rel=1e-5)  # csv: 6 digits
    measured = _ratio_of_means(_forces(camp, k), lam)
    assert float(v["alpha_r"]) == pytest.approx(measured, rel=1e-5)
    assert float(v["s_alpha"]) == pytest.approx(abs(predicted - measured) / measured, rel=1e-4)
    # the lambda verify.md names is the fit's
    assert f"lambda = {lam:.4g} (calibrated" in camp.read_text(Campaign.VERIFY_MD)


def test_report_states_what_alpha_fit_and_verify_say(campaign):
    camp, _ = campaign
    rec = camp.alpha_fit
    fit, lam = rec["fit"], rec["lambda"]
    report = camp.read_text(Campaign.REPORT_FILE)
    quantities = {r[0]: r for r in _table_after(report, "## α(k) against Eq. 12")}
    for label, key in (("slope a", "a"), ("intercept b", "b"), ("k_break", "k_break")):
        row = quantities[label]
        assert _num(row[2]) == pytest.approx(fit[key], rel=PRINTED), label
        lo, hi = re.findall(r"[-\d.e+]+|–", row[3])
        assert _num(lo) == pytest.approx(fit[f"{key}_ci"][0], rel=PRINTED), label
        assert _num(hi) == pytest.approx(fit[f"{key}_ci"][1], rel=PRINTED), label
    assert paper.EQ12["slope"] == _num(quantities["slope a"][1])
    # the lambda row names its source and value; the per-k table says it is at that lambda
    row = quantities[f"λ ({lam['source']})"]
    assert _num(row[1]) == paper.LAMBDA and _num(row[2]) == pytest.approx(lam["value"], rel=PRINTED)
    stated = re.search(r"α per k at λ = (\S+) \(", report).group(1)
    assert float(stated) == pytest.approx(lam["value"], rel=PRINTED)
    per_k = _table_after(report, "α per k at λ =")
    assert [float(r[0]) for r in per_k] == [r["k"] for r in rec["per_k"]]
    for cells, r in zip(per_k, rec["per_k"], strict=True):
        assert cells[1] == f"{r['n_defined']}/{r['n']}"
        assert _num(cells[2]) == pytest.approx(r["alpha"], rel=PRINTED)
    # that count is of the seeds that climbed (significant or not), as its header and
    # legend say, over the complete runs at that k
    assert f"| k | {CLIMBED_HEADER} | α |" in report and CLIMBED_LEGEND in report
    sweep = camp.complete_runs(role="sweep")
    for cells in per_k:
        at_k = sweep[sweep["k"] == float(cells[0])]
        assert cells[1] == f"{int(climbed(at_k).sum())}/{len(at_k)}"
    # the verification table is verify.csv's
    csv_rows = [
        ln.split(",") for ln in camp.read_text(Campaign.VERIFY_CSV).splitlines() if ln[0] != "#"
    ]
    v = dict(zip(csv_rows[0], csv_rows[1], strict=True))
    (cells,) = _table_after(report, "## Verification (cf. Table 2)")
    assert float(cells[0]) == float(v["k"]) and cells[1] == f"{v['n_defined']}/{v['n_runs']}"
    for i, col in ((2, "v"), (3, "alpha_p"), (4, "alpha_r")):
        assert _num(cells[i]) == pytest.approx(float(v[col]), rel=PRINTED), col
    assert _num(cells[5]) / 100 == pytest.approx(float(v["s_alpha"]), rel=PRINTED)


def test_report_counts_the_runs_alpha_is_defined_for_at_the_papers_lambda(campaign):
    # the runs table's header names lambda = 0.18: the lambda every run's forces.json used
    camp, _ = campaign
    report = camp.read_text(Campaign.REPORT_FILE)
    header = f"α defined at λ = {paper.LAMBDA:g}"
    assert header in report
    rows = {float(r[0]): r for r in _table_after(report, "## Runs by size ratio")}
    for k in (2.0, 2.5, 2.75, 3.0):
        forces = _forces(camp, k)
        assert {f["lambda"] for f in forces} == {paper.LAMBDA}
        assert int(rows[k][5]) == sum(f["alpha"] is not None for f in forces)
        assert int(rows[k][3]) == sum(f["rise_status"] == "rose" for f in forces)
    assert ROSE_LEGEND in report  # "rose" is the per-run 2-standard-error rule


def test_fig6_draws_the_record(campaign):
    """Fig. 6 from alpha_fit.json: its points are the per-k alpha, its red line the fit."""
    camp, _ = campaign
    rec = camp.alpha_fit
    ax = alpha_figure(rec).axes[0]
    fit_line = next(ln for ln in ax.lines if ln.get_label().startswith("our fit"))
    k, y = (np.asarray(v, float) for v in fit_line.get_data())
    np.testing.assert_allclose(y, 1 + rec["fit"]["a"] * np.minimum(k - rec["fit"]["k_break"], 0))
    points = next(ln for ln in ax.lines if ln.get_marker() == "o")
    np.testing.assert_allclose(
        np.asarray(points.get_xdata(), float), [r["k"] for r in rec["per_k"]]
    )
    np.testing.assert_allclose(
        np.asarray(points.get_ydata(), float), [r["alpha"] for r in rec["per_k"]]
    )
    assert (camp.path / Campaign.FIG_ALPHA).stat().st_size > 0
    assert (
        json.loads((camp.path / Campaign.ALPHA_FIT_FILE).read_text())["fit"]["a"] == rec["fit"]["a"]
    )
