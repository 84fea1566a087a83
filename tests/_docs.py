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
