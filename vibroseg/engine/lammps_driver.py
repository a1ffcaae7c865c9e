"""The driver of a LAMMPS bed run: the deck's stages, the samples, the stability
checks, the restart points (vibroseg.engine.restart) and the checks of a run-length
rule (:class:`vibroseg.engine.base.StopRule`, handed over by the run stage). It talks
to LAMMPS only through :class:`vibroseg.engine.lammps.LammpsSession`."""

from __future__ import annotations

import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from vibroseg.constants import KIND_LARGE, WALL_FLOOR, WALL_LEFT, WALL_LID, WALL_RIGHT
from vibroseg.engine.base import SETTLE_CHECK_STEPS, EngineResult, StopDecision, StopRule
from vibroseg.engine.lammps_deck import Deck, stress_average_layout
from vibroseg.engine.restart import (
    FINAL_STEM,
    RestartPoint,
    checkpoint_stem,
    commit_checkpoint,
    restart_paths,
    write_state,
)
from vibroseg.engine.stability import check_sample
from vibroseg.errors import EngineError, UnstableRunError
from vibroseg.progress import SimProgress
from vibroseg.rundir import PROGRESS_EVERY_S, SampleRecorder, write_progress
from vibroseg.scene.model import Scene
from vibroseg.scene.schedule import Schedule

if TYPE_CHECKING:
    from vibroseg.engine.lammps import LammpsSession

_WALL_FIXES = (("floor", WALL_FLOOR), ("lid", WALL_LID), ("sides", None))


class Driver:
    """Runs the deck's stages, samples the production run, checks stability."""

    def __init__(
        self,
        scene: Scene,
        deck: Deck,
        schedule: Schedule,
        session: LammpsSession,
        result: EngineResult,
        progress: bool,
    ) -> None:
        self.scene, self.deck, self.schedule = scene, deck, schedule
        self.s, self.result, self.progress = session, result, progress
        self.n_expected = 0
        self.t0 = 0.0
        self.folder: Path | None = None
        self.checkpoint_every = 0.0
        self.restart: RestartPoint | None = None
        self.final_stem = FINAL_STEM
        self.stop_rule: StopRule[Any] | None = None
        self._stop_check: StopDecision | None = None  # the rule's last decision
        self._n_checks = 0
        self._rows: list[np.ndarray] = []  # trajectory rows of the samples so far

    def run(self) -> None:
        scene, s = self.scene, self.s
        s.commands(self.deck.setup)
        self.n_expected = s.natoms()
        dt = scene.numerics.timestep
        start_step = 0 if self.restart is None else self.restart.step
        settle = self.deck.settle_steps if self.restart is None else 0
        self._total = settle + self.deck.production_steps - start_step
        total_time = self._total * dt
        start = time.perf_counter()
        self._cpu_start = time.thread_time()
        self._beat = start
        with SimProgress(total_time, enabled=self.progress) as bar:
            if self.restart is None:
                self._init_recorder()
                self._settle(bar, start)
                s.commands(self.deck.vibrate)
                s.commands(self.deck.average)
                self._run(0, setup=True)
            else:
                self._resume()
            current = start_step
            samples = self.schedule.sample_steps
            samples = samples[samples >= 0] if self.restart is None else samples[samples > current]
            every = int(round(self.checkpoint_every / dt)) if self.checkpoint_every > 0 else 0
            checkpoints = set(range(every, self.deck.production_steps, every)) if every else set()
            sample_set = {int(x) for x in samples}
            stop_checks = self._stop_steps(current)
            stopped = False
            for step in sorted(sample_set | {c for c in checkpoints if c > current}):
                if step > current:
                    self._run(int(step - current), setup=False)
                    bar.update((step - current) * dt, self._rate(start))
                    current = int(step)
                if step in sample_set:
                    self._sample(current)
                    if step in stop_checks and self._stop_now(current):
                        stopped = True
                        break
                if step in checkpoints:
                    self._checkpoint(current)
            if not stopped and self.deck.production_steps > current:
                rest = self.deck.production_steps - current
                self._run(rest, setup=False)
                bar.update(rest * dt, self._rate(start))
                current = self.deck.production_steps
            self._write_point(self.final_stem, current)

    def _stop_steps(self, current: int) -> set[int]:
        """The sample steps after which the run-length rule is checked (the last sample
        at or before each check time), those after ``current``; the checks up to
        ``current`` (a resumed run) are replayed on the samples so far, so the next
        check sees the previous one as an uninterrupted run would."""
        if self.stop_rule is None:
            return set()
        dt = self.scene.numerics.timestep
        steps = self.schedule.sample_steps[self.schedule.sample_steps >= 0]
        at = np.searchsorted(steps * dt, self.stop_rule.check_times() + 1e-12)
        chosen = sorted({int(steps[i - 1]) for i in at if i > 0})
        for step in (c for c in chosen if c <= current):
            self._stop_now(step, upto=True)
        self.result.stop = self._stop_record(None)
        return {c for c in chosen if c > current}

    def _stop_now(self, step: int, *, upto: bool = False) -> bool:
        """Check the run-length rule on the samples up to ``step``; True to end the run."""
        assert self.stop_rule is not None
        rows = self._trajectory_so_far()
        if upto:
            rows = rows[np.asarray(self.result.recorder.step[: rows.shape[0]]) <= step]
        check = self.stop_rule.decide(rows, self._stop_check)
        self._stop_check = check
        self._n_checks += 1
        self.result.stop = self._stop_record(step if check.stop else None)
        return check.stop

    def _trajectory_so_far(self) -> np.ndarray:
        """The rule's rows (:meth:`StopRule.rows`) of the samples so far, built from the
        new samples only (stacking every position at each check cost about 5 % of a run)."""
        assert self.stop_rule is not None
        rec = self.result.recorder
        done = sum(r.shape[0] for r in self._rows)
        if len(rec) > done:
            self._rows.append(self.stop_rule.rows(rec, done))
        return np.concatenate(self._rows)

    def _stop_record(self, step: int | None) -> dict[str, Any]:
        assert self.stop_rule is not None
        return self.stop_rule.record(self._stop_check, step=step, n_checks=self._n_checks)

    def _settle(self, bar: SimProgress, start: float) -> None:
        dt = self.scene.numerics.timestep
        done = 0
        first = True
        while done < self.deck.settle_steps:
            n = min(SETTLE_CHECK_STEPS, self.deck.settle_steps - done)
            self._run(n, setup=first)
            first = False
            done += n
            self._check(t=(done - self.deck.settle_steps) * dt)
            bar.update(n * dt, self._rate(start))

    def _resume(self) -> None:
        """Continue from ``self.restart``: the vibrated floor's fixes are defined at
        step 0 (``fix wall/gran wiggle`` takes its time origin from the step at which
        it is defined, and a restart file does not store it), then the step count is
        set back to the restart's, the forces are rebuilt and replaced by the saved
        ones (a set-up evaluates the damping with full-step velocities; the run being
        continued used half-step ones)."""
        assert self.restart is not None
        if self.n_expected != self.result.recorder.radius.size:
            raise EngineError(
                f"the restart file holds {self.n_expected} particles, the samples "
                f"{self.result.recorder.radius.size}",
                deck=self.s.deck,
            )
        self.s.commands(self.deck.vibrate)  # reset_timestep 0, the wiggling floor
        self.s.command(f"reset_timestep {self.restart.step}")
        self.s.commands(self.deck.average)  # blocks restart at the next whole one
        self._run(0, setup=True)
        self.s.set_forces(self.restart.forces)

    def _write_point(self, stem: str, step: int, samples: dict | None = None) -> None:
        if self.folder is None:
            return
        forces = self.s.forces()
        self.s.write_restart(restart_paths(self.folder, stem)[0])
        write_state(self.folder, stem, step=step, forces=forces, samples=samples)

    def _checkpoint(self, step: int) -> None:
        """A restart point at ``step`` with the samples so far, committed by
        checkpoint.json. ``write_restart`` re-partitions the atoms, so the run goes
        on after a set-up with its own forces put back: what a resumed run does too."""
        if self.folder is None:
            return
        forces = self.s.forces()
        stem = checkpoint_stem(step)
        self._write_point(stem, step, samples=self.result.recorder.arrays())
        self._run(0, setup=True)
        self.s.set_forces(forces)
        commit_checkpoint(self.folder, stem, step=step, t=step * self.scene.numerics.timestep)

    def _rate(self, start: float) -> float:
        now = time.perf_counter()
        self.result.wall_time_s = now - start
        self.result.cpu_time_s = time.thread_time() - self._cpu_start
        if self.folder is not None and now - self._beat >= PROGRESS_EVERY_S:
            self._beat = now
            write_progress(
                self.folder,
                step=self.result.n_steps,
                total=self._total,
                steps_per_s=self.result.steps_per_s,
            )
        return self.result.steps_per_s

    def _run(self, n: int, *, setup: bool) -> None:
        cmd = f"run {n}" if setup else f"run {n} pre no post no"
        try:
            self.s.command(cmd)
        except EngineError as exc:
            # An engine error in the middle of time integration is the run blowing up
            # (atoms out of range, neighbour lists overflowing): report it as such.
            raise UnstableRunError("engine_error", str(exc).splitlines()[0]) from exc
        self.result.n_steps += n

    def _init_recorder(self) -> None:
        ids, _, _ = self.s.atoms()
        order = np.argsort(ids)
        radius = self.s.per_atom("radius")[order]
        mass = self.s.per_atom("rmass")[order]
        types = self.s.per_atom("type")[order]
        kind = np.where(types == 2, KIND_LARGE, 1).astype(np.int8)
        self.result.recorder = SampleRecorder(
            radius=radius, mass=mass, kind=kind, periodic_width=self.scene.periodic_width
        )

    def _state(self) -> dict[str, np.ndarray]:
        """The current state, particles in id order, contacts as recorder rows."""
        ids, x, v = self.s.atoms()
        n = self.n_expected
        if ids.size != n:
            raise UnstableRunError(
                "lost_particles", f"{n - ids.size} of {n} particles left the box"
            )
        X = np.empty((n, 2))
        V = np.empty((n, 2))
        X[ids], V[ids] = x, v
        frictional = self.scene.contact.friction > 0
        pairs = self.s.local_array("contacts", 6 if frictional else 4)
        atoms = self.s.local_array("contact_ids", 2).astype(np.int64) - 1
        c_i, c_j = [atoms[:, 0]], [atoms[:, 1]]
        # with friction the deck adds the tangential force (p1 p2) to the normal (fx fy)
        force = pairs[:, 2:4] + pairs[:, 4:6] if frictional else pairs[:, 2:4]
        c_f, c_b = [force], [pairs[:, 0:2]]
        for fix, code in _WALL_FIXES:
            if fix == "lid" and not self.scene.geometry.lid:
                continue
            if fix == "sides" and not self.scene.geometry.side_walls:
                continue
            arr = self.s.fix_atom_array(fix)
            touching = arr[:, 0] > 0
            who = ids[touching]
            point = arr[touching, 4:6]
            if code is None:  # side walls: left or right by the contact point
                partner = np.where(
                    point[:, 0] < self.scene.geometry.width / 2, WALL_LEFT, WALL_RIGHT
                )
            else:
                partner = np.full(who.size, code)
            c_i.append(who)
            c_j.append(partner)
            c_f.append(arr[touching, 1:3])
            c_b.append(X[who] - point)
        return {
            "x": X,
            "v": V,
            "c_i": np.concatenate(c_i),
            "c_j": np.concatenate(c_j),
            "c_f": np.concatenate(c_f),
            "c_b": np.concatenate(c_b),
        }

    def _floor_y(self, step: int) -> float:
        return self.scene.floor_motion.y(step * self.scene.numerics.timestep)

    def _check(
        self, *, t: float, state: dict[str, np.ndarray] | None = None, floor_y: float | None = None
    ) -> dict:
        state = state if state is not None else self._state()
        floor = floor_y if floor_y is not None else self.scene.floor_motion.rest
        deepest = check_sample(
            self.scene,
            t=t,
            n_expected=self.n_expected,
            radius=self.result.recorder.radius,
            mass=self.result.recorder.mass,
            floor_y=floor,
            **state,
        )
        self.result.max_overlap = max(self.result.max_overlap, deepest)
        return state

    def _sample(self, step: int) -> None:
        if self.scene.numerics.resync_forces and step > 0:
            self._run(0, setup=True)
        t = step * self.scene.numerics.timestep
        floor = self._floor_y(step)
        state = self._check(t=t, floor_y=floor)
        stress = self.s.global_vector("stress_sums", 6)
        self.result.recorder.add(t=t, step=step, floor_y=floor, engine_stress=stress, **state)
        if self.deck.average:
            self._read_average(step)

    def _read_average(self, step: int) -> None:
        """Record the engine's last whole block of the slab average (``numerics.
        stress_average_every``), read at the first sample after it ends: a block is a
        period and samples come at least twice a period, so none is overwritten unread."""
        lay = stress_average_layout(self.scene)
        end = step // lay["steps"] * lay["steps"]
        rec = self.result.recorder
        if end <= 0 or (rec.average_step and rec.average_step[-1] >= end):
            return
        if self.restart is not None and end - lay["steps"] < self.restart.step:
            return  # begun before the restart: LAMMPS kept no partial sums
        # fix ave/chunk's columns: slab centre, count, then the values
        arr = self.s.fix_global_array("stress_average", lay["n_slabs"], 1 + len(lay["columns"]))
        rec.add_average(step=end, values=arr[:, 1:], layout=lay)
