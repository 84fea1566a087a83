"""docs/simulation.md's table of computed-torque runs holds for the command it names (issue 13, item 10).

Each row of the table is rerun through the CLI at its default duration (tf + 1 s = 2 s), and the figures of the
row must be what the run reports, to the digits printed. The old table claimed a tip error at rest of 1e-7 m for
masses x 1.2 with ki = 2000; at 2 s the run ends 1.1e-5 m away (1e-7 m takes 3 s).
"""

import json
import re
from pathlib import Path

import pytest

from twolink.cli import main

DOC = (Path(__file__).resolve().parents[1] / "docs" / "simulation.md").read_text()
ROWS = {"exact": [], "masses ×0.8": ["--model-error", "-0.2"], "masses ×1.2": ["--model-error", "0.2"],
        "masses ×1.2, `ki = 2000`": ["--model-error", "0.2", "--ki", "2000"]}
UNITS = {"rad": 1.0, "m": 1.0, "mm": 1e-3}


def row(label):
    m = re.search(r"^\| " + re.escape(label) + r" \| ([0-9.e+-]+) rad \| ([0-9.e+-]+) (m|mm) \|$", DOC, flags=re.M)
    assert m, f"no row {label!r} in docs/simulation.md"
    return float(m.group(1)), float(m.group(2)) * UNITS[m.group(3)], m.group(2)


def printed_tolerance(text: str, value: float) -> float:
    """Half a unit of the last digit printed (7e-12: 0.5e-12; 9.2: 0.05), relative to the value."""
    mantissa = text.split("e")[0]
    decimals = len(mantissa.split(".")[1]) if "." in mantissa else 0
    return 0.5 * 10 ** -decimals / abs(float(mantissa))


@pytest.mark.parametrize("label", ROWS)
def test_the_computed_torque_table_holds_at_the_default_duration(capsys, label):
    tracking, tip, tip_text = row(label)
    assert main(["simulate", "follow", "--target", "0.5", "-1.0", "--json"] + ROWS[label]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["duration"] == pytest.approx(2.0)
    assert out["max_tracking_error"] == pytest.approx(tracking, rel=0.05)
    if tip < 1e-9:
        assert out["final_error"] < 1e-10     # rounding: the digits of 7e-12 m are not stable across machines
    else:
        assert out["final_error"] == pytest.approx(tip, rel=printed_tolerance(tip_text, tip) + 0.01)


def test_the_integral_term_needs_longer_than_the_default_to_reach_1e_7(capsys):
    assert "1e-7 m at 3 s" in DOC
    assert main(["simulate", "follow", "--target", "0.5", "-1.0", "--json", "--model-error", "0.2", "--ki", "2000",
                 "--duration", "3"]) == 0
    assert json.loads(capsys.readouterr().out)["final_error"] == pytest.approx(1e-7, rel=0.1)
