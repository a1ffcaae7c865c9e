"""The shared options (vibroseg.cli.options): defined once, choices from the library,
every default shown, and library errors printed with the flag the user typed."""

from __future__ import annotations

import click
import pytest
from click.testing import CliRunner

from vibroseg.campaign import EXECUTORS
from vibroseg.cli import COMMANDS, CONTEXT_SETTINGS, cli
from vibroseg.cli.options import FLAGS, error_message
from vibroseg.engine import engine_names
from vibroseg.errors import ConfigError, FitError
from vibroseg.scene.io import PRESETS


def _command(name: str) -> click.Command:
    command = cli.get_command(click.Context(cli), name)
    assert command is not None, name
    return command


def _option(command: click.Command, flag: str) -> click.Option:
    return next(p for p in command.params if isinstance(p, click.Option) and flag in p.opts)


@pytest.mark.parametrize(
    ("message", "parameter", "printed"),
    [
        (
            "out=/x is not empty; choose a new directory or pass overwrite=True",
            "out",
            "--out /x is not empty; choose a new directory or pass --overwrite",
        ),
        ("k values must be > 1; got 0.9", "k", "--k values must be > 1; got 0.9"),
        ("must be one of local, dask; got 'x'", "executor", "--executor: must be one of"),
        ("lam must be a finite number; got nan", "lam", "--lambda must be a finite number"),
        ("slab_height must be positive; got -1", None, "--slab-height must be positive"),
        ("--k is empty; got ''", "k", "--k is empty; got ''"),  # already a flag: unchanged
        # only the first mention is the option; the second is the campaign file's key
        ("no size ratios: give k or a file with k", "k", "give --k or a file with k"),
        ("particles.size_ratio (k) must be > 1", None, "particles.size_ratio (k) must be > 1"),
    ],
)
def test_library_parameters_are_printed_as_flags(message, parameter, printed) -> None:
    assert printed in error_message(ConfigError(message, parameter=parameter))


def test_any_project_error_can_name_its_parameter() -> None:
    exc = FitError("calibrate_lambda=True needs nu_max in forces.json")
    assert error_message(exc).startswith("--calibrate-lambda needs nu_max")


def test_every_flag_in_the_table_exists() -> None:
    """FLAGS names only flags some command really has."""
    names = {"render", *COMMANDS}
    flags = {opt for n in names for p in _command(n).params for opt in getattr(p, "opts", [])}
    assert set(FLAGS.values()) <= flags, set(FLAGS.values()) - flags


def test_choices_come_from_the_library() -> None:
    assert list(_option(_command("run"), "--preset").type.choices) == list(PRESETS)
    assert list(_option(_command("run"), "--engine").type.choices) == list(engine_names())
    assert list(_option(_command("sweep"), "--executor").type.choices) == list(EXECUTORS)


@pytest.mark.parametrize("name", sorted({"render", *COMMANDS}))
def test_help_shows_every_default(name: str) -> None:
    """Every option that takes a value and is not required shows its default in
    --help: the value, or what leaving it out means."""
    assert CliRunner().invoke(cli, [name, "--help"]).exit_code == 0
    command = _command(name)
    ctx = click.Context(command, info_name=name, **CONTEXT_SETTINGS)
    for param in command.params:
        if not isinstance(param, click.Option) or param.is_flag or param.required:
            continue
        if param.multiple:
            continue  # repeatable: none given is the default
        _, text = param.get_help_record(ctx)
        assert "[default:" in text, f"{name} {param.opts[0]}: {text!r}"
