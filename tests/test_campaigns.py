"""The packaged campaign files (vibroseg.campaign.packaged) and `vibroseg campaigns`."""

from __future__ import annotations

import os
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest
from click.testing import CliRunner

from vibroseg.campaign import load_campaign
from vibroseg.campaign import packaged as campaigns
from vibroseg.cli import cli, main
from vibroseg.errors import ConfigError

#: the campaigns that must ship (others may be added beside them)
PACKAGED = ("paper", "quick", "smoke", "stability", "tradeoff")


def test_every_campaign_is_packaged_and_found_by_name() -> None:
    assert set(PACKAGED) <= set(campaigns.names())
    assert campaigns.names() == sorted(campaigns.names())
    for name in campaigns.names():
        path = campaigns.find(name)
        assert path.is_file() and path.name == f"{name}.toml"
        # inside the installed package, not the checkout's working directory
        assert path.parent == Path(campaigns.__file__).parent
        assert campaigns.describe(name)


def test_a_name_does_not_depend_on_the_working_directory(tmp_path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    spec, scene = load_campaign("smoke")
    assert spec.k == (3.0, 4.0) and scene.numerics.duration == 1.0


def test_a_path_still_works_and_a_relative_one_is_taken_as_given(tmp_path, monkeypatch) -> None:
    mine = tmp_path / "mine.toml"
    mine.write_bytes(campaigns.find("smoke").read_bytes())
    assert campaigns.find(mine) == mine
    monkeypatch.chdir(tmp_path)
    assert campaigns.find("mine.toml") == Path("mine.toml")


@pytest.mark.parametrize(
    ("value", "words"),
    [("nope", "neither one of the packaged campaigns"), ("nope.toml", "does not exist")],
)
def test_unknown_names_and_missing_files_are_refused(value, words) -> None:
    with pytest.raises(ConfigError, match=words) as info:
        campaigns.find(value)
    assert info.value.parameter == "campaign"
    assert "quick" in str(info.value)  # the message lists what is allowed


def test_campaigns_command_lists_names_with_their_first_comment_line() -> None:
    result = CliRunner().invoke(cli, ["campaigns"])
    assert result.exit_code == 0, result.output
    lines = result.output.splitlines()
    assert [line.split()[0] for line in lines] == campaigns.names()
    first = campaigns.find("smoke").read_text().splitlines()[0].lstrip("# ")
    assert any(line.endswith(first) for line in lines)
    paths = CliRunner().invoke(cli, ["campaigns", "--path"]).output
    assert str(campaigns.find("quick")) in paths


def test_sweep_refuses_an_unknown_campaign_in_one_line(tmp_path, capsys) -> None:
    with pytest.raises(SystemExit) as info:
        main(["sweep", "--campaign", "nope", "--out", str(tmp_path / "c")])
    assert info.value.code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--campaign" in err and "smoke" in err
    assert not (tmp_path / "c").exists()


def test_the_wheel_declares_every_packaged_file() -> None:
    # the package-data glob must cover every file here, or a wheel would lack it
    text = (Path(__file__).resolve().parents[1] / "pyproject.toml").read_text()
    assert '"vibroseg.campaign.packaged" = ["*.toml"]' in text
    folder = campaigns.find("quick").parent
    data = sorted(p.name for p in folder.iterdir() if p.is_file() and p.suffix != ".py")
    assert data == [f"{n}.toml" for n in campaigns.names()]  # nothing but *.toml beside it


@pytest.mark.slow
def test_a_non_editable_install_finds_its_campaigns_from_an_empty_folder(tmp_path) -> None:
    """`pip install .` (not editable): the packaged files are in the install, not read
    from the checkout (``-S`` and PYTHONPATH keep the editable install out)."""
    target = tmp_path / "site"
    root = Path(__file__).resolve().parents[1]
    pip = [sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--target", str(target)]
    subprocess.run([*pip, str(root)], check=True, capture_output=True, timeout=300)
    empty = tmp_path / "empty"
    empty.mkdir()
    env = {**os.environ, "PYTHONPATH": f"{target}{os.pathsep}{sysconfig.get_paths()['purelib']}"}
    run = {"capture_output": True, "text": True, "cwd": empty, "env": env, "timeout": 120}
    res = subprocess.run([sys.executable, "-S", str(target / "bin" / "vibroseg"), "campaigns",
                          "--path"], **run)  # fmt: skip
    assert res.returncode == 0, res.stderr
    assert str(target / "vibroseg" / "campaigns" / "smoke.toml") in res.stdout
    code = "from vibroseg.campaign import load_campaign; print(load_campaign('smoke')[0].k)"
    res = subprocess.run([sys.executable, "-S", "-c", code], **run)
    assert res.returncode == 0 and res.stdout.strip() == "(3.0, 4.0)", res.stderr
    assert list(empty.iterdir()) == []
