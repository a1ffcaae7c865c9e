"""Re-run one published run with the installed vibroseg and compare it bit for bit.

Usage: python scripts/check_reproduction.py CAMPAIGN_DIR [--k 4 --seed 1]

CAMPAIGN_DIR: the paper campaign (``vibroseg sweep --campaign paper``). Writes
docs/results/paper/reproduction.json: the run id the current code gives the scene (it must be
the published one, so `vibroseg sweep --campaign docs/results/paper/paper.toml` finds the
run done) and, array by array, whether the new samples.npz equals the published one.
"""

from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path

import numpy as np

from vibroseg import __version__
from vibroseg.campaign import Campaign
from vibroseg.run.execute import run_scene
from vibroseg.rundir import RunDir

HERE = Path(__file__).resolve().parents[1] / "docs" / "results" / "paper"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("campaign", type=Path)
    ap.add_argument("--k", type=float, default=4.0)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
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
