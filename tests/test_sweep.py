"""Spring metrics and ``twolink sweep spring``: definitions, kernel vs reference, cells vs single runs, CLI."""

import json
import sys

import numpy as np
import pytest

import twolink as tl
from twolink.cli import main
from twolink.sim import SimulationError, simulate
from twolink.sweep import METRICS, SpringMeter, settle_band, spring_metrics, spring_setup, spring_sweep

ARM = tl.Arm(1.0, 0.7, 1.0, 1.0)  # the CLI's default arm
REST, START = (0.9, 0.4), (1.2, 0.0)


def _grid(k, b):
    return np.asarray(k, dtype=float)[np.newaxis, :], np.asarray(b, dtype=float)[:, np.newaxis]


# ------------------------------------------------------------ definitions
def test_metrics_of_a_hand_made_trajectory():
    # Release 0.5 m from rest along +x (band 2 % = 0.01 m); the path passes rest by 0.03 m,
    # comes back inside the band at row 4, leaves it at row 5 and is inside from row 6 on.
    rest, start = (1.0, 0.0), (1.5, 0.0)
    x = np.array([1.5, 1.2, 0.97, 1.02, 1.005, 0.985, 0.995, 1.001])
    ee = np.stack([x, np.zeros_like(x)], axis=-1)
    ee[3, 1] = 0.02  # off-axis motion does not count as overshoot
    tau = np.zeros_like(ee)
    tau[2] = (-3.0, 7.5)
    t = 0.1 * np.arange(len(x))
    m = spring_metrics(t, ee, tau, rest, start)
    assert m["band"] == pytest.approx(0.01)
    assert m["settle_time"] == pytest.approx(0.6)
    assert m["overshoot"] == pytest.approx(0.03)
    assert m["peak_torque"] == 7.5
    assert m["final_error"] == pytest.approx(0.001)
    assert m["max_error"] == pytest.approx(0.2)  # after the start sample
    # Ending outside the band: not settled. Starting at rest: no overshoot, settled at once.
    assert np.isnan(spring_metrics(t[:6], ee[:6], tau[:6], rest, start)["settle_time"])
    still = spring_metrics(t[:3], np.tile([1.0, 0.0], (3, 1)), tau[:3], rest, rest)
    assert still["settle_time"] == 0.0 and still["overshoot"] == 0.0 and still["band"] == 5e-4


def test_meter_fed_in_pieces_equals_one_update_and_result_settle_time():
    ctrl, q0 = spring_setup(ARM, np.array([300.0, 900.0]), np.array([20.0, 40.0]), REST, START)
    res = simulate(ARM, ctrl, np.broadcast_to(q0, (2, 2)), duration=0.8, fast=False)
    whole = spring_metrics(res.t, res.ee, res.tau, REST, START)
    meter = SpringMeter(REST, START, (2,))
    for a, b in ((0, 1), (1, 2), (2, 300), (300, 301), (301, len(res.t))):
        meter.update(res.ee[a:b], res.tau[a:b])
    pieces = meter.result(res.t)
    for name in METRICS:
        np.testing.assert_array_equal(pieces[name], whole[name], err_msg=name)
    # The settling rule is Result.settle_time's, with the spring's band.
    np.testing.assert_array_equal(whole["settle_time"], res.settle_time(REST, settle_band(REST, START)))
    assert np.all((whole["settle_time"] > 0.1) & (whole["settle_time"] < 0.8))


def test_small_release_along_a_mode_overshoots_like_a_second_order_system():
    # Near rest the end effector is m x'' + b x' + k x = 0 along each eigenvector of the
    # effective mass Lambda = J^-T M J^-1 (computed here from the arm, not from twolink.control).
    rest = np.array(REST)
    q = ARM.ik(rest)
    jinv = np.linalg.inv(ARM.jacobian(q))
    masses, dirs = np.linalg.eigh(jinv.T @ ARM.mass_matrix(q) @ jinv)
    k = np.array([400.0, 400.0, 1000.0])
    zeta = np.array([0.1, 0.3, 0.5])
    for m, d in zip(masses, dirs.T):
        start = rest + 1e-3 * d
        res = spring_sweep(ARM, k, zeta * 2.0 * np.sqrt(k * m), rest, start, duration=0.4, dt=1e-4)
        analytic = 1e-3 * np.exp(-np.pi * zeta / np.sqrt(1.0 - zeta ** 2))
        # Measured 0.1-0.35 %: the held torque lags half a sample (b_eff ~ b - k dt / 2).
        np.testing.assert_allclose(res["overshoot"], analytic, rtol=5e-3)


# ---------------------------------------------- kernel vs numpy reference
@pytest.mark.parametrize("options", [
    {},
    {"integrator": "semi-implicit-euler"},
    {"control_dt": 2e-3, "torque_limits": (25.0, 8.0)},
    {"gravity_compensation": False, "model": ARM.replace(m2=1.2), "elbow": "up"},
    {"arm": ARM.replace(b1=0.5, b2=0.2, cf1=0.3, cf2=0.1, Ir=0.002, gr=5.0)},   # joint friction and a rotor
])
def test_kernel_equals_the_numpy_lockstep_reference(options):
    k, b = _grid([0.0, 150.0, 1200.0], [0.0, 6.0, 45.0])
    options = dict(options)
    arm = options.pop("arm", ARM)
    fast = spring_sweep(arm, k, b, REST, START, duration=0.5, **options)
    ref = spring_sweep(arm, k, b, REST, START, duration=0.5, fast=False, **options)
    for name in METRICS + ("final_q", "final_qd"):
        np.testing.assert_allclose(fast[name], ref[name], rtol=1e-12, atol=1e-12, equal_nan=True, err_msg=name)
    if "torque_limits" in options:
        assert np.max(ref["peak_torque"]) == 25.0  # the limits clip what the map shows


# ------------------------------------------------- cell == single run
@pytest.mark.parametrize("fast", [None, False])
def test_every_sweep_cell_equals_the_single_run(fast):
    k = np.array([50.0, 400.0, 1500.0])
    b = np.array([0.0, 10.0, 60.0])
    res = spring_sweep(ARM, *_grid(k, b), REST, START, duration=0.6, fast=fast)
    assert res["settle_time"].shape == (3, 3)
    for i, bi in enumerate(b):
        for j, kj in enumerate(k):
            ctrl, q0 = spring_setup(ARM, kj, bi, REST, START)
            single = simulate(ARM, ctrl, q0, duration=0.6, fast=fast)
            np.testing.assert_allclose(res["final_q"][i, j], single.q[-1], rtol=0, atol=1e-12)
            m = spring_metrics(single.t, single.ee, single.tau, REST, START)
            for key in ("overshoot", "peak_torque", "final_error", "max_error"):
                assert res[key][i, j] == pytest.approx(float(m[key]), rel=1e-12, abs=1e-13), key
            np.testing.assert_equal(res["settle_time"][i, j], m["settle_time"])


def test_the_sweep_kernel_is_the_batch_loop_of_simulate():
    # The compiled sweep is simulate's batch loop with a meter on its rows: a batch simulate of the same
    # controller from the same start ends in the same bits, and the meter equals the metrics of its record.
    k = np.repeat([0.0, 90.0, 400.0, 1500.0], 4)
    b = np.tile([0.0, 3.0, 25.0, 80.0], 4)
    ctrl, q0 = spring_setup(ARM, k, b, REST, START)
    batch = simulate(ARM, ctrl, np.broadcast_to(q0, (k.size, 2)), duration=0.6, dt=2e-3)
    assert batch.path == "compiled"
    res = spring_sweep(ARM, k, b, REST, START, duration=0.6, dt=2e-3)
    np.testing.assert_array_equal(res["final_q"], batch.q[-1])
    np.testing.assert_array_equal(res["final_qd"], batch.qd[-1])
    m = spring_metrics(batch.t, batch.ee, batch.tau, REST, START)
    for name in METRICS:
        np.testing.assert_allclose(res[name], m[name], rtol=1e-12, atol=1e-13, equal_nan=True, err_msg=name)
    # Undamped, the first run never settles; the stiffest, best damped ones settle within 0.6 s.
    assert np.isnan(res["settle_time"][0]) and np.all(np.isfinite(res["settle_time"][-2:]))


def test_cli_sweep_cell_equals_cli_simulate_spring(tmp_path, capsys):
    common = ["--start", *map(str, START), "--rest", *map(str, REST), "--duration", "0.7", "--dt", "0.002",
              "--json"]
    assert main(["sweep", "spring", "--k", "100:1000:4", "--b", "5:50:3", "--out", str(tmp_path / "m.png"),
                 *common]) == 0
    sweep = json.loads(capsys.readouterr().out)
    assert main(["simulate", "spring", "--k", "400", "--b", "27.5", *common]) == 0
    single = json.loads(capsys.readouterr().out)
    i, j = sweep["b"].index(27.5), sweep["k"].index(400.0)
    for key in ("overshoot", "final_error", "peak_torque", "max_error", "settle_time"):
        assert sweep[key][i][j] == pytest.approx(single[key], rel=1e-12), key
    assert sweep["settle_band"] == single["settle_band"]


def test_sweep_metrics_follow_the_damping():
    res = spring_sweep(ARM, 1000.0, np.array([0.0, 12.0, 200.0]), REST, START, duration=1.0)
    settle, over = res["settle_time"], res["overshoot"]
    assert np.isnan(settle[0])          # no damping: never settles
    assert over[1] > 0.01               # underdamped: passes the rest point
    assert over[2] < 1e-6               # strongly overdamped: no overshoot
    assert np.isfinite(settle[1])


def test_a_diverging_run_is_named_with_its_time():
    # An undamped spring held over 7 ms gains energy every step (the guard allows rate * dt < 2).
    start = (1.1, 0.2)
    with pytest.raises(SimulationError) as ref:
        simulate(ARM, spring_setup(ARM, 20000.0, 0.0, REST, start)[0], ARM.ik(start), duration=5.0, dt=0.007,
                 fast=False)
    with pytest.raises(SimulationError, match=r"k = 20000 N/m, b = 0 N s/m diverged at t = ") as info:
        spring_sweep(ARM, np.array([100.0, 20000.0]), 0.0, REST, start, duration=5.0, dt=0.007)
    assert info.value.t == pytest.approx(ref.value.t, abs=0.0071)


def test_bad_library_input():
    with pytest.raises(ValueError, match="k and b must broadcast against each other"):
        spring_sweep(ARM, [1.0, 2.0], [1.0, 2.0, 3.0], REST, START)
    with pytest.raises(ValueError, match=r"workers must be an integer in \[1, inf\), got 0"):
        spring_sweep(ARM, [1.0], [1.0], REST, START, workers=0)
    with pytest.raises(ValueError, match="start: "):
        spring_sweep(ARM, [1.0], [1.0], REST, (3.0, 0.0))
    with pytest.raises(ValueError, match=r"duration must be in \(0, inf\)"):
        spring_sweep(ARM, [1.0], [1.0], REST, START, duration=0.0)


# ------------------------------------------------------------------ CLI
def test_cli_writes_map_csv_and_json(tmp_path, capsys):
    png, csv = tmp_path / "map.png", tmp_path / "map.csv"
    rc = main(["sweep", "spring", "--k", "100:1000:4", "--b", "5:50:3", "--start", *map(str, START), "--rest",
               *map(str, REST), "--out", str(png), "--duration", "0.5", "--csv", str(csv), "--json",
               "--chunk-size", "5"])
    out, err = capsys.readouterr()
    assert rc == 0, err
    data = json.loads(out)
    for key in ("k", "b", "settle_time", "overshoot", "peak_torque", "final_error", "max_error", "damping_ratio",
                "effective_mass_along_release", "effective_mass", "settle_band", "rest", "start", "duration",
                "dt", "integrator", "substeps", "runs", "chunks", "workers", "dask", "out"):
        assert key in data, key
    assert np.shape(data["settle_time"]) == (3, 4) and np.shape(data["peak_torque"]) == (3, 4)
    assert data["k"] == [100.0, 400.0, 700.0, 1000.0] and data["b"] == [5.0, 27.5, 50.0]
    assert data["runs"] == 12 and data["chunks"] == 3 and data["workers"] == 1 and data["dask"] is None
    # Damping ratio along the release direction from the reported effective mass.
    m = data["effective_mass_along_release"]
    assert data["damping_ratio"][2][0] == pytest.approx(50.0 / (2 * np.sqrt(100.0 * m)))
    rows = np.genfromtxt(csv, delimiter=",", names=True)
    assert len(rows) == 12 and set(rows["k"]) == {100.0, 400.0, 700.0, 1000.0}
    np.testing.assert_allclose(rows["overshoot"], np.ravel(data["overshoot"]), rtol=1e-9)
    from PIL import Image

    with Image.open(png) as im:
        assert im.size[0] > 1000
    assert err == ""  # no progress bar when not on a terminal


def test_cli_progress_bar_is_fed_by_finished_chunks(tmp_path, capsys, monkeypatch):
    import tqdm

    bars = []

    class Bar:
        def __init__(self, total, **kw):
            self.total, self.updates, self.file = total, [], kw.get("file")
            bars.append(self)

        def update(self, n):
            self.updates.append(n)

        def close(self):
            pass

    monkeypatch.setattr(tqdm, "tqdm", Bar)
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True, raising=False)
    monkeypatch.setattr("twolink.cli.sweep_cmd._PROGRESS_FROM", 1)
    monkeypatch.setattr("twolink.cli.sweep_cmd._PROGRESS_FROM_NUMPY", 1)
    argv = ["sweep", "spring", "--k", "100:400:3", "--b", "5:10:2", "--start", *map(str, START), "--rest",
            *map(str, REST), "--out", str(tmp_path / "m.png"), "--duration", "0.05", "--chunk-size", "4"]
    assert main(argv) == 0
    assert "in 2 chunks" in capsys.readouterr().out
    assert len(bars) == 1 and bars[0].total == 6 and bars[0].updates == [4, 2] and bars[0].file is sys.stderr
    capsys.readouterr()
    # With --json the progress still goes to stderr (since issue 13: long work always reports), and stdout
    # holds nothing but the JSON object.
    assert main(argv + ["--json"]) == 0
    assert len(bars) == 2 and bars[1].file is sys.stderr
    assert json.loads(capsys.readouterr().out)["runs"] == 6


@pytest.mark.parametrize("argv, match", [
    (["--k=-5:10:3", "--b", "0:1:2"], "--k must have MIN >= 0"),
    (["--k", "1:10:3", "--b=-1:1:2"], "--b must have MIN >= 0"),
    (["--k", "1:10:0", "--b", "0:1:2"], "N must be an integer >= 1"),
    (["--k", "1:10", "--b", "0:1:2"], "--k must be MIN:MAX:N"),
    (["--k", "a:10:3", "--b", "0:1:2"], "'a' is not a number"),
    (["--k", "1:10:3", "--b", "0:1:2", "--dt", "0"], "dt must be in (0, inf), got 0"),
    (["--k", "1:10:3"], "--b"),
    (["--k", "1:10:3", "--b", "0:1:2", "--workers", "0"], "--workers must be an integer in 1..256, got 0"),
    (["--k", "1:10:3", "--b", "0:1:2", "--workers", "-3"], "--workers must be an integer in 1..256, got -3"),
    (["--k", "1:10:3", "--b", "0:1:2", "--workers", "100000"], "--workers must be an integer in 1..256, got 100000"),
    (["--k", "1:10:3", "--b", "0:1:2", "--workers", "two"], "--workers: invalid int value: 'two'"),
    (["--k", "1:10:3", "--b", "0:1:2", "--workers", "1.5"], "--workers: invalid int value: '1.5'"),
    (["--k", "1:10:3", "--b", "0:1:2", "--chunk-size", "0"], "--chunk-size must be an integer >= 1, got 0"),
    (["--k", "1:10:3", "--b", "0:1:2", "--dask", ""], "--dask must be a scheduler address"),
    (["--k", "1:10:3", "--b", "0:1:2", "--dask", "no-port-here"], "cannot connect to the Dask scheduler at"),
])
def test_bad_sweep_input_exits_2(argv, match, tmp_path, capsys):
    rc = main(["sweep", "spring", *argv, "--start", "1.2", "0", "--rest", "0.9", "0.4", "--out",
               str(tmp_path / "m.png"), "--duration", "0.01"])
    _, err = capsys.readouterr()
    assert rc == 2 and err.count("\n") == 1 and "Traceback" not in err
    assert match in err, err


def test_dask_missing_says_how_to_install(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)  # makes `import distributed` fail
    rc = main(["sweep", "spring", "--k", "1:10:3", "--b", "0:1:2", "--start", "1.2", "0", "--rest", "0.9", "0.4",
               "--out", str(tmp_path / "m.png"), "--duration", "0.01", "--dask", "tcp://127.0.0.1:8786"])
    _, err = capsys.readouterr()
    assert rc == 2 and err.count("\n") == 1
    assert "pip install 'twolink[dask]'" in err


def test_cli_diverging_sweep_exits_1(tmp_path, capsys):
    rc = main(["sweep", "spring", "--k", "100:20000:2", "--b", "0:0:1", "--start", "1.1", "0.2", "--rest", "0.9",
               "0.4", "--out", str(tmp_path / "m.png"), "--dt", "0.007", "--duration", "5"])
    _, err = capsys.readouterr()
    assert rc == 1 and err.count("\n") == 1
    assert "simulation failed" in err and "k = 20000 N/m, b = 0 N s/m diverged" in err


def test_docstring_examples_run():
    import doctest

    import twolink.parallel
    import twolink.sweep

    for mod in (twolink.sweep, twolink.parallel):
        result = doctest.testmod(mod)
        assert result.failed == 0 and result.attempted > 0, mod.__name__


def test_the_spring_task_lives_in_spring_and_stays_importable_from_sweep():
    # `simulate spring` and the sweep share one definition of the task (twolink.spring).
    import twolink.spring
    import twolink.sweep

    for name in twolink.spring.__all__:
        assert getattr(twolink.sweep, name) is getattr(twolink.spring, name), name
        assert name in twolink.sweep.__all__, name
