"""``twolink sweep spring``: lockstep batch equals single runs; maps, CSV, JSON; bad input."""

import json

import numpy as np
import pytest

import twolink as tl
from twolink.cli import main
from twolink.cli.simulate_cmd import spring_metrics, spring_setup
from twolink.cli.sweep_cmd import spring_sweep
from twolink.sim import simulate

ARM = tl.Arm(1.0, 0.7, 1.0, 1.0)
REST, START = (0.9, 0.4), (1.2, 0.0)


def test_every_sweep_cell_equals_the_single_run():
    k = np.array([50.0, 400.0, 1500.0])
    b = np.array([0.0, 10.0, 60.0])
    res = spring_sweep(ARM, k, b, REST, START, duration=0.6)
    assert res["settle_time"].shape == (3, 3)
    for i, bi in enumerate(b):
        for j, kj in enumerate(k):
            ctrl, q0 = spring_setup(ARM, kj, bi, REST, START)
            single = simulate(ARM, ctrl, q0, duration=0.6)
            np.testing.assert_allclose(res["final_q"][i, j], single.q[-1], rtol=0, atol=1e-12)
            m = spring_metrics(single.t, single.ee, single.tau, REST, START)
            for key in ("overshoot", "peak_torque", "final_error"):
                assert res[key][i, j] == pytest.approx(float(m[key]), rel=1e-10, abs=1e-12), key
            np.testing.assert_equal(res["settle_time"][i, j], m["settle_time"])


def test_sweep_metrics_follow_the_damping():
    k = np.array([1000.0])
    b = np.array([0.0, 12.0, 200.0])
    res = spring_sweep(ARM, k, b, REST, START, duration=1.0)
    settle, over = res["settle_time"][:, 0], res["overshoot"][:, 0]
    assert np.isnan(settle[0])          # no damping: never settles
    assert over[1] > 0.01               # underdamped: passes the rest point
    assert over[2] < 1e-6               # strongly overdamped: no overshoot
    assert np.isfinite(settle[1])


def test_cli_writes_map_csv_and_json(tmp_path, capsys):
    png, csv = tmp_path / "map.png", tmp_path / "map.csv"
    rc = main(["sweep", "spring", "--k", "100:1000:4", "--b", "5:50:3", "--start", *map(str, START), "--rest",
               *map(str, REST), "--out", str(png), "--duration", "0.5", "--csv", str(csv), "--json"])
    out, err = capsys.readouterr()
    assert rc == 0, err
    data = json.loads(out)
    assert np.shape(data["settle_time"]) == (3, 4)
    assert data["k"] == [100.0, 400.0, 700.0, 1000.0] and data["b"] == [5.0, 27.5, 50.0]
    # Damping ratio along the release direction from the reported effective mass.
    m = data["effective_mass_along_release"]
    assert data["damping_ratio"][2][0] == pytest.approx(50.0 / (2 * np.sqrt(100.0 * m)))
    rows = np.genfromtxt(csv, delimiter=",", names=True)
    assert len(rows) == 12 and set(rows["k"]) == {100.0, 400.0, 700.0, 1000.0}
    from PIL import Image

    with Image.open(png) as im:
        assert im.size[0] > 1000
    assert err == ""  # no progress bar when not on a terminal


@pytest.mark.parametrize("argv, match", [
    (["--k=-5:10:3", "--b", "0:1:2"], "--k must have MIN >= 0"),
    (["--k", "1:10:3", "--b=-1:1:2"], "--b must have MIN >= 0"),
    (["--k", "1:10:0", "--b", "0:1:2"], "N must be an integer >= 1"),
    (["--k", "1:10", "--b", "0:1:2"], "--k must be MIN:MAX:N"),
    (["--k", "a:10:3", "--b", "0:1:2"], "'a' is not a number"),
    (["--k", "1:10:3", "--b", "0:1:2", "--dt", "0"], "dt must be in (0, inf), got 0"),
    (["--k", "1:10:3"], "--b"),
])
def test_bad_sweep_input_exits_2(argv, match, tmp_path, capsys):
    rc = main(["sweep", "spring", *argv, "--start", "1.2", "0", "--rest", "0.9", "0.4", "--out",
               str(tmp_path / "m.png")])
    _, err = capsys.readouterr()
    assert rc == 2 and err.count("\n") == 1 and "Traceback" not in err
    assert match in err, err
