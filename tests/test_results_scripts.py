"""The scripts that regenerate docs/results/ (scripts/): each runs from a fresh checkout
(its imports resolve, from any folder), and each results README names, as its first line
after the title, the command that regenerated it, naming scripts that exist."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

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
