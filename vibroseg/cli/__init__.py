"""The command line: thin wiring of options to library calls.

Commands live one per module in this package and are imported only when used,
so ``vibroseg --help`` stays instant. Exit statuses: 0 success, 2 bad input,
3 a physics failure (unstable run, undefined result), 4 an engine failure,
130 interrupted.
"""

from __future__ import annotations

import importlib
import importlib.util
import signal
import sys
from typing import TYPE_CHECKING

import click

from vibroseg import __version__

if TYPE_CHECKING:
    from vibroseg.errors import VibrosegError

#: command name -> (module in vibroseg.cli, one-line help)
COMMANDS = {
    "doctor": ("doctor", "Check the engine: version, packages, the styles the decks need."),
    "render": ("run", "Render a scene's deck (and initial configuration) without running it."),
    "run": ("run", "Run one size ratio end to end into a run directory."),
    "analyze": ("analyze", "Stress profile, pressure gradient, buoyancy, drag and alpha of a run."),
    "campaigns": ("campaigns", "List the packaged campaigns (--campaign NAME) and what each is."),
    "sweep": ("sweep", "Run and analyse a size-ratio campaign, in parallel and resumably."),
    "fit-alpha": ("fit_alpha", "Fit alpha(k) over a campaign, with bootstrap intervals."),
    "verify": ("verify", "Held-out k values against the fit, like the paper's Table 2."),
    "paper-reading": ("paper_reading", "The paper's Table 2 inverted for the gradient it used."),
    "report": ("report", "One Markdown page with a campaign's figures, tables and conventions."),
    "map": ("segmap", "Heat map of rise speed (or alpha, height) over two campaign axes."),
    "tradeoff": ("tradeoff", "Speed against accuracy of the numerical settings."),
    "stability": ("stability", "Map where runs go unstable over time step x stiffness."),
    "compare-engines": ("compare_engines", "The same runs on LAMMPS and LIGGGHTS, side by side."),
    "extend": ("extend", "Continue a complete run in place for more simulated time."),
    "status": ("status", "What a campaign is doing: runs by status, running ones, time left."),
    "export": ("bed", "A run's samples as an extended XYZ or LAMMPS dump trajectory (OVITO, ASE)."),
    "animate": ("bed", "A run as a video: discs to scale, floor, lid, the intruder and its path."),
    "snapshot": ("bed", "The bed of a run at chosen times, side by side (PNG)."),
    "fields": ("bed", "Time-averaged maps of solid fraction, temperature and pressure."),
}

EXIT_BAD_INPUT = 2
EXIT_PHYSICS = 3
EXIT_ENGINE = 4
EXIT_INTERRUPTED = 130

#: Context settings of the group and of every command: ``--help`` shows every default.
CONTEXT_SETTINGS = {"show_default": True}


class LazyGroup(click.Group):
    def list_commands(self, _ctx: click.Context) -> list[str]:
        return [name for name in COMMANDS if self._available(name)]

    @staticmethod
    def _available(name: str) -> bool:
        return importlib.util.find_spec(f"vibroseg.cli.{COMMANDS[name][0]}") is not None

    def get_command(self, _ctx: click.Context, name: str) -> click.Command | None:
        if name not in COMMANDS or not self._available(name):
            return None
        module = importlib.import_module(f"vibroseg.cli.{COMMANDS[name][0]}")
        return getattr(module, name.replace("-", "_") + "_command")

    def format_commands(self, ctx: click.Context, formatter: click.HelpFormatter) -> None:
        rows = [(name, COMMANDS[name][1]) for name in self.list_commands(ctx)]
        with formatter.section("Commands"):
            formatter.write_dl(rows)


@click.group(cls=LazyGroup, context_settings=CONTEXT_SETTINGS)
@click.version_option(__version__, prog_name="vibroseg")
@click.option("-v", "--verbose", count=True, help="More messages (-vv: debug).")
@click.option("-q", "--quiet", is_flag=True, help="Warnings and errors only.")
@click.option(
    "--progress",
    is_flag=True,
    help="Draw progress bars even when stdout is not a terminal (they are off then).",
)
def cli(verbose: int, quiet: bool, progress: bool) -> None:
    """vibroseg: the buoyant force on a large intruder in a vibrated granular bed,
    reproduced and checked with a real DEM engine (LAMMPS)."""
    from vibroseg.cli.output import configure

    if verbose and quiet:
        raise click.UsageError("-q/--quiet and -v/--verbose exclude each other; give one")
    configure(verbose, quiet, progress)


def _raise_interrupt(_signum: int, _frame: object) -> None:
    raise KeyboardInterrupt


def main(argv: list[str] | None = None) -> None:
    """Entry point: every error becomes one line on stderr and an exit status."""
    from vibroseg.errors import (
        ConfigError,
        EngineError,
        EngineNotFoundError,
        VibrosegError,
    )

    signal.signal(signal.SIGTERM, _raise_interrupt)
    try:
        # standalone_mode=False returns a command's exit code instead of raising it
        rc = cli.main(args=argv, prog_name="vibroseg", standalone_mode=False)
        if isinstance(rc, int) and rc:
            sys.exit(rc)
    except click.exceptions.Exit as exc:
        sys.exit(exc.exit_code)
    except click.Abort:
        click.echo("vibroseg: interrupted", err=True)
        sys.exit(EXIT_INTERRUPTED)
    except click.ClickException as exc:
        click.echo(f"vibroseg: error: {exc.format_message()}", err=True)
        sys.exit(EXIT_BAD_INPUT)
    except KeyboardInterrupt:
        click.echo("vibroseg: interrupted", err=True)
        sys.exit(EXIT_INTERRUPTED)
    except ConfigError as exc:
        click.echo(f"vibroseg: error: {_flag_message(exc)}", err=True)
        sys.exit(EXIT_BAD_INPUT)
    except (EngineNotFoundError, EngineError) as exc:
        click.echo(f"vibroseg: engine error: {exc}", err=True)
        sys.exit(EXIT_ENGINE)
    except VibrosegError as exc:
        click.echo(f"vibroseg: {_flag_message(exc)}", err=True)
        sys.exit(EXIT_PHYSICS)


def _flag_message(exc: VibrosegError) -> str:
    """The library names Python parameters; the user typed flags (cli.options.FLAGS)."""
    from vibroseg.cli.options import error_message

    return error_message(exc)
