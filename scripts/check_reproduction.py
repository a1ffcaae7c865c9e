"""Re-run published runs of the paper campaign with the installed vibroseg and compare.

Usage: python scripts/check_reproduction.py CAMPAIGN_DIR [--k 4 --seed 1]
       python scripts/check_reproduction.py --summary [--k 4.5 6 --seed 1]

With CAMPAIGN_DIR (the paper campaign, ``vibroseg sweep --campaign paper``): one run
re-run and compared bit for bit; writes docs/results/paper/reproduction.json: the run id
the current code gives the scene (it must be the published one, so `vibroseg sweep
--campaign docs/results/paper/paper.toml` finds the run done) and, array by array,
whether the new samples.npz equals the published one.

With ``--summary`` (no campaign directory needed, so it runs from a fresh clone): the
runs k x seed of the published campaign file (docs/results/paper/paper.toml, as a
sweep of those runs only) are run and analysed afresh, and each summary.csv row is
compared, column by column, with the published summary.csv (numbers after the rounding
publish_paper.py writes them with, 6 significant digits); writes
docs/results/paper/reproduction_summary.json. The wall and CPU times are measurements,
not results, and are left out of the comparison.
"""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd

from vibroseg import __version__
from vibroseg.campaign import Campaign
from vibroseg.run.execute import run_scene
from vibroseg.rundir import RunDir

HERE = Path(__file__).resolve().parents[1] / "docs" / "results" / "paper"


#: summary.csv columns that are measurements of the machine, not results of the run
MEASURED = ("wall_time_s", "cpu_time_s")
#: how scripts/publish_paper.py writes the published summary.csv's numbers (a sweep's own
#: summary.csv carries more digits): a fresh value is compared after the same rounding
PUBLISHED_FLOAT = "%.6g"


def _as_published(value: str) -> str:
    """``value`` as the published summary.csv writes it: a number rounded the same way,
    anything else (a status, an empty cell) unchanged."""
    if value in ("", "nan"):
        return ""
    try:
        number = float(value)
    except ValueError:
        return value
    return format(float(PUBLISHED_FLOAT % number), "g")


def _subset_campaign(text: str, ks: list[float], seeds: list[int]) -> str:
    """The campaign file ``text`` with its ``[campaign]`` grid cut to ``ks`` x ``seeds``
    and no held-out k: every other line (the scene, the analysis) as published."""
    grid = {
        "k": "[" + ", ".join(format(k, "g") for k in ks) + "]",
        "seeds": "[" + ", ".join(str(s) for s in seeds) + "]",
    }
    out = []
    for line in text.splitlines():
        key = re.match(r"\s*(k|seeds|verify_k)\s*=", line)
        if key and key[1] == "verify_k":
            continue
        out.append(f"{key[1]} = {grid[key[1]]}" if key else line)
    return "\n".join(out) + "\n"


def _cell(value: object) -> str:
    """A summary.csv cell read as text (pandas reads an empty one as NaN)."""
    return "" if value is None or (isinstance(value, float) and value != value) else str(value)


def summary_check(ks: list[float], seeds: list[int]) -> dict:
    """Run ``ks`` x ``seeds`` of the published campaign afresh; compare summary rows."""
    published = pd.read_csv(HERE / "summary.csv", dtype=str).set_index("run_id")
    exe = Path(sys.executable).with_name("vibroseg")
    with tempfile.TemporaryDirectory() as tmp:
        toml = Path(tmp) / "subset.toml"
        toml.write_text(_subset_campaign((HERE / "paper.toml").read_text(), ks, seeds))
        out = Path(tmp) / "camp"
        cmd = [str(exe), "sweep", "--campaign", str(toml), "--out", str(out), "--no-progress"]
        subprocess.run(cmd, check=True)
        fresh = pd.read_csv(out / "summary.csv", dtype=str)
    rows = []
    for _, row in fresh.iterrows():
        pub = published.loc[row["run_id"]] if row["run_id"] in published.index else None
        columns = [c for c in published.columns if c not in MEASURED and c in row.index]
        differ = (
            [c for c in columns if _as_published(_cell(row[c])) != _as_published(_cell(pub[c]))]
            if pub is not None
            else columns
        )
        rows.append(
            {
                "k": float(row["k"]),
                "seed": int(row["seed"]),
                "run_id": row["run_id"],
                "run_id_published": pub is not None,
                "columns_compared": columns,
                "columns_differing": differ,
                "identical": pub is not None and not differ,
            }
        )
    return {
        "campaign_file": "docs/results/paper/paper.toml",
        "vibroseg": __version__,
        "left_out": list(MEASURED),
        "runs": rows,
        "identical": bool(rows) and all(r["identical"] for r in rows),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("campaign", type=Path, nargs="?")
    ap.add_argument("--summary", action="store_true", help="re-run from the campaign file alone")
    ap.add_argument("--k", type=float, nargs="+", default=None)
    ap.add_argument("--seed", type=int, nargs="+", default=None)
    args = ap.parse_args()
    if args.summary:
        record = summary_check(args.k or [4.5, 6.0], args.seed or [1])
        path = HERE / "reproduction_summary.json"
        path.write_text(json.dumps(record, indent=2, sort_keys=True) + "\n")
        print(json.dumps({"identical": record["identical"], "runs": len(record["runs"])}))
        return
    if args.campaign is None:
        ap.error("give CAMPAIGN_DIR, or --summary")
    args.k = (args.k or [4.0])[0]
    args.seed = (args.seed or [1])[0]
    summary = Campaign(args.campaign).summary()
    row = summary[(summary["k"] == args.k) & (summary["seed"] == args.seed)].iloc[0]
    old = RunDir(args.campaign / row["dir"])
    with tempfile.TemporaryDirectory() as tmp:
        run_scene(old.scene, Path(tmp) / "run", progress=False)
        new = RunDir(Path(tmp) / "run")
        same = {k: bool(np.array_equal(old.samples[k], new.samples[k])) for k in old.samples}
        record = {
            "k": args.k,
            "seed": args.seed,
            "run_id_published": old.meta["run_id"],
            "run_id_now": new.meta["run_id"],
            "vibroseg": __version__,
            "identical_arrays": same,
            "identical": all(same.values()) and old.meta["run_id"] == new.meta["run_id"],
        }
    (HERE / "reproduction.json").write_text(json.dumps(record, indent=2, sort_keys=True) + "\n")
    print(json.dumps(record))


if __name__ == "__main__":
    main()
