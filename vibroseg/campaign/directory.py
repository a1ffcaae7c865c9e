"""The campaign directory and its one handle, :class:`Campaign`.

A campaign directory holds (docs/campaigns.md)::

    campaign.json   the spec, the scene, vibroseg and engine versions
    index.json      (k, seed) -> run id and directory
    summary.csv     one row per run (SUMMARY_COLUMNS), rewritten atomically
    runs/k<k>-s<seed>-<run id>/   one run directory each (vibroseg.rundir.RunDir)

and, after the fit, verification and report, ``alpha_fit.json``, ``verify.csv``,
``verify.md``, ``report.md`` and the figures. :class:`Campaign` is the only code
that opens these files (after signac's ``Project``/``Job``: file names as class
attributes, documents loaded when first asked for); every run is read through
:class:`~vibroseg.rundir.RunDir`.
"""

from __future__ import annotations

import csv
import io
import json
import math
import re
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from vibroseg import __version__
from vibroseg.campaign import axes as _axes
from vibroseg.campaign.spec import CampaignSpec, RunTask
from vibroseg.constants import REASON_WORKER_DIED
from vibroseg.errors import ConfigError, VibrosegError
from vibroseg.records import AlphaStatus, RunState, RunStatus
from vibroseg.rundir import RunDir
from vibroseg.scene.model import Scene
from vibroseg.storage import atomic_write_json, atomic_write_text, jsonable

CAMPAIGN_SCHEMA = 1
SUMMARY_COLUMNS = (
    "k",
    "seed",
    "run_id",
    "role",
    "status",
    "reason",
    "rise_status",
    "U",
    "U_err",
    "dpdy",
    "F_p",
    "F_d",
    "alpha",
    "alpha_status",
    "h_start",
    "h_end",
    "h_max",
    "wall_time_s",
    "cpu_time_s",
    "steps_per_s",
    "dir",
)


class Campaign:
    """The one handle on a campaign directory ``path``: spec, scene, runs by role,
    summary, and the fit and verification records."""

    CAMPAIGN_FILE = "campaign.json"
    INDEX_FILE = "index.json"
    SUMMARY_FILE = "summary.csv"
    RUNS_DIR = "runs"
    ALPHA_FIT_FILE = "alpha_fit.json"
    VERIFY_CSV = "verify.csv"
    VERIFY_MD = "verify.md"
    REPORT_FILE = "report.md"
    FIG_RISE_CURVES = "fig3_rise_curves.png"
    FIG_RISE_WINDOW = "fig4_rise_window.png"
    FIG_ALPHA = "fig6_alpha.png"
    FIG_SPEED = "rise_speed.png"

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self._record: dict[str, Any] | None = None
        self._where: dict[str, Any] = {}

    # ------------------------------------------------------------- groups
    @property
    def where(self) -> dict[str, Any]:
        """The axis values this handle is restricted to (empty: the whole campaign)."""
        return dict(self._where)

    def groups(self) -> list[dict[str, Any]]:
        """One ``{axis: value}`` per combination of the axes' values (``[{}]`` without axes)."""
        return self.spec.points()

    def group(self, values: dict[str, Any]) -> Campaign:
        """A handle on the runs at the axis ``values`` only: its summary holds only them,
        and its outputs (alpha_fit.json, verify.*) carry the group's tag in their names
        (``alpha_fit-density_large2500.json``), so a per-group fit or verification is
        the same code as a whole-campaign one."""
        view = Campaign(self.path)
        view._record, view._where = self._record, dict(values)
        return view

    def file_name(self, name: str) -> str:
        """``name`` of a campaign output, tagged with the group's values in a group handle."""
        if not self._where:
            return name
        stem, dot, ext = name.rpartition(".")
        return f"{stem}-{_axes.tag(self._where, self._where)}{dot}{ext}"

    def __repr__(self) -> str:
        return f"Campaign({str(self.path)!r})"

    # ------------------------------------------------------------- campaign.json
    @property
    def record(self) -> dict[str, Any]:
        """``campaign.json`` (loaded once); ConfigError when there is none."""
        if self._record is None:
            path = self.path / self.CAMPAIGN_FILE
            if not path.is_file():
                raise ConfigError(
                    f"{self.path} is not a campaign directory (no {self.CAMPAIGN_FILE}); "
                    "sweep it first"
                )
            self._record = json.loads(path.read_text())
        return self._record

    @property
    def spec(self) -> CampaignSpec:
        spec = dict(self.record["spec"])
        for key in ("k", "seeds", "verify_k"):
            spec[key] = tuple(spec.get(key) or ())
        spec["vary"] = {k: tuple(v) for k, v in (spec.get("vary") or {}).items()}
        return CampaignSpec(**spec)

    @property
    def scene(self) -> Scene:
        return Scene.from_dict(self.record["scene"])

    @property
    def axes(self) -> list[str]:
        """The keys of the campaign's axes besides k (``[campaign.vary]``, ``vary``);
        none for a directory without campaign.json (a summary written by hand)."""
        return list(self._vary())

    @property
    def axis_columns(self) -> list[str]:
        """The summary columns of the axes: each key, and the scene key a derived one sets."""
        return _axes.columns(self._vary())

    def _vary(self) -> dict[str, Any]:
        if self._record is None and not (self.path / self.CAMPAIGN_FILE).is_file():
            return {}
        return self.record["spec"].get("vary") or {}

    @property
    def summary_columns(self) -> list[str]:
        """``SUMMARY_COLUMNS`` with the axis columns after ``seed``."""
        cols = list(SUMMARY_COLUMNS)
        at = cols.index("seed") + 1
        return cols[:at] + self.axis_columns + cols[at:]

    def write_record(self, spec: CampaignSpec, scene: Scene, info: dict[str, Any]) -> None:
        """Write ``campaign.json`` (and ``runs/``), merging k into an existing record;
        a different scene (other than k and the seed) is refused."""
        path = self.path / self.CAMPAIGN_FILE
        record: dict[str, Any] = {
            "schema": CAMPAIGN_SCHEMA,
            "spec": spec.to_dict(),
            "scene": scene.to_dict(),
            "scene_hash": scene.scene_hash(),
            "vibroseg_version": __version__,
            "engine": {"name": info.get("name"), "version": info.get("version")},
        }
        if path.is_file():
            old = json.loads(path.read_text())
            if _base(Scene.from_dict(old["scene"])) != _base(scene):
                raise ConfigError(
                    f"{self.path} holds a campaign with a different scene (hash "
                    f"{old['scene_hash']}); use a new directory, or the same scene"
                )
            record["spec"]["k"] = sorted(set(old["spec"]["k"]) | set(spec.k))
            record["spec"]["verify_k"] = sorted(
                set(old["spec"].get("verify_k", [])) | set(spec.verify_k)
            )
            old_vary = old["spec"].get("vary") or {}
            if set(old_vary) != set(spec.vary):
                raise ConfigError(
                    f"{self.path} holds a campaign over the axes "
                    f"{', '.join(old_vary) or 'k only'}; this one varies "
                    f"{', '.join(spec.vary) or 'k only'}: use a new directory",
                    parameter="vary",
                )
            record["spec"]["vary"] = {
                key: sorted(set(old_vary[key]) | set(values), key=_sort_key)
                for key, values in spec.vary.items()
            }
        (self.path / self.RUNS_DIR).mkdir(parents=True, exist_ok=True)
        atomic_write_json(path, record)
        self._record = None

    # ------------------------------------------------------------- index.json
    @property
    def index(self) -> dict[str, dict[str, Any]]:
        """``"k,seed[;axis=value...]"`` -> ``{k, seed, run_id, dir, roles[, values]}``
        (``values``: the run's axis values, :attr:`RunTask.values`); empty when there is none."""
        path = self.path / self.INDEX_FILE
        return json.loads(path.read_text())["runs"] if path.is_file() else {}

    def update_index(self, tasks: list[RunTask]) -> dict[str, dict[str, Any]]:
        """Add ``tasks`` to ``index.json`` (a run seen again keeps its other roles); return it."""
        index = self.index
        for t in tasks:
            key = t.key
            old = index.get(key, {})
            roles = (
                sorted(set(old.get("roles", [])) | set(t.roles))
                if old.get("run_id") == t.run_id
                else list(t.roles)
            )
            index[key] = {
                "k": t.k,
                "seed": t.seed,
                "run_id": t.run_id,
                "dir": f"{self.RUNS_DIR}/{t.dirname}",
                "roles": roles,
                **({"values": dict(t.values)} if t.values else {}),
            }
        atomic_write_json(self.path / self.INDEX_FILE, {"schema": CAMPAIGN_SCHEMA, "runs": index})
        return index

    def run_path(self, task_or_dir: RunTask | str) -> Path:
        """The run directory of a task, or of a summary row's ``dir``."""
        if isinstance(task_or_dir, RunTask):
            return self.path / self.RUNS_DIR / task_or_dir.dirname
        return self.path / task_or_dir

    def run_dirs(self) -> list[Path]:
        """Every run directory under ``runs/``, indexed or not (sorted by name)."""
        runs = self.path / self.RUNS_DIR
        return sorted(p for p in runs.iterdir() if p.is_dir()) if runs.is_dir() else []

    def run(self, row: Any, *, require_complete: bool = False) -> RunDir:
        """The run of a summary or index row (anything with a ``dir`` entry)."""
        return RunDir(self.run_path(row["dir"]), require_complete=require_complete)

    # ------------------------------------------------------------- summary.csv
    def write_summary(
        self, index: dict[str, dict[str, Any]] | None = None, notes: dict[str, str] | None = None
    ) -> list[dict[str, Any]]:
        """Rewrite ``summary.csv`` (atomically) from the run directories; return its rows."""
        index = self.index if index is None else index
        notes = notes or {}
        rows = [self.run_row(e, notes.get(e["run_id"])) for e in index.values()]
        axes = self.axis_columns
        rows.sort(key=lambda r: (r["k"], *(_sort_key(r.get(a)) for a in axes), r["seed"]))
        columns = self.summary_columns
        buf = io.StringIO()
        writer = csv.DictWriter(buf, fieldnames=columns, lineterminator="\n")
        writer.writeheader()
        for r in rows:
            writer.writerow({c: _cell(r.get(c)) for c in columns})
        atomic_write_text(self.path / self.SUMMARY_FILE, buf.getvalue())
        return rows

    def run_row(self, entry: dict[str, Any], note: str | None = None) -> dict[str, Any]:
        """One summary row (SUMMARY_COLUMNS) of the run ``entry`` from ``index.json``."""
        path = self.run_path(entry["dir"])
        row: dict[str, Any] = dict.fromkeys(SUMMARY_COLUMNS)
        row.update(
            k=entry["k"],
            seed=entry["seed"],
            run_id=entry["run_id"],
            role="+".join(entry["roles"]),
            dir=entry["dir"],
            status=RunStatus.MISSING,
        )
        row.update(entry.get("values") or {})
        meta = RunDir.read_meta(path)
        if meta is None:
            return row
        rise = meta.get("rise") or {}
        row.update(
            status=meta.get("status"),
            reason=meta.get("reason"),
            wall_time_s=meta.get("wall_time_s"),
            cpu_time_s=meta.get("cpu_time_s"),
            steps_per_s=meta.get("steps_per_s"),
            rise_status=rise.get("status"),
            U=rise.get("speed"),
            U_err=rise.get("speed_err"),
            h_start=rise.get("h_start"),
            h_end=rise.get("h_end"),
            h_max=rise.get("h_max"),
        )
        if row["status"] == RunStatus.COMPLETE and not (path / RunDir.SAMPLES_FILE).is_file():
            row["status"] = RunStatus.FAILED
        if note and note.startswith(REASON_WORKER_DIED) and row["status"] == RunStatus.RUNNING:
            row["status"] = RunStatus.FAILED  # its worker was killed mid-run: nothing runs it now
        if row["status"] == RunStatus.COMPLETE:
            if (forces := RunDir.read_forces(path)) is not None:
                row.update(
                    alpha_status=forces.status,
                    U=forces.rise.U,
                    U_err=forces.rise.U_err,
                    dpdy=forces.gradient.dpdy,
                    F_p=forces.forces.F_p,
                    F_d=forces.forces.F_d,
                    alpha=forces.alpha,
                )
            else:
                row.update(alpha_status=AlphaStatus.NOT_ANALYSED, reason=note)
        elif note and not row["reason"]:
            row["reason"] = note
        return row

    def summary(self, *, role: str | None = None) -> pd.DataFrame:
        """``summary.csv`` as a DataFrame (numbers as floats, blanks as NaN),
        optionally only the runs with ``role``."""
        path = self.path / self.SUMMARY_FILE
        if not path.is_file():
            raise ConfigError(f"{self.path} has no {self.SUMMARY_FILE}; sweep it first")
        df = pd.read_csv(
            path,
            # run ids and directory names are text even when they look like numbers
            dtype={
                "reason": str,
                "status": str,
                "alpha_status": str,
                "role": str,
                "run_id": str,
                "dir": str,
            },  # fmt: skip
        )
        if role is not None:
            df = df[df["role"].fillna("").str.split("+").apply(lambda rs: role in rs)]
        for key, value in self._where.items():
            df = df[_matches(df[key], value)] if key in df else df.iloc[0:0]
        return df.reset_index(drop=True)

    def complete_runs(self, *, role: str | None = None) -> pd.DataFrame:
        """The summary rows of the complete runs (optionally with ``role``)."""
        df = self.summary(role=role)
        return df[df["status"] == RunStatus.COMPLETE]

    # ------------------------------------------------------------- outputs
    @property
    def alpha_fit(self) -> dict[str, Any] | None:
        """``alpha_fit.json`` as written (whatever its status), or None."""
        try:
            return json.loads((self.path / self.file_name(self.ALPHA_FIT_FILE)).read_text())
        except (OSError, ValueError):
            return None

    def write_alpha_fit(self, record: dict[str, Any]) -> Path:
        path = self.path / self.file_name(self.ALPHA_FIT_FILE)
        atomic_write_json(path, jsonable(record))
        return path

    def read_text(self, name: str) -> str | None:
        """The text of one of the campaign's outputs (``VERIFY_MD``, ...), or None."""
        path = self.path / self.file_name(name)
        return path.read_text() if path.is_file() else None

    def write_text(self, name: str, text: str) -> Path:
        path = self.path / self.file_name(name)
        atomic_write_text(path, text)
        return path


def _base(scene: Scene) -> Scene:
    """``scene`` with the size ratio and seed, which vary per run, set to fixed values."""
    return replace(
        scene,
        particles=replace(scene.particles, size_ratio=6.0),
        # a longer duration is the same campaign: its runs are extended (docs/long-runs.md)
        numerics=replace(scene.numerics, seed=1, duration=1.0),
    )


def _matches(column: pd.Series, value: Any) -> pd.Series:
    """Rows of ``column`` (as read from summary.csv) equal to an axis ``value``."""
    if isinstance(value, int | float) and not isinstance(value, bool):
        num = pd.to_numeric(column, errors="coerce")
        return pd.Series(np.isclose(num, float(value), rtol=1e-9, atol=0.0), index=column.index)
    return column.astype(str) == str(value)


def _sort_key(value: Any) -> tuple[int, Any]:
    """Numbers before other values, each in order (a column may mix them)."""
    if isinstance(value, int | float) and not isinstance(value, bool):
        return (0, value)
    return (1, str(value))


def run_state(run_dir: Path) -> RunState:
    """``done`` (complete and analysed), ``analyze`` (complete, forces.json
    missing or invalid), ``unstable`` (kept), ``resume`` (cut off after a
    checkpoint) or ``run`` (missing or cut off)."""
    try:
        rd = RunDir(run_dir, require_complete=False)
    except VibrosegError:
        return RunState.RUN
    if rd.is_complete:
        return RunState.DONE if rd.has_forces else RunState.ANALYZE
    if rd.status == RunStatus.UNSTABLE:
        return RunState.UNSTABLE
    return RunState.RESUME if RunDir.read_checkpoint(run_dir) is not None else RunState.RUN


def _cell(value: Any) -> Any:
    if value is None:
        return ""
    if isinstance(value, float):
        return "" if not math.isfinite(value) else f"{value:.9g}"
    return re.sub(r"\s+", " ", str(value)) if isinstance(value, str) else value
