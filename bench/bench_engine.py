"""In-process `vibroseg run` against the raw `lmp` executable on the identical deck.

Renders the deck and initial.data of one scene into a folder and runs
``lmp -in deck.lmp`` there (the wheel's own executable), and runs the same scene
in-process with ``vibroseg.run.execute.run_scene`` (which samples the state 8 times a
cycle and checks stability at each sample), interleaved, ``--repeats`` times.
Reports wall times, steps/s, and LAMMPS' own loop time from each log, and the
ratio in-process / raw of each.

Usage: python bench/bench_engine.py [--repeats 3] [--dt 2e-5] [--duration 4.5] [--name engine]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from vibroseg import __version__
from vibroseg.constants import DECK_FILE, ENGINE_LOG_FILE, INITIAL_DATA_FILE
from vibroseg.engine import get_engine
from vibroseg.engine.datafile import write_data_file
from vibroseg.engine.lammps_deck import render_lammps
from vibroseg.run.execute import run_scene
from vibroseg.scene.initial import make_initial_state
from vibroseg.scene.model import Scene

RESULTS = Path(__file__).resolve().parent / "results"


def machine() -> dict[str, Any]:
    """nproc, CPU model, load average, Python, LAMMPS and vibroseg versions."""
    model = ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {
        "nproc": os.cpu_count(),
        "cpu_model": model,
        "load_average_1_5_15": list(os.getloadavg()),
        "python": sys.version.split()[0],
        "platform": platform.platform(),
        "lammps_version": get_engine("lammps").info()["version"],
        "vibroseg_version": __version__,
        "date": time.strftime("%Y-%m-%d %H:%M:%S %Z"),
    }


def lmp_executable() -> tuple[str, dict[str, str]]:
    """The ``lmp`` executable of the LAMMPS wheel in this environment, and the
    environment it needs (the wheel's MPI library on LD_LIBRARY_PATH, one thread)."""
    exe = Path(sys.prefix) / "bin" / "lmp"
    if not exe.is_file():
        raise SystemExit(f"no lmp executable at {exe}; install lammps[mpi] in this environment")
    env = dict(os.environ, OMP_NUM_THREADS="1")
    lib = str(Path(sys.prefix) / "lib")
    env["LD_LIBRARY_PATH"] = lib + (
        ":" + env["LD_LIBRARY_PATH"] if env.get("LD_LIBRARY_PATH") else ""
    )
    return str(exe), env


def loop_time(log: str | Path) -> tuple[float, int]:
    """Sum of LAMMPS' ``Loop time of T on P procs for N steps`` lines of a log: (T [s], N)."""
    total, steps = 0.0, 0
    for m in re.finditer(
        r"Loop time of ([0-9.eE+-]+) on \d+ procs for (\d+) steps",
        Path(log).read_text(errors="replace"),
    ):
        total += float(m.group(1))
        steps += int(m.group(2))
    return total, steps


def run_lmp(directory: Path) -> tuple[float, float]:
    """Run ``lmp -in deck.lmp`` in ``directory``; return its wall and CPU time [s]."""
    exe, env = lmp_executable()
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    subprocess.run(
        [exe, "-in", "deck.lmp", "-screen", "none", "-log", "log.lammps", "-nocite"],
        cwd=directory,
        env=env,
        check=True,
    )
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


def write_result(name: str, data: dict[str, Any], table: str, results: Path = RESULTS) -> None:
    """Write ``<results>/<name>.json`` and ``<results>/<name>.md`` (the Markdown table);
    ``results`` is bench/results unless a caller that is not a benchmark gives its own."""
    results.mkdir(parents=True, exist_ok=True)
    (results / f"{name}.json").write_text(json.dumps(data, indent=2, sort_keys=True) + "\n")
    (results / f"{name}.md").write_text(table)
    print(table)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--dt", type=float, default=2e-5, help="time step [s]")
    ap.add_argument("--duration", type=float, default=4.5, help="vibrated time [s]")
    ap.add_argument("--k", type=float, default=6.0)
    ap.add_argument("--name", default="engine", help="results/<name>.json and .md")
    args = ap.parse_args()

    scene = Scene.preset("paper").with_overrides(
        {
            "numerics.timestep": args.dt,
            "numerics.duration": args.duration,
            "particles.size_ratio": args.k,
        }
    )
    work = Path(tempfile.mkdtemp(prefix="vibroseg-bench-"))
    rows = []
    try:
        for rep in range(args.repeats):
            raw = work / f"raw{rep}"
            raw.mkdir()
            (raw / DECK_FILE).write_text(render_lammps(scene).text)
            write_data_file(make_initial_state(scene), raw / INITIAL_DATA_FILE)
            for variant in ("in_process", "raw_lmp") if rep % 2 == 0 else ("raw_lmp", "in_process"):
                if variant == "raw_lmp":
                    wall, cpu = run_lmp(raw)
                    loop, steps = loop_time(raw / "log.lammps")
                else:
                    start, cpu0 = time.perf_counter(), time.process_time()
                    run = run_scene(scene, work / f"inproc{rep}", progress=False)
                    wall, cpu = time.perf_counter() - start, time.process_time() - cpu0
                    loop, steps = loop_time(run.path / ENGINE_LOG_FILE)
                    assert steps == run.meta["n_steps"], (steps, run.meta["n_steps"])
                rows.append({"repeat": rep, "variant": variant, "wall_s": wall, "cpu_s": cpu,
                             "loop_s": loop, "steps": steps, "steps_per_s_wall": steps / wall,
                             "steps_per_s_cpu": steps / cpu})  # fmt: skip
                print(
                    f"repeat {rep} {variant:10s} wall {wall:7.2f} s  cpu {cpu:7.2f} s  "
                    f"loop {loop:7.2f} s  {steps / cpu:9.0f} steps per CPU-s",
                    flush=True,
                )
    finally:
        shutil.rmtree(work, ignore_errors=True)

    def med(variant: str, key: str) -> float:
        return statistics.median(r[key] for r in rows if r["variant"] == variant)

    def ratios(key: str) -> list[float]:
        inp = {r["repeat"]: r[key] for r in rows if r["variant"] == "in_process"}
        raw = {r["repeat"]: r[key] for r in rows if r["variant"] == "raw_lmp"}
        return [inp[i] / raw[i] for i in sorted(inp)]

    n = scene.numerics
    n_samples = int(n.duration * scene.vibration.frequency * n.samples_per_cycle) + 1
    data = {
        "machine": machine(),
        "scene": {"preset": "paper", "k": args.k, "timestep": args.dt, "duration": args.duration,
                  "settle_time": n.settle_time, "n_particles": scene.particles.n_small + 1,
                  "samples": n_samples},
        "rows": rows,
        **{f"ratio_{key}_in_process_over_raw": ratios(key) for key in ("wall_s", "cpu_s", "loop_s")},
        **{f"median_ratio_{key}": statistics.median(ratios(key))
           for key in ("wall_s", "cpu_s", "loop_s")},
        "note": "measured on a shared 2-core machine under load from other processes; ratios are "
        "of interleaved runs in one script run; CPU time (user + sys of the process) is the "
        "figure least disturbed by the load",
    }  # fmt: skip
    m = data["machine"]
    table = (
        f"In-process `vibroseg run` vs raw `lmp -in deck.lmp` on the identical deck: paper scene, "
        f"k = {args.k:g} ({scene.particles.n_small + 1} particles), dt = {args.dt:g} s, "
        f"{n.settle_time:g} s settle + {args.duration:g} s vibrated ({rows[0]['steps']:,} steps, "
        f"{n_samples} samples in-process), {args.repeats} interleaved repeats; {m['cpu_model']}, "
        f"nproc {m['nproc']}, load {m['load_average_1_5_15'][0]:.1f}, LAMMPS "
        f"{m['lammps_version']}, Python {m['python']}. Measured under load (shared machine).\n\n"
        "| | wall time | CPU time | LAMMPS loop time | steps per CPU-s |\n"
        "| --- | --- | --- | --- | --- |\n"
    )
    for variant, label in (
        ("raw_lmp", "raw `lmp` (median)"),
        ("in_process", "in-process (median)"),
    ):
        table += (
            f"| {label} | {med(variant, 'wall_s'):.2f} s | {med(variant, 'cpu_s'):.2f} s | "
            f"{med(variant, 'loop_s'):.2f} s | {med(variant, 'steps_per_s_cpu'):,.0f} |\n"
        )
    table += (
        f"| ratio in-process / raw (median of the {args.repeats} pairs) | "
        f"{data['median_ratio_wall_s']:.3f} | {data['median_ratio_cpu_s']:.3f} | "
        f"{data['median_ratio_loop_s']:.3f} | |\n"
    )
    write_result(args.name, data, table)


if __name__ == "__main__":
    main()
