"""Size limits and progress (issue 13, item 7): sweeps, workspace grids and lab runs are capped like
``simulate``'s step count, checked before anything is allocated, with an error that says the size and the cap;
long work reports progress on stderr even off a terminal.

The old code died in a numpy MemoryError traceback for ``sweep spring --k 50:2000:100000 --b 0:100:100000``
(74.5 GiB), accepted ``lab --headless --until 1e9``, and printed nothing for a 10-minute sweep run from a
script (tqdm stays silent off a terminal).
"""

import io

import numpy as np
import pytest

import twolink as tl
from twolink.cli import main

SWEEP = ["sweep", "spring", "--start", "1.3", "-0.2", "--rest", "0.9", "0.4"]


class WorkStarted(Exception):
    pass


@pytest.fixture
def no_sweep(monkeypatch):
    import twolink.sweep

    def refuse(*a, **k):
        raise WorkStarted("the sweep started")

    monkeypatch.setattr(twolink.sweep, "spring_sweep", refuse)


@pytest.mark.parametrize("grid, message", [
    (["--k", "50:2000:100000", "--b", "0:100:100000"], r"give 100000 x 100000 = 1e\+10 \(k, b\) pairs, more than "
                                                        r"the cap of 1e\+06"),
    (["--k", "50:2000:1000", "--b", "0:100:1000", "--duration", "100"], r"1000000 runs x 100000 steps = 1e\+11 "
                                                                         r"arm-steps, more than the cap of 2e\+10"),
])
def test_a_sweep_too_big_is_refused_before_it_starts(tmp_path, capsys, no_sweep, grid, message):
    code = main(SWEEP + grid + ["--out", str(tmp_path / "m.png")])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1
    assert __import__("re").search(message, err), err


def test_the_library_sweep_checks_its_size_before_making_the_pairs():
    from twolink.sweep import MAX_RUNS, spring_sweep

    k = np.zeros((1, 2000))
    b = np.zeros((2000, 1))               # 4e6 pairs once broadcast: refused while they are still 4000 numbers
    cap = f"{MAX_RUNS:.0e}".replace("+", r"\+")
    with pytest.raises(ValueError, match=r"4e\+06 \(k, b\) pairs, more than the cap of " + cap):
        spring_sweep(tl.Arm(1.0, 0.7, 1.0, 1.0), k, b, (0.9, 0.4), (1.3, -0.2))


def test_a_workspace_grid_too_fine_is_refused_before_it_is_made(capsys):
    code = main(["workspace", "--dq1", "1e-9"])
    err = capsys.readouterr().err
    assert code == 2 and "more than the cap of 5e+07" in err and "Traceback" not in err


@pytest.fixture
def no_lab_run(monkeypatch):
    import twolink.app.app

    def refuse(*a, **k):
        raise WorkStarted("the lab run started")

    monkeypatch.setattr(twolink.app.app.Lab, "run", refuse)


@pytest.mark.parametrize("until", ["1e9", "1e5"])
def test_a_lab_run_too_long_is_refused(capsys, no_lab_run, until):
    code = main(["lab", "--headless", "--until", until])
    err = capsys.readouterr().err
    assert code == 2 and "more than the cap of 10000000" in err


def test_a_scripted_event_too_late_is_refused(tmp_path, capsys, no_lab_run):
    script = tmp_path / "s.toml"
    script.write_text('[[events]]\nt = 1e7\nkey = "tab"\n')
    code = main(["lab", "--headless", "--script", str(script)])
    err = capsys.readouterr().err
    assert code == 2 and "the default --until (1 s after the script's last event)" in err


def test_progress_prints_lines_off_a_terminal():
    from twolink.cli._common import Progress

    now = [0.0]
    out = io.StringIO()                   # not a terminal
    bar = Progress(100, "sweep: 100 runs", unit="runs", every=5.0, file=out)
    bar._time = lambda: now[0]
    bar._start = bar._last = 0.0
    for _ in range(10):
        now[0] += 1.5
        bar.update(10)
    bar.close()
    lines = out.getvalue().splitlines()
    # 15 s of work, a line every 5 s: at 6, 12 s of the clock (1.5 s per update).
    assert lines == ["sweep: 100 runs: 40 of 100 runs (40.0 %), 6 s so far",
                     "sweep: 100 runs: 80 of 100 runs (80.0 %), 12 s so far"]


def test_a_sweep_reports_progress_on_stderr_off_a_terminal(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr("twolink.cli._common.Progress.EVERY", 0.0, raising=False)   # a line at every chunk
    code = main(SWEEP + ["--k", "50:2000:4", "--b", "0:100:3", "--duration", "0.1", "--chunk-size", "3",
                         "--out", str(tmp_path / "m.png")])
    err = capsys.readouterr().err
    assert code == 0
    lines = [x for x in err.splitlines() if x.startswith("sweep: 12 spring runs")]
    assert len(lines) == 4 and lines[-1].startswith("sweep: 12 spring runs (this process): 12 of 12 runs (100.0 %)")


def test_a_long_lab_run_reports_progress_on_stderr(capsys, monkeypatch):
    monkeypatch.setattr("twolink.cli._common.Progress.EVERY", 0.0, raising=False)
    assert main(["lab", "--headless", "--until", "0.1"]) == 0
    err = capsys.readouterr().err.splitlines()
    assert err and err[-1].startswith("lab run: 0.1 of 0.1 s of script time (100.0 %)")
