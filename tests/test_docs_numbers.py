"""One number, one source: every measured figure of README.md, bench/README.md and docs/
matches the results file its marker names (scripts/docs_numbers.py; rule in docs/numbers.md)."""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("docs_numbers", ROOT / "scripts" / "docs_numbers.py")
dn = importlib.util.module_from_spec(_spec)
sys.modules["docs_numbers"] = dn  # dataclasses look their module up
_spec.loader.exec_module(dn)

#: README.md is rewritten at the end of this round (issue 14); until then it quotes figures
#: without markers. Strict: once it passes, this entry must go.
PENDING: set[str] = set()


def _params():
    for f in dn.doc_files():
        rel = str(f.relative_to(ROOT))
        marks = [pytest.mark.xfail(strict=True, reason="README rewrite pending")] * (rel in PENDING)
        yield pytest.param(f, id=rel, marks=marks)


@pytest.mark.parametrize("doc", list(_params()))
def test_every_quoted_figure_matches_its_source(doc):
    problems = dn.check_file(doc)
    assert not problems, "\n".join(map(str, problems))


def test_docs_carry_markers():
    """The check is not vacuous: the pages that quote measurements carry markers."""
    counts = {
        p: sum(line.count("<!-- src:") for line in (ROOT / p).read_text().splitlines())
        for p in ("bench/README.md", "docs/campaigns.md", "docs/tradeoff.md")
    }
    assert all(n >= 2 for n in counts.values()), counts


@pytest.mark.parametrize(
    ("written", "value", "decimals"),
    [
        ("184", 184.0, 0),
        ("0.994", 0.994, 3),
        ("26,764", 26764.0, 0),
        ("16 750", 16750.0, -1),
        ("184", 184.0, 0),
        ("0", 0.0, 0),
        ("−15", -15.0, 0),
        ("1.2e-5", 1.2e-5, 6),
    ],
)
def test_parse_number(written, value, decimals):
    assert dn.parse_number(written) == (pytest.approx(value), decimals)


def _doc(tmp_path, monkeypatch, text, data):
    """A Markdown file and a results file inside a scratch root."""
    (tmp_path / "bench" / "results").mkdir(parents=True)
    (tmp_path / "bench" / "results" / "x.json").write_text(json.dumps(data))
    (tmp_path / "bench" / "results" / "x.csv").write_text("setting,metric,cost\nref,U,34.58\n")
    (tmp_path / "page.md").write_text(text)
    monkeypatch.setattr(dn, "ROOT", tmp_path)
    return dn.check_file(tmp_path / "page.md")


@pytest.mark.parametrize(
    ("text", "ok"),
    [
        # the rule: a figure with d decimals is the source rounded to d decimals
        ("costs 184 s wall <!-- src: bench/results/x.json#a.wall_s -->", True),
        ("costs 184.1 s wall <!-- src: bench/results/x.json#a.wall_s -->", True),
        ("costs 184.2 s wall <!-- src: bench/results/x.json#a.wall_s -->", False),
        ("costs 185 s wall <!-- src: bench/results/x.json#a.wall_s -->", False),
        ("3.1 min <!-- src: bench/results/x.json#a.wall_s/60 -->", True),
        ("the ratio 0.99 <!-- src: bench/results/x.json#r.0 -->", True),
        ("34.6 <!-- src: bench/results/x.csv#setting=ref,metric=U:cost -->", True),
        ("35 <!-- src: bench/results/x.csv#setting=ref,metric=V:cost -->", False),  # no row
        ("1 <!-- src: bench/results/x.json#missing -->", False),
        ("1 <!-- src: elsewhere/x.json#a -->", False),  # not a results folder
        # a measured figure must carry a marker; settings and code need none
        ("the sweep took 184 s wall.", False),
        ("5.1 CPU-hours at the paper's step", False),
        ("dt = 1e-5 s, 8 s of vibration, `--workers 2`", True),
        ("```\nvibroseg sweep  # took 3 min of wall\n```", True),
    ],
)
def test_marker_rules(tmp_path, monkeypatch, text, ok):
    problems = _doc(tmp_path, monkeypatch, text, {"a": {"wall_s": 184.14}, "r": [0.9942]})
    assert (not problems) == ok, problems


def test_include_block_must_equal_its_file(tmp_path, monkeypatch):
    (tmp_path / "bench" / "results").mkdir(parents=True)
    (tmp_path / "bench" / "results" / "t.md").write_text("| a |\n| 1 |\n")
    page = tmp_path / "page.md"
    page.write_text("x\n<!-- include: bench/results/t.md -->\n| a |\n| 2 |\n<!-- /include -->\n")
    monkeypatch.setattr(dn, "ROOT", tmp_path)
    assert dn.check_file(page)  # stale
    assert dn.write_includes(page)
    assert not dn.check_file(page)
    assert "| 1 |" in page.read_text()


def test_example_blocks_in_code_fences_are_left_alone(tmp_path, monkeypatch):
    (tmp_path / "bench" / "results").mkdir(parents=True)
    (tmp_path / "bench" / "results" / "t.md").write_text("| a |\n")
    page = tmp_path / "page.md"
    text = "```\n<!-- include: bench/results/t.md -->\n<!-- /include -->\n```\n"
    page.write_text(text)
    monkeypatch.setattr(dn, "ROOT", tmp_path)
    assert not dn.write_includes(page) and page.read_text() == text
    assert not dn.check_file(page)
