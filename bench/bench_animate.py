"""How fast ``vibroseg animate`` renders (not a test).

Builds a synthetic run directory of the paper's bed (k = 6, 300 small discs) for 10 s
of vibration at 8 samples per cycle (2 388 samples; random-walk motion: the cost does
not depend on the physics), pins this process to one core (ffmpeg, its child, inherits
the affinity) and times :func:`vibroseg.viz.animate.animate_run` end to end into an
mp4 (drawing, encoding, the atomic rename). The baseline, in the same script run, is
the straightforward renderer: a new figure per frame with one ``Circle`` patch per disc
(a ``PatchCollection``), drawn by the same Agg canvas, timed over the first
``BASELINE_FRAMES`` frames (no encoding: it only makes the baseline look better).

Writes bench/results/animate.json and animate.md. Run: ``python bench/bench_animate.py``
(``--quick``: 2 s of vibration).
"""

from __future__ import annotations

import json
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from vibroseg.constants import RUN_SCHEMA
from vibroseg.records import RunStatus
from vibroseg.rundir import SampleRecorder
from vibroseg.scene.model import Scene
from vibroseg.storage import atomic_write_json
from vibroseg.viz.animate import animate_run
from vibroseg.viz.bed import INTRUDER_COLOUR, SMALL_COLOUR

RESULTS = Path(__file__).parent / "results"
BASELINE_FRAMES = 60
LIMIT_S = 60.0


def synthetic_run(folder: Path, duration: float) -> Scene:
    scene = Scene.preset("paper").with_overrides(
        {"particles.size_ratio": 6.0, "numerics.duration": duration}
    )
    rng = np.random.default_rng(1)
    n = scene.particles.n_small + 1
    d = scene.particles.d_small
    radius = np.full(n, d / 2)
    radius[0] = scene.d_large / 2
    kind = np.ones(n, np.int8)
    kind[0] = 0
    mass = np.pi * radius**2 * 2500.0
    rec = SampleRecorder(radius=radius, mass=mass, kind=kind, periodic_width=scene.geometry.width)
    x = np.column_stack([rng.uniform(0, 0.2, n), rng.uniform(0.0, 0.15, n)])
    spc = scene.numerics.samples_per_cycle
    n_samples = int(round(duration / scene.period * spc)) + 1
    for i in range(n_samples):
        t = i * scene.period / spc
        v = rng.normal(0, 0.3, (n, 2))
        x = x + v * scene.period / spc * 0.1
        x[:, 1] = np.clip(x[:, 1], 0.005, 0.5)
        nc = 400
        ci = rng.integers(0, n, nc)
        rec.add(
            t=t,
            step=i * 100,
            floor_y=scene.floor_motion.y(t),
            x=x,
            v=v,
            c_i=ci,
            c_j=rng.integers(-1, n, nc),
            c_f=rng.normal(0, 5, (nc, 2)),
            c_b=rng.normal(0, 0.005, (nc, 2)),
        )
    rec.write(folder)
    atomic_write_json(
        folder / "meta.json",
        {
            "schema": RUN_SCHEMA,
            "status": RunStatus.COMPLETE,
            "scene": scene.to_dict(),
            "engine": {"name": "synthetic"},
        },
    )
    return scene


def baseline(samples: dict[str, np.ndarray], scene: Scene, frames: int) -> tuple[float, float]:
    """Wall and CPU seconds per frame of a fresh figure with Circle patches per frame."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.collections import PatchCollection
    from matplotlib.figure import Figure
    from matplotlib.patches import Circle

    start, cpu = time.perf_counter(), time.process_time()
    for i in range(frames):
        fig = Figure(figsize=(3.2, 8.8), dpi=100)
        canvas = FigureCanvasAgg(fig)
        ax = fig.add_subplot()
        ax.set_xlim(0, scene.geometry.width)
        ax.set_ylim(-0.02, scene.geometry.height)
        ax.set_aspect("equal")
        circles = [Circle(xy, r) for xy, r in zip(samples["x"][i], samples["radius"], strict=True)]
        colours = [INTRUDER_COLOUR if k == 0 else SMALL_COLOUR for k in samples["kind"]]
        ax.add_collection(PatchCollection(circles, facecolors=colours, edgecolors="0.25"))
        ax.axhline(samples["floor_y"][i], color="k")
        ax.set_title(f"t = {samples['t'][i]:.3f} s")
        canvas.draw()
        np.asarray(canvas.buffer_rgba())[..., :3].copy()
    return (time.perf_counter() - start) / frames, (time.process_time() - cpu) / frames


def main() -> None:
    quick = "--quick" in sys.argv
    duration = 2.0 if quick else 10.0
    os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
    with tempfile.TemporaryDirectory() as tmp:
        run = Path(tmp) / "run"
        run.mkdir()
        scene = synthetic_run(run, duration)
        with np.load(run / "samples.npz") as z:
            samples = {k: z[k] for k in z.files}
        n = samples["t"].size
        cpu0 = time.process_time()
        t0 = time.perf_counter()
        animate_run(run, Path(tmp) / "bed.mp4", progress=False)
        wall = time.perf_counter() - t0
        children = os.times()
        cpu = time.process_time() - cpu0
        size = (Path(tmp) / "bed.mp4").stat().st_size
        base, base_cpu = baseline(samples, scene, min(BASELINE_FRAMES, n))
    ours = wall / n
    ffmpeg_cpu = children.children_user + children.children_system
    total_cpu = cpu + ffmpeg_cpu
    result = {
        "duration_s": duration,
        "samples_per_cycle": scene.numerics.samples_per_cycle,
        "frames": n,
        "wall_s": wall,
        "python_cpu_s": cpu,
        "ffmpeg_cpu_s": ffmpeg_cpu,
        "total_cpu_s": total_cpu,
        "baseline_cpu_s_per_frame": base_cpu,
        "ours_drawing_cpu_s_per_frame": cpu / n,
        "cpu_speedup_vs_baseline": base_cpu / (cpu / n),
        "frames_per_s": n / wall,
        "baseline_s_per_frame": base,
        "ours_s_per_frame": ours,
        "speedup_vs_baseline": base / ours,
        "baseline_extrapolated_wall_s": base * n,
        "mp4_bytes": size,
        "limit_s": LIMIT_S,
        "within_limit": wall < LIMIT_S,
        "cpu_within_limit": total_cpu < LIMIT_S,
        "machine": {
            "cores_used": 1,
            "nproc": os.cpu_count(),
            "loadavg": os.getloadavg(),
            "python": platform.python_version(),
        },
    }
    RESULTS.mkdir(exist_ok=True)
    name = "animate_quick" if quick else "animate"
    (RESULTS / f"{name}.json").write_text(json.dumps(result, indent=2) + "\n")
    md = (
        "| frames | wall [s] | CPU: drawing + ffmpeg [s] | baseline CPU s/frame | "
        "ours CPU s/frame (drawing) | CPU speed-up | wall speed-up |\n"
        "|---|---|---|---|---|---|---|\n"
        f"| {n} | {wall:.1f} | {cpu:.1f} + {ffmpeg_cpu:.1f} = {total_cpu:.1f} | "
        f"{base_cpu:.4f} | {cpu / n:.4f} | {base_cpu / (cpu / n):.1f}x | {base / ours:.1f}x |\n\n"
        f"One core (this process and ffmpeg pinned to it), load average "
        f"{os.getloadavg()[0]:.2f} on {os.cpu_count()} cores. The limit is {LIMIT_S:g} s: "
        f"wall {'within' if wall < LIMIT_S else 'OVER'}, CPU "
        f"{'within' if total_cpu < LIMIT_S else 'OVER'}. The baseline's wall speed-up "
        "includes no encoding for the baseline.\n"
    )
    (RESULTS / f"{name}.md").write_text(md)
    print(md)


if __name__ == "__main__":
    main()
