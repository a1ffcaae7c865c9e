"""The words and numbers a study's README is written in (vibroseg.studies.publish): a
number, an interval over seeds, a Welch difference, a list of axis values, and the cells of
each k grouped by what they read as."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

#: A cell of a study (vibroseg.studies.publish.cells): counts, intervals, per-run values.
Cell = dict[str, Any]
#: How a cell is read against one small diameter [m]: "climbed", "sank", ...
Reading = Callable[[Cell, float], str]


def num(v: float, f: str = ".3g") -> str:
    return "–" if v is None or not math.isfinite(v) else format(v, f)


def ci_text(t: tuple, f: str = ".3g") -> str:
    mean, half, n = t
    if n == 0 or not math.isfinite(mean):
        return "–"
    if n == 1 or not math.isfinite(half):
        return f"{num(mean, f)} (one run)"
    return f"{num(mean, f)} [{num(mean - half, f)}, {num(mean + half, f)}]"


def diff_text(t: tuple, f: str = ".3g") -> str:
    d, half = t[0], t[1]
    if not math.isfinite(d):
        return "–"
    if not math.isfinite(half):
        return f"{num(d, f)} (no interval)"
    return f"{num(d, f)} ± {num(half, f)}"


def listing(vs: Sequence[float]) -> str:
    """Axis values as ``1.5, 3, 5`` (``none`` for an empty list)."""
    return ", ".join(format(v, "g") for v in vs) or "none"


def rows_by_k(ctx: dict) -> list[tuple[float, list[dict]]]:
    """The cells of each k, in order of the study's axis."""
    cells = ctx["cells"]
    return [
        (k, sorted((c for c in cells if c["k"] == k), key=lambda c: c["value"]))
        for k in sorted({c["k"] for c in cells})
    ]


def by_reading(row: list[dict], reading, d_small: float) -> dict[str, list[dict]]:
    out: dict[str, list[dict]] = {"climbed": [], "stayed": [], "undecided": []}
    for c in row:
        word = reading(c, d_small).split(" ")[0]
        if word in out:
            out[word].append(c)
    return out


def transition(row: list[dict], groups: dict, label: str, up: str, down: str) -> str:
    """Where the reading changes along the axis: between the last value read ``up`` and
    the first read ``down`` after it, when every ``up`` lies below every ``down``."""
    ups = [c["value"] for c in groups[up]]
    downs = [c["value"] for c in groups[down]]
    if not groups["climbed"]:
        return f"no {label} of the grid climbed."
    if not downs:
        return f"no {label} of the grid {down}: every decided cell {up}."
    if not ups:
        return f"no {label} of the grid {up}: every decided cell {down}."
    a, b = max(ups), min(downs)
    if a < b:
        between = [c["value"] for c in row if a < c["value"] < b]
        undecided = [c["value"] for c in groups["undecided"]]
        return (
            f"{up} at {label} = {listing(ups)}, {down} at {listing(downs)}"
            + (f", undecided at {listing(undecided)}" if undecided else "")
            + f": the change lies between {label} = {a:g} and {b:g}"
            + (f" (the cells between, {listing(between)}, are undecided)" if between else "")
            + "."
        )
    return (
        f"the readings do not change once along {label} ({up}: {listing(ups)}; "
        f"{down}: {listing(downs)})."
    )


def final_heights_agree(refs: list[dict]) -> tuple[list[float], list[float]]:
    """The values where the two starts' final heights do not differ significantly, and
    those where they do (cells with an interval only)."""
    known = [r for r in refs if math.isfinite(r["h_end"][1])]
    same = [r["value"] for r in known if abs(r["h_end"][0]) <= r["h_end"][1]]
    return same, [r["value"] for r in known if abs(r["h_end"][0]) > r["h_end"][1]]
