"""Wall time of the README's two commands for a fresh machine, from a fresh clone.

Clones the repository (the committed HEAD) into a temporary folder and runs, there, each
fenced command that follows a ``<!-- readme-command: NAME -->`` line of README.md, in a
shell, timed from start to exit (install included: each clone gets a new .venv).
Writes ``results/readme_commands.json`` and ``.md``.

Usage: python bench/bench_readme.py [--only main|tests]
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

from bench_engine import machine, write_result

ROOT = Path(__file__).resolve().parents[1]
_COMMAND = re.compile(r"<!-- readme-command: (?P<name>\w+) -->\s*```bash\n(?P<cmd>.*?)\n```", re.S)


def readme_commands(text: str) -> dict[str, str]:
    """name -> shell command, for every marked fenced block of the README."""
    return {m["name"]: m["cmd"].strip() for m in _COMMAND.finditer(text)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", choices=("main", "tests"), default=None)
    args = ap.parse_args()
    commands = readme_commands((ROOT / "README.md").read_text())
    if args.only:
        commands = {args.only: commands[args.only]}
    head = subprocess.run(
        ["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"], capture_output=True, text=True
    ).stdout.strip()
    rows = {}
    for name, cmd in commands.items():
        work = Path(tempfile.mkdtemp(prefix=f"bench_readme_{name}_"))
        try:
            subprocess.run(["git", "clone", "-q", str(ROOT), str(work / "vibroseg")], check=True)
            start = time.perf_counter()
            proc = subprocess.run(
                ["bash", "-c", cmd], cwd=work / "vibroseg", capture_output=True, text=True
            )
            wall = time.perf_counter() - start
        finally:
            shutil.rmtree(work, ignore_errors=True)
        rows[name] = {
            "commit": head,
            "command": cmd,
            "wall_s": wall,
            "wall_min": wall / 60,
            "exit": proc.returncode,
            "stdout_tail": proc.stdout.strip().splitlines()[-3:],
            "stderr_tail": proc.stderr.strip().splitlines()[-3:],
        }
        print(f"{name}: {wall:.0f} s, exit {proc.returncode}", flush=True)
    old = ROOT / "bench" / "results" / "readme_commands.json"
    if args.only and old.is_file():  # keep the other command's last measurement
        rows = {**json.loads(old.read_text()).get("commands", {}), **rows}
    m = machine()
    data = {"machine": m, "commit": head, "commands": rows,
            "note": "fresh clone of the committed HEAD; install included (new .venv)"}  # fmt: skip
    table = (
        f"README commands from a fresh clone ({m['cpu_model']}, nproc {m['nproc']}, "
        f"load {m['load_average_1_5_15'][0]:.1f} at the last one):\n\n"
        "| command | commit | wall time | exit status |\n| --- | --- | --- | --- |\n"
        + "".join(
            f"| {n} | {r.get('commit', 'an earlier one')} | {r['wall_s']:.0f} s "
            f"({r['wall_min']:.1f} min) | {r['exit']} |\n"
            for n, r in rows.items()
        )
    )
    write_result("readme_commands", data, table)


if __name__ == "__main__":
    main()
