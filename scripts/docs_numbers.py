"""One number, one source: check (and refresh) every measured figure the docs quote.

Two forms, both invisible in rendered Markdown:

``<!-- src: PATH#KEY -->`` after a figure, before any other number on its line
    The figure is the last number before the marker. ``PATH`` is a results
    file (JSON or CSV) relative to the repository root; ``KEY`` selects one value:

    - JSON: a dotted path, list items by index: ``paper_estimate.cpu_hours``,
      ``rows.0.wall_s``;
    - CSV: ``col=value,col=value:column`` picks the one row matching every condition and
      reads ``column``: ``setting=reference,metric=U:mean``.

    A conversion may follow the key: ``*100`` (a fraction quoted in %), ``/60``, ``/3600``
    (seconds quoted in minutes, hours), ``/1e6``.

``<!-- include: PATH -->`` ... ``<!-- /include -->``
    The lines between are the file's text, verbatim (a table a bench script wrote).
    ``python scripts/docs_numbers.py --write [FILE ...]`` refreshes them.

Rounding rule: a figure written with d decimals matches its source value v when
``|figure - v| <= 0.5 * 10**-d`` (it is v rounded to the digits shown; integers d = 0,
and an integer's trailing zeros are not significant: ``16 750`` is v to the nearest 10;
``1.2e-5`` counts its decimals in the mantissa). Thousands separators (``26,764``,
``16 750``) and the Unicode minus are read as such.

A figure of a measured kind (a cost, a wall or CPU time, a throughput, a speed-up, a
ratio: see ``MEASURED``) outside a fenced code block must carry a marker. Settings
(``dt = 1e-5 s``, ``8 s of vibration``) are not measured and need none.

``python scripts/docs_numbers.py`` lists every problem (exit 1 if any);
``tests/test_docs_numbers.py`` runs the same checks.
"""

from __future__ import annotations

import argparse
import csv
import json
import re
import sys
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: The files whose figures are checked.
DOC_GLOBS = ("README.md", "bench/README.md", "docs/*.md", "docs/api/*.md")
#: Where a source may live: results written by a command or a script, never typed.
SOURCE_DIRS = ("bench/results/", "docs/results/", "docs/figures/")

NUMBER = r"[−-]?\d+(?:(?:,|\u202f| )\d{3}(?!\d))*(?:\.\d+)?(?:[eE][−-]?\d+)?"
_NUMBER_RE = re.compile(rf"(?<![\w.]){NUMBER}")
_SRC_RE = re.compile(
    r"<!--\s*src:\s*(?P<path>[^#\s]+)#(?P<key>[^*/\s]+)(?P<conv>[*/][\d.e+-]+)?\s*-->"
)
_INCLUDE_RE = re.compile(r"<!--\s*include:\s*(?P<path>\S+)\s*-->")
_END_INCLUDE = "<!-- /include -->"
_UNIT = (
    r"(?:CPU-hours?|CPU-minutes?|CPU-s\b|CPU seconds|CPU time|core-hours?"
    r"|(?:s|min|minutes|h|hours?) (?:of )?(?:wall|one core|CPU)"
    r"|steps/s|steps per (?:CPU-)?s\b|µs/step|µs per|contacts/s|[kM] contacts/s"
    r"|(?:wall )?s per simulated s"
    r"|[×x] (?:faster|cheaper|a per-contact)"
    r"|s wall|h wall|min wall)"
)
#: Phrases that make a figure a measured one: a number followed by a cost unit, or a
#: number right after a word that introduces a measurement.
MEASURED = (
    re.compile(rf"(?P<num>{NUMBER})\s*{_UNIT}"),
    re.compile(
        rf"(?:(?:CPU|wall|time|loop-time|cost) ratio|speed-up(?: of)?|took|measured:?|costs?|in all:?)\s+(?:about |≈ ?|~)?(?P<num>{NUMBER})(?!\s*(?:steps|seeds|runs|workers|cores|processes|k\b))"
    ),
)


@dataclass(frozen=True)
class Problem:
    file: str
    line: int
    text: str

    def __str__(self) -> str:
        return f"{self.file}:{self.line}: {self.text}"


def parse_number(text: str) -> tuple[float, int]:
    """The value of a written figure and its decimals (the rounding unit is 10**-d)."""
    t = text.replace("−", "-").replace(",", "").replace("\u202f", "").replace(" ", "")
    mantissa, _, exponent = t.lower().partition("e")
    whole, _, fraction = mantissa.partition(".")
    decimals = len(fraction)
    if not fraction and whole.strip("-") != "0":  # 16750: the trailing zero is not significant
        decimals = -(len(whole) - len(whole.rstrip("0")))
    if exponent:
        decimals -= int(exponent)
    return float(t), decimals


def lookup(path: str, key: str) -> float:
    """The value ``key`` selects in the results file ``path`` (module docstring)."""
    if not path.startswith(SOURCE_DIRS):
        raise ValueError(f"{path}: a source must lie in one of {', '.join(SOURCE_DIRS)}")
    file = ROOT / path
    if file.suffix == ".csv":
        cond, _, column = key.rpartition(":")
        wanted = dict(c.split("=", 1) for c in cond.split(",") if c)
        with file.open(newline="") as fh:
            rows = [r for r in csv.DictReader(fh) if all(r.get(k) == v for k, v in wanted.items())]
        if len(rows) != 1:
            raise KeyError(f"{path}#{key}: {len(rows)} rows match, need exactly one")
        return float(rows[0][column])
    value = json.loads(file.read_text())
    for part in key.split("."):
        value = value[int(part)] if isinstance(value, list) else value[part]
    return float(value)


def _convert(value: float, conv: str | None) -> float:
    if not conv:
        return value
    factor = float(conv[1:])
    return value * factor if conv[0] == "*" else value / factor


def check_marker(before: str, m: re.Match[str]) -> str | None:
    """None when the last figure of ``before`` matches the source ``m`` names, else why."""
    figures = _NUMBER_RE.findall(_SRC_RE.sub("", before))
    if not figures:
        return f"marker {m.group(0)} follows no number"
    written = figures[-1]
    try:
        source = _convert(lookup(m.group("path"), m.group("key")), m.group("conv"))
    except (OSError, KeyError, IndexError, ValueError, TypeError) as exc:
        return f"marker {m.group(0)}: {exc}"
    value, decimals = parse_number(written)
    if abs(value - source) > 0.5 * 10.0**-decimals * (1 + 1e-9):
        return f"{written} does not match {source:.6g} ({m.group('path')}#{m.group('key')})"
    return None


def included_text(path: str) -> str:
    return (ROOT / path).read_text().rstrip("\n")


def check_file(file: Path) -> list[Problem]:
    """Every problem of one Markdown file: markers that do not match their source,
    includes out of date, measured figures without a marker."""
    rel = str(file.relative_to(ROOT))
    problems: list[Problem] = []
    lines = file.read_text().splitlines()
    fenced = False
    i = 0
    while i < len(lines):
        line = lines[i]
        if line.lstrip().startswith("```"):
            fenced = not fenced
            i += 1
            continue
        inc = _INCLUDE_RE.search(line)
        if inc and not fenced:
            try:
                end = lines.index(_END_INCLUDE, i + 1)
            except ValueError:
                problems.append(Problem(rel, i + 1, f"{inc.group(0)} without {_END_INCLUDE}"))
                break
            body = "\n".join(lines[i + 1 : end])
            if not inc.group("path").startswith(SOURCE_DIRS):
                problems.append(Problem(rel, i + 1, f"{inc.group('path')}: not a results file"))
            elif not (ROOT / inc.group("path")).is_file():
                problems.append(Problem(rel, i + 1, f"{inc.group('path')}: no such file"))
            elif body != included_text(inc.group("path")):
                problems.append(Problem(rel, i + 1, f"{inc.group(0)} is out of date (--write)"))
            i = end + 1
            continue
        if not fenced:
            for m in _SRC_RE.finditer(line):
                why = check_marker(line[: m.start()], m)
                if why:
                    problems.append(Problem(rel, i + 1, why))
            problems += [Problem(rel, i + 1, w) for w in unmarked(line)]
        i += 1
    return problems


def unmarked(line: str) -> list[str]:
    """Measured figures of ``line`` with no marker after the figure or its unit."""
    plain = re.sub(r"`[^`]*`", lambda c: " " * len(c.group(0)), line)  # code is a setting
    out = []
    for pattern in MEASURED:
        for m in pattern.finditer(plain):
            # the marker follows the figure, with no other number in between
            after = line[m.end("num") :]
            marker = _SRC_RE.search(after)
            if marker is None or _NUMBER_RE.search(after[: marker.start()]):
                out.append(f"measured figure without a source marker: {m.group(0)!r}")
    return out


def doc_files() -> list[Path]:
    return sorted({p for g in DOC_GLOBS for p in ROOT.glob(g)})


def write_includes(file: Path) -> bool:
    """Refresh the include blocks of ``file``; True when it changed."""
    lines = file.read_text().splitlines()
    out, i, fenced = [], 0, False
    while i < len(lines):
        out.append(lines[i])
        if lines[i].lstrip().startswith("```"):
            fenced = not fenced
        inc = None if fenced else _INCLUDE_RE.search(lines[i])
        if inc and _END_INCLUDE in lines[i + 1 :] and (ROOT / inc.group("path")).is_file():
            end = lines.index(_END_INCLUDE, i + 1)
            out += [*included_text(inc.group("path")).splitlines(), _END_INCLUDE]
            i = end + 1
            continue
        i += 1
    text = "\n".join(out) + "\n"
    if text != file.read_text():
        tmp = file.with_suffix(".md.tmp")
        tmp.write_text(text)
        tmp.replace(file)
        return True
    return False


def main(argv: list[str]) -> int:
    """``--write [FILE ...]``: refresh the include blocks (of the files named, else of
    every page); then check every page."""
    ap = argparse.ArgumentParser(description="Check every quoted figure against its source.")
    ap.add_argument("--write", nargs="*", metavar="FILE", default=None,
                    help="refresh the include blocks (of FILE ..., else of every page) first")  # fmt: skip
    args = ap.parse_args(argv)
    if args.write is not None:
        named = [Path(a).resolve() for a in args.write]
        for f in named or doc_files():
            if write_includes(f):
                print(f"refreshed {f.relative_to(ROOT)}")
    problems = [p for f in doc_files() for p in check_file(f)]
    for p in problems:
        print(p)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
