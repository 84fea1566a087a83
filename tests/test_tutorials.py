"""The tutorials in docs/tutorials run, and their exercises check what they claim.

Each tutorial is a MyST-markdown notebook (jupytext's ``md:myst``). Its exercises are code
cells tagged ``exercise`` (the student's stubs) followed by cells tagged ``check`` that print a
verdict. Two runs of every tutorial, in one kernel with a per-cell timeout:

* **as written**, every cell, which is what a student sees: nothing raises, and each check cell
  prints its "not written yet" message;
* **with the reference solutions**: after ``%reset -f`` (an empty namespace), from the cell
  tagged ``exercise-setup`` on (the exercise section is self-contained), with each ``exercise``
  cell replaced by the tutorial's solution file from examples/exercises/solutions/; each check
  cell prints its pass message.

The student's notebook carries no switch: the solutions live in their own files.
"""

from __future__ import annotations

import ast
import copy
import os
import re
from pathlib import Path

import jupytext
import nbclient
import nbformat
import pytest

ROOT = Path(__file__).resolve().parents[1]
TUTORIALS = ROOT / "docs" / "tutorials"
SOLUTIONS = ROOT / "examples" / "exercises" / "solutions"
CELL_TIMEOUT = 300   # s per cell: generous, since a cold numba cache compiles kernels inside a cell


def _table(n):
    """What a ``twolink check`` table ends with: all n functions still stubs, or all n agreeing."""
    return (f"0 of {n} functions agree with twolink's model; {n} not written yet (they raise NotImplementedError).",
            f"{n} of {n} functions agree with twolink's model.")


def _controller(name):
    """What a simulated check prints: the stub's NotImplementedError, or the goal reached."""
    return (f"FAIL: {name}: NotImplementedError", f"PASS: {name}")


def _task(n):
    """What a task checker's table says (twolink.taskcheck): the stub's checks, or all n passing."""
    return (f"0 of {n} checks pass.", f"{n} of {n} checks pass.")


# tutorial -> (its solutions file, [(template message, solution message) for each check cell, in order])
TUTORIALS_TABLE = {
    "task0_maths": ("task0_relative.py", [_table(3), _table(1), _table(3)]),
    "task1_following": ("task1_following.py", [_table(1), _task(1), _task(2)]),
    "task2_wall": ("task2_wall.py", [_table(2), _task(2)]),
    "task3_spring": ("task3_spring.py", [_table(1), _task(2)]),
    "task4_workspace": ("task4_workspace.py", [_table(2), _task(2)]),
    "your_controller": ("your_controller.py", [_table(1), _controller("my_torque")]),
    "underactuated": ("underactuated.py", [("energy: not written yet", "PASS: energy"),
                                           ("pfl_torque: not written yet", "PASS: pfl_torque")]),
}


def _read(name):
    return jupytext.read(TUTORIALS / f"{name}.md")


def _tagged(cell, tag):
    return tag in cell.get("metadata", {}).get("tags", [])


def _execute(nb):
    env = dict(os.environ)
    env.pop("MPLBACKEND", None)   # the notebooks select the inline backend themselves
    client = nbclient.NotebookClient(nb, timeout=CELL_TIMEOUT, kernel_name="python3",
                                     resources={"metadata": {"path": str(TUTORIALS)}})
    client.execute(env=env)   # raises CellExecutionError, with the cell and its traceback, if a cell raises
    return nb


def _check_outputs(cells):
    out = []
    for cell in cells:
        if cell.cell_type == "code" and _tagged(cell, "check"):
            out.append("".join(o.get("text", "") for o in cell.outputs if o.output_type == "stream"))
    return out


def test_every_tutorial_is_in_the_table_and_in_the_site():
    on_disk = {p.stem for p in TUTORIALS.glob("*.md") if p.stem != "index"}
    assert on_disk == set(TUTORIALS_TABLE)
    index = (TUTORIALS / "index.md").read_text()
    for name in TUTORIALS_TABLE:
        assert name in index, name


@pytest.mark.parametrize("name", sorted(TUTORIALS_TABLE))
def test_solution_files_define_every_exercise_function(name):
    nb = _read(name)
    wanted = set()
    for cell in nb.cells:
        if cell.cell_type == "code" and _tagged(cell, "exercise"):
            wanted |= {n.name for n in ast.parse(cell.source).body if isinstance(n, ast.FunctionDef)}
            assert "NotImplementedError" in cell.source, "an exercise cell is a stub for the student"
    assert wanted, f"{name} has no exercise"
    solution = SOLUTIONS / TUTORIALS_TABLE[name][0]
    defined = {n.name for n in ast.parse(solution.read_text()).body if isinstance(n, ast.FunctionDef)}
    assert wanted <= defined, f"{solution.name} lacks {sorted(wanted - defined)}"
    checks = [c for c in nb.cells if c.cell_type == "code" and _tagged(c, "check")]
    assert len(checks) == len(TUTORIALS_TABLE[name][1])


@pytest.mark.parametrize("name", sorted(TUTORIALS_TABLE))
def test_tutorial_runs_as_written_and_with_the_reference_solutions(name):
    # One kernel for both runs (starting a kernel and loading the compiled kernels is most of the cost of
    # the second): the notebook as written, then `%reset -f` (an empty namespace, as in a fresh kernel)
    # and its exercise section again with the solutions in place of the stubs.
    nb = _read(name)
    written = list(nb.cells)
    start = next(i for i, c in enumerate(written) if c.cell_type == "code" and _tagged(c, "exercise-setup"))
    solution = (SOLUTIONS / TUTORIALS_TABLE[name][0]).read_text()
    solved = [nbformat.v4.new_code_cell("%reset -f")]
    for cell in written[start:]:
        cell = copy.deepcopy(cell)
        if cell.cell_type == "code" and _tagged(cell, "exercise"):
            cell.source = solution
        solved.append(cell)
    nb.cells = written + solved
    _execute(nb)
    templates = [t for t, _ in TUTORIALS_TABLE[name][1]]
    solutions = [s for _, s in TUTORIALS_TABLE[name][1]]

    # As written: nothing raised (nbclient would have), and every check says "not written yet".
    outputs = _check_outputs(written)
    assert len(outputs) == len(templates)
    for got, want in zip(outputs, templates):
        assert want in got, got
        assert "PASS" not in got
    # Every figure the tutorial draws made it into the notebook, and so does an animation.
    images = [o for c in written if c.cell_type == "code" for o in c.outputs if "image/png" in o.get("data", {})]
    assert images, "no figure"
    html = [o["data"]["text/html"] for c in written if c.cell_type == "code" for o in c.outputs
            if "text/html" in o.get("data", {})]
    assert any("<img id=" in h and "data:image/png;base64," in h for h in html), "no inline animation"

    # With the reference solutions: every check passes.
    outputs = _check_outputs(solved)
    assert len(outputs) == len(solutions)
    for got, want in zip(outputs, solutions):
        assert want in got, got
        assert not re.search(r"\bFAIL\b", got), got
