"""A complete forces.json for tests that write synthetic runs: the golden run's record
(tests/golden/layout/run__forces.json, written by the analysis) with the values a test
sets, so that it reads through :class:`vibroseg.records.Forces` like a real one."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

GOLDEN = Path(__file__).parent / "golden" / "layout" / "run__forces.json"


def forces_json(**values: Any) -> dict[str, Any]:
    """The golden forces.json with ``values`` (top-level keys) replaced; a key it does
    not have is refused, so a test cannot write a layout the reader would refuse."""
    data = json.loads(GOLDEN.read_text())
    unknown = sorted(set(values) - set(data))
    if unknown:
        raise KeyError(f"forces.json has no keys {unknown}")
    data.update(values)
    return data
