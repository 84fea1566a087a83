"""Reading the results tables of the documentation, for the tests that hold them to the runs."""

from __future__ import annotations

import re
from pathlib import Path

DOCS = Path(__file__).resolve().parents[1] / "docs"


def table_row(page: str, system: str, label: str) -> list[float]:
    """The numbers of the one row ``| system | label | ... |`` of ``docs/page`` (``label`` as printed)."""
    text = (DOCS / page).read_text(encoding="utf-8")
    rows = re.findall(rf"^\| {re.escape(system)} \| {re.escape(label)} \| (.*) \|$", text, re.M)
    assert len(rows) == 1, (page, system, label, len(rows))
    return [float(v) for v in rows[0].split(" | ")]


# The columns of the underactuated page's performance tables, after the system and the controller.
PERFORMANCE_COLUMNS = ("swingup_time", "energy", "tau_cost", "tau_smoothness", "velocity_cost", "score")


def performance_row(system: str, label: str) -> dict:
    """The performance row ``| system | label | ... |`` of docs/underactuated.md, by criterion."""
    values = table_row("underactuated.md", system, label)
    assert len(values) == len(PERFORMANCE_COLUMNS), (system, label, values)
    return dict(zip(PERFORMANCE_COLUMNS, values))
