"""scripts/publish_paper.py's README of docs/results/paper/, rewritten from the published campaign's files into
a temporary folder: its per-k tables name their count as report.md does (seeds that
climbed, not seeds that rose by the per-run 2-standard-error rule), and the counts are
those of the published summary.csv."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pandas as pd
import pytest

from vibroseg.campaign import Campaign
from vibroseg.campaign.fit import climbed
from vibroseg.campaign.report import CLIMBED_HEADER, CLIMBED_LEGEND, ROSE_LEGEND

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "docs" / "results" / "paper"


def _make():
    spec = importlib.util.spec_from_file_location(
        "paper_make", ROOT / "scripts" / "publish_paper.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _rows_after(text: str, heading: str) -> list[list[str]]:
    """The header and rows (cells) of the first Markdown table after ``heading``."""
    lines = text[text.index(heading) :].splitlines()
    start = next(i for i, ln in enumerate(lines) if ln.startswith("| "))
    rows = []
    for ln in [lines[start], *lines[start + 2 :]]:
        if not ln.startswith("|"):
            break
        rows.append([c.strip() for c in ln.strip("|").split("|")])
    return rows


@pytest.fixture(scope="module")
def readme(tmp_path_factory) -> str:
    make = _make()
    make.HERE = tmp_path_factory.mktemp("paper")  # never the published folder
    make.write_readme(
        json.loads((PAPER / Campaign.ALPHA_FIT_FILE).read_text()),
        pd.read_csv(PAPER / Campaign.VERIFY_CSV),
        pd.read_csv(PAPER / "summary.csv"),
        json.loads((PAPER / "wall_time.json").read_text()),
    )
    return (make.HERE / "README.md").read_text()


@pytest.mark.parametrize(
    ("heading", "role"), [("## α per k (fitted k)", "sweep"), ("## Held-out k", "verify")]
)
def test_per_k_tables_count_the_seeds_that_climbed(readme, heading, role):
    header, *rows = _rows_after(readme, heading)
    assert header[1] == CLIMBED_HEADER
    summary = pd.read_csv(PAPER / "summary.csv")
    done = summary[(summary["status"] == "complete") & summary["role"].str.contains(role)]
    assert rows
    for cells in rows:
        at_k = done[done["k"] == float(cells[0])]
        assert cells[1] == f"{int(climbed(at_k).sum())}/{len(at_k)}", cells


def test_the_words_are_defined_and_the_old_label_is_gone(readme):
    assert CLIMBED_LEGEND in readme and ROSE_LEGEND in readme
    assert "seeds rose" not in readme
