"""The shared test helpers (``_arms``, ``_lockstep``) import under every pytest import mode."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

TESTS = Path(__file__).resolve().parent
USERS = ["test_export.py", "test_linearize.py", "test_step_paths.py"]   # _arms, _arms, _lockstep


@pytest.mark.parametrize("mode", ["importlib", "prepend"])
def test_helpers_import_in_each_import_mode(mode):
    for name in USERS:
        text = (TESTS / name).read_text()
        assert "from _arms import" in text or "from _lockstep import" in text, name
    proc = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-p", "no:xdist",
                           f"--import-mode={mode}", "--collect-only", *(f"tests/{n}" for n in USERS)],
                          cwd=TESTS.parent, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    assert "ERROR" not in proc.stdout and "error" not in proc.stdout.splitlines()[-1], proc.stdout[-2000:]
    counts = {name: proc.stdout.count(f"tests/{name}::") for name in USERS}
    assert all(n > 0 for n in counts.values()), counts
