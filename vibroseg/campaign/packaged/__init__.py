"""The campaign files that ship with vibroseg, and how a name or a path finds one.

The TOML files beside this module are package data (``pyproject.toml``
``[tool.setuptools.package-data]``), read through :mod:`importlib.resources`, so
``quick`` means the same file wherever vibroseg is installed and whatever the
working directory is. A value without a ``/`` and without the ``.toml`` suffix
is a packaged campaign's name; anything else is a file path.
"""

from __future__ import annotations

import os
from importlib import resources
from pathlib import Path

from vibroseg.errors import ConfigError

SUFFIX = ".toml"


def _folder() -> Path:
    # a wheel installs on disk (no zip import), so the Traversable is a real path
    return Path(str(resources.files(__name__)))


def names() -> list[str]:
    """The packaged campaigns' names, sorted."""
    return sorted(p.stem for p in _folder().iterdir() if p.suffix == SUFFIX)


def is_name(value: str | Path) -> bool:
    """True when ``value`` names a packaged campaign rather than a file."""
    text = os.fspath(value)
    return "/" not in text and os.sep not in text and not text.endswith(SUFFIX)


def find(value: str | Path, *, parameter: str = "campaign") -> Path:
    """The file of ``value``: a packaged campaign's name, or a path to a TOML file.

    Raises
    ------
    ConfigError
        An unknown name (the message lists the packaged ones) or a missing file.
    """
    if is_name(value):
        text = os.fspath(value)
        if text not in names():
            raise ConfigError(
                f"{parameter} {text!r} is neither one of the packaged campaigns "
                f"({', '.join(names())}) nor a path to a {SUFFIX} file",
                parameter=parameter,
            )
        return _folder() / f"{text}{SUFFIX}"
    path = Path(value)
    if not path.is_file():
        raise ConfigError(
            f"{parameter} file {os.fspath(value)!r} does not exist "
            f"(packaged campaigns, given by name: {', '.join(names())})",
            parameter=parameter,
        )
    return path


def describe(name: str) -> str:
    """The first comment line of the packaged campaign ``name``, without its ``#``."""
    for line in find(name).read_text().splitlines():
        if line.startswith("#"):
            return line.lstrip("#").strip()
    return ""
