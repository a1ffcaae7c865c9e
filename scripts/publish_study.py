"""Publish one of the study campaigns (density, gamma, sink) into docs/results/NAME/.

Usage: python scripts/publish_study.py NAME CAMPAIGN_DIR [--loadlog FILE] [--reference DIR]

CAMPAIGN_DIR is what ``vibroseg sweep --campaign NAME --out CAMPAIGN_DIR`` wrote (or
``bash scripts/run_studies.sh COMMIT WORK NAME``, which also logs the load and records the
commit: CAMPAIGN_DIR = WORK/NAME). What finished is published, timed from the runs' own
meta.json (vibroseg.studies.publish). ``--loadlog FILE`` (lines ``<unix time> <contents of
/proc/loadavg>``, WORK/load.log) gives the load average over the runs' span;
``--reference DIR`` is a campaign over the same axis compared cell by cell (the density
study's first round at the paper's stiffness; for the sink study, the density study).
``--out DIR`` writes a trial elsewhere. The other studies' cost.json (for the studies'
total) and the paper campaign's summary.csv (the gamma study's cross-check) are read from
docs/results/.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from vibroseg.studies.publish import STUDIES, publish

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "docs" / "results"
#: the options each study was published with (its README's first line)
OPTIONS = {
    "density": " --loadlog WORK/load.log --reference REFERENCE_DIR",
    "gamma": " --loadlog WORK/load.log",
    "sink": " --loadlog WORK/load.log --reference WORK/density",
}


def regenerate(name: str) -> str:
    """The README's first line after the title: the sweep, then this script."""
    return (
        f"Regenerate: `bash scripts/run_studies.sh COMMIT WORK {name}` (the sweep, "
        f"`vibroseg sweep --campaign {name} --workers 2 --out WORK/{name}`, with the load "
        f"logged), then `python scripts/publish_study.py {name} WORK/{name}{OPTIONS[name]}`."
    )


def main(argv: list[str]) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("name", choices=sorted(STUDIES))
    ap.add_argument("campaign", type=Path, help="the study's campaign directory")
    ap.add_argument("--loadlog", type=Path, help="the load average logged over the sweep")
    ap.add_argument("--reference", type=Path, help="a campaign compared cell by cell")
    ap.add_argument("--out", type=Path, help="the folder [default: docs/results/NAME]")
    args = ap.parse_args(argv)
    others = {
        other: json.loads(path.read_text())
        for other in STUDIES
        if other != args.name and (path := RESULTS / other / "cost.json").is_file()
    }
    spent = publish(
        args.name,
        args.campaign,
        args.out or RESULTS / args.name,
        regenerate=regenerate(args.name),
        command=" ".join(["python", "scripts/publish_study.py", *argv]),
        loadlog=args.loadlog,
        reference=args.reference,
        paper_summary=RESULTS / "paper" / "summary.csv",
        other_costs=others,
    )
    print(json.dumps(spent, indent=2))


if __name__ == "__main__":
    main(sys.argv[1:])
