"""What LAMMPS restarts of the granular bed reproduce: writes docs/results/restarts.json.

Tiny bed (Scene.preset("tiny"), seed 1), real LAMMPS. Compared, sample by sample,
with the same seed's straight run of ``TOTAL`` seconds:

- ``extend``: ``FIRST`` s, then ``vibroseg extend`` to ``TOTAL`` (restart file +
  saved forces + the wiggle's time origin put back);
- ``extend_no_forces``: the same without putting the saved forces back (the set-up's
  forces, damping evaluated with full-step velocities);
- ``extend_wiggle_origin``: the same without resetting the step count before the
  wiggling floor is defined (the floor's motion restarts from phase 0);
- ``extend_friction``: ``extend`` with friction ``FRICTION`` (tangential history);
- ``extend_friction_floor``: the same, restarted at the sample with the most particles
  on the floor (the wall's tangential history);
- ``checkpointed``: the straight run with a checkpoint every second;
- ``resumed``: the checkpointed run killed after its checkpoint at ``FIRST`` s and
  resumed from it, against the checkpointed run.

Usage: python scripts/measure_restarts.py [OUT.json]
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np

from vibroseg.constants import WALL_FLOOR
from vibroseg.engine import lammps_driver
from vibroseg.run.execute import run_scene
from vibroseg.run.extend import extend_run
from vibroseg.rundir import RunDir
from vibroseg.scene.model import Scene

FIRST, TOTAL, CHECKPOINT = 2.0, 3.0, 1.0
FRICTION = 0.5
OUT = Path(__file__).resolve().parents[1] / "docs" / "results" / "restarts.json"


def scene(duration: float, friction: float = 0.0) -> Scene:
    return Scene.preset("tiny").with_overrides(
        {"numerics.duration": duration, "contact.friction": friction}
    )


def compare(a: RunDir, b: RunDir, since: float) -> dict:
    sa, sb = a.samples, b.samples
    assert np.array_equal(sa["step"], sb["step"]), "different sample steps"
    t = sa["t"]
    dx = np.abs(sa["x"] - sb["x"]).max(axis=(1, 2))
    after = t > since + 1e-12
    differ = np.flatnonzero(after & (dx > 0))
    out = {
        "samples": int(t.size),
        "identical_before": bool((dx[~after] == 0).all()),
        "bitwise_after": bool((dx[after] == 0).all()),
        "first_difference_after_s": float(t[differ[0]] - since) if differ.size else None,
        "first_difference_after_steps": int(sa["step"][differ[0]] - round(since / 2e-5))
        if differ.size
        else None,
    }
    for lag in (0.01, 0.05, 0.1, 0.25, 0.5, 1.0):
        i = np.flatnonzero(t >= since + lag - 1e-9)
        if i.size:
            out[f"max_dx_m_after_{round(lag * 1000)}ms"] = float(dx[i[0]])
    ya, yb = a.trajectory["intruder_y"].to_numpy(), b.trajectory["intruder_y"].to_numpy()
    out["mean_intruder_y_after_m"] = [float(ya[after].mean()), float(yb[after].mean())]
    return out


def floor_contacts(run: RunDir, t: float) -> int:
    s = run.samples
    i = int(np.argmin(np.abs(s["t"] - t)))
    return int((s["c_j"][s["c_ptr"][i] : s["c_ptr"][i + 1]] == WALL_FLOOR).sum())


def floor_contact_time(run: RunDir) -> float:
    """The sample time in (1 s, FIRST] with the most particles on the floor."""
    s = run.samples
    times = [t for t in s["t"] if 1.0 < t <= FIRST]
    best = max(times, key=lambda t: floor_contacts(run, t))
    return float(best)


def _killed_after_checkpoint(folder: str) -> None:
    run_scene(scene(TOTAL), folder, progress=False, checkpoint_every=CHECKPOINT)


def main(out: Path) -> None:
    results: dict = {"scene": "tiny, seed 1", "first_s": FIRST, "total_s": TOTAL}
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        straight = run_scene(scene(TOTAL), root / "straight", progress=False)
        run_scene(scene(FIRST), root / "first", progress=False)

        def extended(name: str) -> RunDir:
            shutil.copytree(root / "first", root / name)
            return extend_run(root / name, TOTAL)

        results["extend"] = compare(extended("extend"), straight, FIRST)

        orig_resume = lammps_driver.Driver._resume

        def no_forces(self):
            self.s.commands(self.deck.vibrate)
            self.s.command(f"reset_timestep {self.restart.step}")
            self._run(0, setup=True)

        lammps_driver.Driver._resume = no_forces
        results["extend_no_forces"] = compare(extended("no_forces"), straight, FIRST)

        def wiggle_origin(self):
            self.s.commands(self.deck.vibrate.replace("reset_timestep  0", ""))
            self._run(0, setup=True)
            self.s.set_forces(self.restart.forces)

        lammps_driver.Driver._resume = wiggle_origin
        results["extend_wiggle_origin"] = compare(extended("wiggle"), straight, FIRST)
        lammps_driver.Driver._resume = orig_resume

        # with friction: tangential contact history (pair granular, wall/gran)
        fr_straight = run_scene(scene(TOTAL, FRICTION), root / "fr_straight", progress=False)
        run_scene(scene(FIRST, FRICTION), root / "fr", progress=False)
        fr = extend_run(root / "fr", TOTAL)
        results["extend_friction"] = {"friction": FRICTION, **compare(fr, fr_straight, FIRST)}
        # ... restarted while particles touch the floor (wall/gran's tangential history)
        t0 = floor_contact_time(fr_straight)
        run_scene(scene(t0, FRICTION), root / "fr_floor", progress=False)
        fr_floor = extend_run(root / "fr_floor", TOTAL)
        results["extend_friction_floor"] = {
            "friction": FRICTION,
            "restart_t": t0,
            "floor_contacts_at_restart": floor_contacts(fr_straight, t0),
            **compare(fr_floor, fr_straight, t0),
        }

        ck = run_scene(scene(TOTAL), root / "ck", progress=False, checkpoint_every=CHECKPOINT)
        results["checkpointed"] = compare(ck, straight, CHECKPOINT)

        # a run killed (SIGKILL) after its checkpoint at FIRST s, then resumed
        folder = root / "killed"
        proc = multiprocessing.get_context("spawn").Process(
            target=_killed_after_checkpoint, args=(str(folder),)
        )
        proc.start()
        target = int(round(FIRST / scene(TOTAL).numerics.timestep))
        while proc.is_alive():
            try:
                if json.loads((folder / "checkpoint.json").read_text())["step"] >= target:
                    proc.kill()
                    break
            except (OSError, ValueError, KeyError):
                pass
            time.sleep(0.002)
        proc.join()
        killed_at = json.loads((folder / "checkpoint.json").read_text())["t"]
        status = RunDir.read_meta(folder)["status"]
        resumed = run_scene(
            scene(TOTAL), folder, progress=False, checkpoint_every=CHECKPOINT, resume=True
        )
        results["resumed"] = {
            "killed_with_status": status,
            "checkpoint_t": killed_at,
            "resumed": resumed.meta.get("resumed"),
            **compare(resumed, ck, killed_at),
        }
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(results, indent=2) + "\n")
    print(json.dumps(results, indent=2))


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", nargs="?", type=Path, default=OUT,
                    help="the record [default: docs/results/restarts.json]")  # fmt: skip
    main(ap.parse_args().out)
