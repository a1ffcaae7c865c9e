"""The scripts that regenerate docs/results/ (scripts/): each runs from a fresh checkout
(its imports resolve, from any folder), and each results README names, as its first line
after the title, the command that regenerated it, naming scripts that exist."""

from __future__ import annotations

import importlib.util
import os
import re
import subprocess
import sys
from pathlib import Path
from types import ModuleType

import pytest

ROOT = Path(__file__).resolve().parents[1]
SCRIPTS = sorted((ROOT / "scripts").glob("*.py"))
READMES = sorted((ROOT / "docs" / "results").glob("*/README.md"))
#: a repository file named in a command: scripts/x.py, bench/x.py, docs/results/.../x.toml
NAMED = re.compile(r"(?<![\w/])((?:scripts|bench|docs)/[\w./-]+\.(?:py|sh|toml))")


def test_the_results_folders_and_scripts_are_found() -> None:
    assert len(READMES) >= 9, READMES
    assert {p.name for p in SCRIPTS} >= {"publish_paper.py", "publish_study.py", "docs_numbers.py"}


@pytest.mark.parametrize("script", SCRIPTS, ids=lambda p: p.name)
def test_every_script_starts_from_any_folder(script: Path, tmp_path: Path) -> None:
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    done = subprocess.run(
        [sys.executable, str(script), "--help"],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    assert "usage:" in done.stdout, done.stdout
    assert not any(tmp_path.iterdir()), "a script's --help wrote into the working folder"


@pytest.mark.parametrize("readme", READMES, ids=lambda p: p.parent.name)
def test_every_results_readme_names_its_command(readme: Path) -> None:
    lines = readme.read_text().splitlines()
    assert lines[0].startswith("# ") and not lines[1], lines[:2]
    first = lines[2]
    assert first.startswith("Regenerate: `"), first
    named = NAMED.findall(first)
    assert named or first.startswith("Regenerate: `vibroseg "), first
    missing = [p for p in named if not (ROOT / p.replace("k6avg_eN", "k6avg_e10")).is_file()]
    assert not missing, f"{readme.relative_to(ROOT)} names files that do not exist: {missing}"


def _check_reproduction() -> ModuleType:
    """scripts/check_reproduction.py as a module (a script, not package code)."""
    spec = importlib.util.spec_from_file_location(
        "check_reproduction", ROOT / "scripts" / "check_reproduction.py"
    )
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_reproduction_check_cuts_the_grid_and_nothing_else() -> None:
    """The subset campaign keeps every line of the published file but the grid: the
    scene (and so each run's id) is the published one."""
    cr = _check_reproduction()
    text = (ROOT / "docs" / "results" / "paper" / "paper.toml").read_text()
    cut = cr._subset_campaign(text, [4.5, 6.0], [1, 2])
    kept = [line for line in text.splitlines() if not re.match(r"\s*(k|seeds|verify_k)\s*=", line)]
    assert [line for line in cut.splitlines() if line in kept] == kept
    assert "k = [4.5, 6]" in cut and "seeds = [1, 2]" in cut and "verify_k" not in cut


def test_the_reproduction_check_compares_at_the_published_precision() -> None:
    """A fresh value equals a published one when it rounds to it (publish_paper.py writes
    6 significant digits); a change in the 6th digit is a difference."""
    cr = _check_reproduction()
    assert cr._as_published("0.0215754478") == cr._as_published("0.0215754")
    assert cr._as_published("19484.7177") == cr._as_published("19484.7")
    assert cr._as_published("19484.6177") != cr._as_published("19484.7")
    assert cr._as_published("rise_not_significant") == "rise_not_significant"
    assert cr._as_published("") == cr._as_published("nan") == ""
