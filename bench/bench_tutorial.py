"""The tutorial's first steps (docs/tutorial.md), timed as a user runs them: a tiny run and
its analysis, each the installed ``vibroseg`` command in a subprocess from a scratch folder.
Writes ``results/tutorial.json`` and ``.md``, and copies the run's profile.png to
``docs/figures/tutorial_profile.png``.

Usage: python bench/bench_tutorial.py
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from bench_engine import machine, write_result

FIGURE = Path(__file__).resolve().parents[1] / "docs" / "figures" / "tutorial_profile.png"
#: The commands of the tutorial, verbatim.
STEPS = (
    ("run", ["run", "--preset", "tiny", "--k", "3", "--seed", "1", "--duration", "4",
             "--out", "runs/tiny", "--no-progress"]),
    ("analyze", ["analyze", "runs/tiny"]),
)  # fmt: skip


def main() -> None:
    exe = shutil.which("vibroseg", path=str(Path(sys.executable).parent)) or "vibroseg"
    work = Path(tempfile.mkdtemp(prefix="bench_tutorial_"))
    rows = {}
    try:
        for name, argv in STEPS:
            start = time.perf_counter()
            proc = subprocess.run([exe, *argv], cwd=work, capture_output=True, text=True)
            rows[name] = {
                "argv": argv,
                "wall_s": time.perf_counter() - start,
                "exit": proc.returncode,
                "stdout": proc.stdout.strip().splitlines(),
                "stderr": proc.stderr.strip().splitlines(),
            }
        # the tutorial shows this run's figure: written by the command, copied, never drawn by hand
        shutil.copyfile(work / "runs/tiny/profile.png", FIGURE)
        meta = json.loads((work / "runs/tiny/meta.json").read_text())
        forces = json.loads((work / "runs/tiny/forces.json").read_text())
    finally:
        shutil.rmtree(work, ignore_errors=True)
    data = {
        "machine": machine(),
        "steps": rows,
        "run": {
            "n_steps": meta["n_steps"],
            "engine_wall_s": meta["wall_time_s"],
            "steps_per_s": meta["steps_per_s"],
            "rise_status": meta["rise"]["status"],
        },
        "forces": {
            k: forces.get(k)
            for k in ("status", "dpdy", "dpdy_err", "dpdy_hydrostatic", "F_p", "F_p_err", "U")
        },
    }
    m = data["machine"]
    table = (
        f"The tutorial's first steps ({m['cpu_model']}, nproc {m['nproc']}, load "
        f"{m['load_average_1_5_15'][0]:.1f}):\n\n| command | wall time | exit status |\n"
        "| --- | --- | --- |\n"
        + "".join(
            f"| `vibroseg {' '.join(r['argv'])}` | {r['wall_s']:.1f} s | {r['exit']} |\n"
            for r in rows.values()
        )
    )
    write_result("tutorial", data, table)


if __name__ == "__main__":
    main()
