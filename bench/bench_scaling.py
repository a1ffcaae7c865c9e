"""Cost per simulated second against particle count and worker processes, and
the wall time of a campaign.

1. Particle count: the paper's bed widened so that it stays ~15 layers deep
   (geometry.width = 0.2 m x N / 300), N = 300, 3 000, 30 000 small discs, one
   k = 6 intruder, dt = 2e-5 s; a short settle + vibrated run each (the cost per
   step hardly depends on how long the run is). Also the paper's bed at the
   paper's dt = 1e-6 s, for the campaign estimate.
2. Workers: the same two runs through the campaign executor
   (:func:`vibroseg.campaign.executor.sweep`, spawned processes) with 1 and 2 workers,
   interleaved.
(Campaigns: bench_main_job.py times the quick one end to end, campaign_cost.py reads
what a finished one cost.)

Usage: python bench/bench_scaling.py [--counts 300,3000,30000] [--render-only]
"""

from __future__ import annotations

import argparse
import json
import shutil
import tempfile
import time
from pathlib import Path

from vibroseg.campaign import CampaignSpec
from vibroseg.campaign.executor import sweep
from vibroseg.run.execute import run_scene
from vibroseg.scene.model import Scene

from bench_engine import RESULTS, machine, write_result


def one_run(scene, out: Path) -> dict:
    start = time.perf_counter()
    run = run_scene(scene, out, progress=False)
    wall = time.perf_counter() - start
    n = scene.numerics
    sim = n.settle_time + n.duration
    particles = scene.particles.n_small + scene.particles.n_large
    return {
        "n_particles": particles,
        "width_m": scene.geometry.width,
        "timestep": n.timestep,
        "simulated_s": sim,
        "wall_s": wall,
        "steps": run.meta["n_steps"],
        "engine_wall_s": run.meta["wall_time_s"],
        "wall_per_simulated_s": wall / sim,
        "us_per_particle_step": 1e6 * run.meta["wall_time_s"] / run.meta["n_steps"] / particles,
        "steps_per_s": run.meta["steps_per_s"],
    }


def particle_scaling(counts: list[int], work: Path) -> list[dict]:
    rows = []
    for n in counts:
        scene = Scene.preset("paper").with_overrides(
            {
                "particles.n_small": n,
                "geometry.width": 0.2 * n / 300,
                "numerics.timestep": 2e-5,
                "numerics.settle_time": 0.2,
                "numerics.duration": 0.1,
            }
        )
        rows.append(one_run(scene, work / f"n{n}"))
        print(
            f"N = {n:6d}: {rows[-1]['wall_per_simulated_s']:8.1f} s per simulated s, "
            f"{rows[-1]['us_per_particle_step']:.3f} us per particle-step",
            flush=True,
        )
    paper = Scene.preset("paper").with_overrides(
        {"numerics.settle_time": 0.1, "numerics.duration": 0.1}
    )
    rows.append(one_run(paper, work / "paper_dt1e-6"))
    print(
        f"paper bed at dt = 1e-6 s: {rows[-1]['wall_per_simulated_s']:.1f} s per simulated s",
        flush=True,
    )
    return rows


def _sweep(work: Path, workers: int, tag: str) -> float:
    scene = Scene.preset("paper").with_overrides(
        {"numerics.timestep": 2e-5, "numerics.duration": 3.0}
    )
    spec = CampaignSpec(k=(6.0,), seeds=(1, 2), workers=workers)
    start = time.perf_counter()
    result = sweep(work / tag, spec, scene, progress=False)
    wall = time.perf_counter() - start
    assert result.n_run == 2, result.summary_line()
    return wall


def worker_scaling(work: Path, repeats: int) -> list[dict]:
    rows = []
    for rep in range(repeats):
        for workers in (1, 2) if rep % 2 == 0 else (2, 1):
            wall = _sweep(work, workers, f"w{workers}-r{rep}")
            rows.append({"repeat": rep, "workers": workers, "runs": 2, "wall_s": wall})
            print(f"workers = {workers}: 2 runs in {wall:.1f} s", flush=True)
    return rows


def render(data: dict) -> str:
    """The Markdown table of ``data`` (what :func:`main` measured)."""
    m = data["machine"]
    lines = [
        f"Cost per simulated second ({m['cpu_model']}, nproc {m['nproc']}, load "
        f"{m['load_average_1_5_15'][0]:.1f}, LAMMPS {m['lammps_version']}, Python {m['python']}). "
        "Wall time of `run_scene` (one process, one core) including set-up, sampling and "
        "writing, over settle + vibrated time.\n",
        "| particles | box width | dt | wall s per simulated s | µs per particle-step |",
        "| --- | --- | --- | --- | --- |",
    ]
    for r in data["particle_scaling"]:
        lines.append(
            f"| {r['n_particles']:,} | {r['width_m']:.3g} m | {r['timestep']:g} s | "
            f"{r['wall_per_simulated_s']:.1f} | {r['us_per_particle_step']:.3f} |"
        )
    lines += [
        "",
        "| workers | wall time for 2 runs (k = 6, dt = 2e-5 s, 3 s each) |",
        "| --- | --- |",
    ]
    for r in data["worker_scaling"]:
        lines.append(f"| {r['workers']} | {r['wall_s']:.1f} s |")
    speedup = data["worker_speedup_2_over_1"]
    lines.append(f"\nSpeed-up 2 workers over 1 (pairs): {', '.join(f'{s:.2f}' for s in speedup)}.")
    return "\n".join(lines) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--counts", default="300,3000,30000")
    ap.add_argument("--worker-repeats", type=int, default=2)
    ap.add_argument(
        "--render-only",
        action="store_true",
        help="rewrite results/scaling.md from results/scaling.json without measuring",
    )
    args = ap.parse_args()
    if args.render_only:
        data = json.loads((RESULTS / "scaling.json").read_text())
        for stale in ("quick_campaign", "paper_estimate"):  # measured elsewhere now
            data.pop(stale, None)
        write_result("scaling", data, render(data))
        return
    work = Path(tempfile.mkdtemp(prefix="vibroseg-bench-"))
    try:
        counts = particle_scaling([int(c) for c in args.counts.split(",")], work)
        workers = worker_scaling(work, args.worker_repeats)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    w1 = [r["wall_s"] for r in workers if r["workers"] == 1]
    w2 = [r["wall_s"] for r in workers if r["workers"] == 2]
    data = {
        "machine": machine(),
        "particle_scaling": counts,
        "worker_scaling": workers,
        "worker_speedup_2_over_1": [a / b for a, b in zip(w1, w2, strict=True)],
        "note": "the machine may have been shared: see the load average",
    }
    write_result("scaling", data, render(data))


if __name__ == "__main__":
    main()
