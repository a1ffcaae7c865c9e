"""Wall time of the main job: a campaign through sweep, fit-alpha, verify and report.

Each step is the installed ``vibroseg`` command, run as a subprocess from a scratch
folder (what a user types), timed from start to exit; the install is not included.
Writes ``results/main_job_<campaign>.json`` and ``.md``.

Usage: python bench/bench_main_job.py [--campaign quick] [--workers N]
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from bench_engine import machine, write_result


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--campaign", default="quick", help="packaged campaign name or a file")
    ap.add_argument("--workers", type=int, default=None, help="[default: one per core]")
    args = ap.parse_args()
    exe = shutil.which("vibroseg", path=str(Path(sys.executable).parent)) or "vibroseg"
    work = Path(tempfile.mkdtemp(prefix="bench_main_job_"))
    out = work / "campaign"
    workers = ["--workers", str(args.workers)] if args.workers else []
    steps = [
        (
            "sweep",
            ["sweep", "--campaign", args.campaign, "--out", str(out), "--no-progress", *workers],
        ),
        ("fit-alpha", ["fit-alpha", str(out), "--calibrate-lambda"]),
        ("verify", ["verify", str(out), "--no-progress", *workers]),
        ("report", ["report", str(out)]),
    ]
    rows = []
    try:
        for name, argv in steps:
            start = time.perf_counter()
            proc = subprocess.run([exe, *argv], cwd=work, capture_output=True, text=True)
            rows.append(
                {
                    "step": name,
                    "argv": argv,
                    "wall_s": time.perf_counter() - start,
                    "exit": proc.returncode,
                    "stdout_tail": proc.stdout.strip().splitlines()[-3:],
                    "stderr_tail": proc.stderr.strip().splitlines()[-3:],
                }
            )
            print(f"{name}: {rows[-1]['wall_s']:.1f} s, exit {proc.returncode}", flush=True)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    total = sum(r["wall_s"] for r in rows)
    m = machine()
    data = {
        "machine": m,
        "campaign": args.campaign,
        "workers": args.workers,
        "steps": {r["step"]: r for r in rows},
        "total_wall_s": total,
        "total_wall_min": total / 60,
        "note": "install not included; each step a subprocess of the installed command",
    }
    table = (
        f"Main job on `{args.campaign}` ({m['cpu_model']}, nproc {m['nproc']}, load "
        f"{m['load_average_1_5_15'][0]:.1f}, workers {args.workers or 'one per core'}):\n\n"
        "| step | wall time | exit status |\n| --- | --- | --- |\n"
        + "".join(f"| `{r['step']}` | {r['wall_s']:.1f} s | {r['exit']} |\n" for r in rows)
        + f"| all | {total:.0f} s ({total / 60:.1f} min) | |\n"
    )
    write_result(f"main_job_{Path(args.campaign).stem}", data, table)


if __name__ == "__main__":
    main()
