"""twolink.realaigym against the benchmark: its published scores, its plant's formulas, its file format.

* The criteria and the RealAI Score recomputed from published ``sim_swingup.csv`` runs (tests/data/realaigym,
  see its README) equal the numbers the leaderboards published: the entries' ``scores.csv`` to 1e-12 and the
  leaderboard tables' rounded rows exactly.
* The angle convention and the preset arm against the benchmark's own formulas (``model/plant.py`` of
  dfki-ric-underactuated-lab/double_pendulum: forward kinematics, mass matrix, Coriolis and gravity, written
  out below in the benchmark's angles), and Gymnasium's Acrobot-v1 preset against Gymnasium's own dynamics.
* The swing-up time's quirks on constructed runs, and bad files and arrays as one-line errors.
"""

from __future__ import annotations

import csv
import json
import lzma
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from twolink import cli, realaigym
from twolink.realaigym import criteria

DATA = Path(__file__).resolve().parent / "data" / "realaigym"

# The leaderboard CSVs' column titles -> score()'s keys.
TITLES = {"Swingup Success": "success", "Swingup Time [s]": "swingup_time", "Energy [J]": "energy",
          "Max. Torque [Nm]": "max_tau", "Integrated Torque [Nms]": "integ_tau", "Torque Cost[N²m²]": "tau_cost",
          "Torque Smoothness [Nm]": "tau_smoothness", "Velocity Cost [m²/s²]": "velocity_cost",
          "RealAI Score": "score"}

# The rows of the published v2 simulation leaderboards (leaderboards/{acrobot,pendubot}_simulation_performance_
# leaderboard_v2.csv of dfki-ric-underactuated-lab/real_ai_gym_leaderboard), as printed there: swing-up time,
# energy, torque cost and velocity cost rounded to 2 decimals, smoothness and score to 3.
LEADERBOARD_V2 = {
    "acrobot_v2_ilqr_tvlqr": (4.05, 10.43, 1.87, 0.016, 105.83, 0.504),
    "acrobot_v2_history_sac": (1.0, 8.08, 1.8, 0.01, 88.5, 0.655),
    "acrobot_v2_ar_eapo": (1.39, 8.32, 1.52, 0.008, 117.96, 0.633),
    "pendubot_v2_ilqr_riccati_lqr": (4.13, 9.53, 1.25, 0.005, 211.34, 0.536),
    "pendubot_v2_history_sac": (1.15, 7.67, 2.36, 0.007, 62.07, 0.682),
    "pendubot_v2_ar_eapo": (1.15, 7.72, 2.43, 0.01, 64.33, 0.659),
}
# The v1 pendubot's row (archived_leaderboards/pendubot_simulation_performance_leaderboard_v1.csv): its arm had
# l1 = 0.3, l2 = 0.2, and its table has the maximum and integrated torque that v2 leaves out.
LEADERBOARD_V1_MCPILCO = {"swingup_time": 1.43, "energy": 12.67, "max_tau": 2.4, "integ_tau": 3.48,
                          "tau_cost": 7.77, "tau_smoothness": 0.07, "velocity_cost": 94.68}


def published(name):
    """An entry's scores.csv as {key: value}."""
    with open(DATA / f"{name}.scores.csv", encoding="utf-8") as fh:
        head, row = list(csv.reader(fh))[:2]
    return {TITLES[h]: float(v) for h, v in zip(head, row)}


@pytest.fixture(scope="module")
def runs():
    return {name: realaigym.read_csv(DATA / f"{name}.csv.xz") for name in [*LEADERBOARD_V2, "pendubot_v1_mcpilco"]}


# ------------------------------------------------------------------------------------------- published scores
@pytest.mark.parametrize("name", sorted(LEADERBOARD_V2))
def test_v2_scores_equal_the_published_ones(runs, name):
    s = realaigym.score(*runs[name])
    pub = published(name)
    assert set(pub) == {"success", "swingup_time", "energy", "tau_cost", "tau_smoothness", "velocity_cost", "score"}
    assert s["success"] is (pub["success"] == 1.0)
    for key, value in pub.items():
        assert s[key] == pytest.approx(value, rel=1e-12, abs=0), key
    # and the leaderboard table, rounded the way it rounds
    t, e, tc, sm, vc, sc = LEADERBOARD_V2[name]
    assert (round(s["swingup_time"], 2), round(s["energy"], 2), round(s["tau_cost"], 2), round(s["tau_smoothness"], 3),
            round(s["velocity_cost"], 2), round(s["score"], 3)) == (t, e, tc, sm, vc, sc)


def test_the_tvlqr_row_of_the_issue(runs):
    s = realaigym.score(*runs["acrobot_v2_ilqr_tvlqr"])
    assert s["success"] is True
    assert [round(s[k], n) for k, n in (("swingup_time", 2), ("energy", 2), ("tau_cost", 2),
                                        ("tau_smoothness", 3), ("velocity_cost", 2), ("score", 3))] == \
        [4.05, 10.43, 1.87, 0.016, 105.83, 0.504]


def test_v1_criteria_with_other_link_lengths(runs):
    T, X, U = runs["pendubot_v1_mcpilco"]
    s = realaigym.score(T, X, U, l1=0.3, l2=0.2)
    pub = published("pendubot_v1_mcpilco")
    for key, value in LEADERBOARD_V1_MCPILCO.items():
        assert s[key] == pytest.approx(pub[key], rel=1e-12, abs=0), key
        assert round(s[key], 3 if key == "tau_smoothness" else 2) == value, key
    # The goal line depends on the lengths: with the v2 arm's (0.2, 0.3) the same run is up at another time.
    assert realaigym.score(T, X, U)["swingup_time"] != s["swingup_time"]


def test_the_score_is_the_v2_formula_of_the_criteria(runs):
    s = realaigym.score(*runs["pendubot_v2_history_sac"])
    # weights 1 and normalisations 20 s, 60 J, 20, 0.1, 400 (create_leaderboard.py), tanh(pi c / n), mean of five
    terms = [np.tanh(np.pi * s[k] / n) for k, n in (("swingup_time", 20.0), ("energy", 60.0), ("tau_cost", 20.0),
                                                    ("tau_smoothness", 0.1), ("velocity_cost", 400.0))]
    assert s["score"] == pytest.approx(1.0 - sum(terms) / 5.0, rel=1e-14)
    assert [(c.name, c.weight, c.normalisation) for c in realaigym.CRITERIA if c.weight] == [
        ("swingup_time", 1.0, 20.0), ("energy", 1.0, 60.0), ("tau_cost", 1.0, 20.0), ("tau_smoothness", 1.0, 0.1),
        ("velocity_cost", 1.0, 400.0)]


def test_the_criteria_against_their_definitions_on_a_small_run():
    T = np.array([0.0, 0.5, 1.5, 2.0])
    X = np.array([[0.0, 0.0, 1.0, 2.0], [0.1, -0.2, 0.5, 0.0], [0.4, -0.2, -1.0, 3.0], [0.4, 0.0, 0.0, 0.0]])
    U = np.array([[1.0, -2.0], [0.5, 0.0], [-1.0, 4.0], [9.0, 9.0]])   # the last row is held over no step
    s = realaigym.score(T, X, U, t_final=2.0)
    assert s["energy"] == pytest.approx(0.1 * 1.0 + 0.3 * 0.5 + 0.0 + 0.2 * 2.0 + 0.0 + 0.2 * 4.0, rel=1e-14)
    assert s["max_tau"] == 9.0
    assert s["integ_tau"] == pytest.approx((1.0 + 2.0) * 0.5 + 0.5 * 1.0 + (1.0 + 4.0) * 0.5, rel=1e-14)
    assert s["tau_cost"] == pytest.approx(5.0 * 0.5 + 0.25 * 1.0 + 17.0 * 0.5, rel=1e-14)
    assert s["velocity_cost"] == pytest.approx(5.0 * 0.5 + 0.25 * 1.0 + 10.0 * 0.5, rel=1e-14)
    d1, d2 = np.array([-0.5, -1.5, 10.0]), np.array([2.0, 4.0, 5.0])
    std = lambda d: np.sqrt(np.mean((d - d.mean()) ** 2))   # noqa: E731  (population std)
    assert s["tau_smoothness"] == pytest.approx(std(d1) + std(d2), rel=1e-14)


# ------------------------------------------------------------------------------------ the swing-up time's quirks
def _run(up_mask, l1=0.2, l2=0.3):
    """A run of len(up_mask) samples over 10 s, upright where the mask is True and hanging elsewhere."""
    n = len(up_mask)
    T = np.linspace(0.0, 10.0, n)
    X = np.zeros((n, 4))
    X[np.asarray(up_mask, bool), 0] = np.pi
    return T, X, np.zeros((n, 2))


@pytest.mark.parametrize("mask, index, success", [
    ([0, 0, 0, 1, 1, 1, 1, 1], 3, True),     # up from sample 3 on
    ([0, 1, 0, 1, 1, 0, 1, 1], 6, True),     # the time after the last fall
    ([0, 0, 0, 1, 1, 1, 1, 0], 3, True),     # the last sample is never looked at
    ([1, 1, 1, 1, 1, 1, 1, 1], 1, True),     # the scan stops at sample 1: up throughout is T[1], not T[0]
    ([0, 0, 1, 1, 1, 1, 0, 1], 7, False),    # down at the second-to-last sample: T[-1], a failure
    ([0, 0, 0, 0, 0, 0, 0, 0], 7, False),
])
def test_swingup_time_scans_backwards_as_the_benchmark_does(mask, index, success):
    T, X, U = _run(mask)
    s = realaigym.score(T, X, U)
    assert s["swingup_time"] == T[index]
    assert s["success"] is success
    assert (s["score"] > 0) is success


def test_a_short_run_has_no_swingup_time():
    T, X, U = _run([0, 1, 1, 1, 1])
    T = T * 0.989                     # ends before 0.99 t_final
    s = realaigym.score(T, X, U)
    assert s["swingup_time"] == np.inf and s["success"] is False and s["score"] == 0.0
    assert realaigym.score(T * (0.99 / 0.989), X, U)["success"] is True


def test_the_goal_line_is_strictly_above_nine_tenths_of_the_reach():
    l1, l2 = 0.2, 0.3
    # the tip exactly on the line (q2 = 0, cos q1 = -0.9) is not up; a hair above it is
    q1 = np.arccos(-0.9)
    y = -l1 * np.cos(q1) - l2 * np.cos(q1)
    above = np.nextafter(q1, 4.0) if y <= 0.9 * (l1 + l2) else q1
    X = np.array([[q1, 0.0, 0, 0], [above, 0.0, 0, 0], [np.pi - 0.1, 0.0, 0, 0]])
    flags = criteria.up(X, l1, l2)
    tip = -l1 * np.cos(X[:, 0]) - l2 * np.cos(X[:, 0] + X[:, 1])
    assert flags.tolist() == (tip > 0.9 * (l1 + l2)).tolist()
    assert flags[2] and not criteria.up(np.array([[np.arccos(-0.89), 0.0, 0, 0]]), l1, l2)[0]


# ------------------------------------------------------------------------------------------------ conventions
def bench_fk(X, l1, l2):
    """The benchmark plant's forward_kinematics (model/plant.py), written out: (x1, y1), (x2, y2), y up."""
    x1, y1 = l1 * np.sin(X[..., 0]), -l1 * np.cos(X[..., 0])
    return np.stack([x1, y1], -1), np.stack([x1 + l2 * np.sin(X[..., 0] + X[..., 1]),
                                             y1 - l2 * np.cos(X[..., 0] + X[..., 1])], -1)


def test_conversion_matches_the_benchmarks_forward_kinematics():
    rng = np.random.default_rng(22)
    arm = realaigym.arm()
    q = rng.uniform(-7, 7, (200, 2))
    X = realaigym.to_benchmark(q, np.zeros_like(q))
    elbow, tip = bench_fk(X, arm.l1, arm.l2)
    np.testing.assert_allclose(arm.fk(q), tip, rtol=0, atol=1e-15)
    np.testing.assert_allclose(arm.joint_positions(q)[..., 1, :], elbow, rtol=0, atol=1e-15)
    # hanging at rest is the benchmark's zero, upright its pi
    np.testing.assert_array_equal(realaigym.to_benchmark([-np.pi / 2, 0.0], [0.0, 0.0]), [0.0, 0.0, 0.0, 0.0])
    np.testing.assert_allclose(realaigym.to_benchmark([np.pi / 2, 0.0], [1.0, -2.0]), [np.pi, 0.0, 1.0, -2.0])


@pytest.mark.parametrize("shape", [(), (5,), (2, 3, 4)])
def test_conversions_broadcast_and_round_trip(shape):
    rng = np.random.default_rng(len(shape))
    q, qd = rng.normal(size=(*shape, 2)), rng.normal(size=(*shape, 2))
    X = realaigym.to_benchmark(q, qd)
    assert X.shape == (*shape, 4)
    q2, qd2 = realaigym.from_benchmark(X)
    np.testing.assert_allclose(q2, q, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(qd2, qd)
    for idx in np.ndindex(*shape):
        np.testing.assert_array_equal(realaigym.to_benchmark(q[idx], qd[idx]), X[idx])
    np.testing.assert_array_equal(realaigym.to_benchmark(q, [0.5, 0.25])[..., 2:], np.broadcast_to([0.5, 0.25],
                                                                                                     (*shape, 2)))


def test_conversion_errors():
    with pytest.raises(ValueError, match=r"X must have shape \(\.\.\., 4\)"):
        realaigym.from_benchmark(np.zeros((3, 2)))
    with pytest.raises(ValueError, match=r"qd must have shape \(\.\.\., 2\)"):
        realaigym.to_benchmark([0.0, 0.0], [0.0, 0.0, 0.0])


# ------------------------------------------------------------------------------------------------------ presets
def bench_terms(X, p):
    """M, C qd and G of the benchmark plant (model/plant.py, "UnderactuatedLecture" formulas, Ir = 0), with
    I1, I2 about the joints; its equation of motion is M qdd + C qd = G + B tau."""
    q1, q2, v1, v2 = np.moveaxis(X, -1, 0)
    m1, m2, l1, r1, r2, I1, I2, g = (p[k] for k in ("m1", "m2", "l1", "r1", "r2", "I1", "I2", "g"))
    h = m2 * l1 * r2
    m00 = I1 + I2 + m2 * l1 ** 2 + 2 * h * np.cos(q2)
    m01 = I2 + h * np.cos(q2)
    M = np.stack([np.stack([m00, m01], -1), np.stack([m01, np.broadcast_to(I2, m01.shape)], -1)], -2)
    C00, C01, C10 = -2 * h * np.sin(q2) * v2, -h * np.sin(q2) * v2, h * np.sin(q2) * v1
    Cqd = np.stack([C00 * v1 + C01 * v2, C10 * v1], -1)
    G = np.stack([-m1 * g * r1 * np.sin(q1) - m2 * g * (l1 * np.sin(q1) + r2 * np.sin(q1 + q2)),
                  -m2 * g * r2 * np.sin(q1 + q2)], -1)
    return M, Cqd, G


def test_the_preset_is_the_benchmarks_plant():
    from twolink.realaigym.presets import BENCHMARK_PARAMETERS as P

    rng = np.random.default_rng(7)
    arm = realaigym.arm()
    q, qd = rng.uniform(-4, 4, (300, 2)), rng.uniform(-10, 10, (300, 2))
    X = realaigym.to_benchmark(q, qd)
    M, Cqd, G = bench_terms(X, P)
    np.testing.assert_allclose(arm.mass_matrix(q), M, rtol=1e-12, atol=0)
    np.testing.assert_allclose(arm.gravity(q), -G, rtol=1e-12, atol=1e-12)   # G on the benchmark's right side
    np.testing.assert_allclose(arm.coriolis(q, qd), Cqd, rtol=1e-12, atol=1e-12)
    tau = rng.uniform(-6, 6, (300, 2))
    qdd_bench = np.linalg.solve(M, (G + tau - Cqd)[..., None])[..., 0]
    np.testing.assert_allclose(arm.forward_dynamics(q, qd, tau), qdd_bench, rtol=1e-10, atol=1e-10)
    assert (arm.l1, arm.l2, arm.m1, arm.m2, arm.lc1, arm.lc2, arm.g) == (
        0.2, 0.3, 0.5234602302310271, 0.6255677234174437, 0.2, 0.25569305436052964, 9.81)


def test_the_gymnasium_acrobot_preset_is_gymnasiums_dynamics():
    acrobot = pytest.importorskip("gymnasium.envs.classic_control.acrobot")
    env = acrobot.AcrobotEnv()       # book dynamics, the default
    arm = realaigym.gymnasium_acrobot()
    rng = np.random.default_rng(3)
    for _ in range(50):
        s = rng.uniform(-3, 3, 4)
        a = rng.uniform(-1, 1)
        ref = env._dsdt(np.append(s, a))
        q, qd = realaigym.from_benchmark(s)    # Gymnasium's theta1 is from the downward vertical, as the benchmark's
        qdd = arm.forward_dynamics(q, qd, [0.0, a])
        np.testing.assert_allclose(qdd, ref[2:4], rtol=1e-10, atol=1e-10)
    env.close()


# --------------------------------------------------------------------------------------------------------- files
def test_write_csv_gives_a_published_file_back_byte_for_byte(runs, tmp_path):
    name = "acrobot_v2_ilqr_tvlqr"
    out = tmp_path / "copy.csv"
    realaigym.write_csv(out, *runs[name])
    assert out.read_bytes() == lzma.decompress((DATA / f"{name}.csv.xz").read_bytes())
    gz = tmp_path / "copy.csv.gz"
    realaigym.write_csv(gz, *runs[name])
    for a, b in zip(realaigym.read_csv(gz), runs[name]):
        np.testing.assert_array_equal(a, b)


def test_read_csv_finds_columns_by_name_and_ignores_others(tmp_path):
    f = tmp_path / "extra.csv"
    f.write_text("tau_con2,time,pos_filt1,pos_meas2,pos_meas1,vel_meas1,vel_meas2,tau_con1\n"
                 "6,0.0,9,0.2,0.1,0.3,0.4,0.5\n"
                 "7,0.002,9,1.2,1.1,1.3,1.4,1.5\n\n")
    T, X, U = realaigym.read_csv(f)
    np.testing.assert_array_equal(T, [0.0, 0.002])
    np.testing.assert_array_equal(X, [[0.1, 0.2, 0.3, 0.4], [1.1, 1.2, 1.3, 1.4]])
    np.testing.assert_array_equal(U, [[0.5, 6.0], [1.5, 7.0]])


HEADER = "time,pos_meas1,pos_meas2,vel_meas1,vel_meas2,tau_con1,tau_con2\n"


@pytest.mark.parametrize("text, message", [
    ("", r"the file is empty"),
    (HEADER, r"the file has a header but no data rows"),
    ("time,pos_meas1,pos_meas2,vel_meas1,vel_meas2,tau_con1\n0,0,0,0,0,0\n", r"column 'tau_con2' is missing"),
    (HEADER + "0,0,0,0,0,0,0\n0.002,0,nan,0,0,0,0\n", r"column 'pos_meas2', row 2 \(line 3\): 'nan' is not a finite"),
    (HEADER + "0,0,0,0,0,0,0\n0.002,0,0,0,0,abc,0\n", r"column 'tau_con1', row 2 \(line 3\): 'abc' is not a number"),
    (HEADER + "0,0,0,0,0,0,0\n0.002,0,0,0,0,,0\n", r"column 'tau_con1', row 2 \(line 3\): '' is not a number"),
    (HEADER + "0,0,0,0,0,0,0\n0.002,0,0,0,0,0\n", r"row 2 \(line 3\) has 6 fields, the header 7"),
    (HEADER + "0,0,0,0,0,0,0\n0.004,0,0,0,0,0,0\n0.002,0,0,0,0,0,0\n",
     r"column 'time', row 3 \(line 4\): time must increase, got 0.002 s after 0.004 s"),
    (HEADER + "0,0,0,0,0,0,0\n0,0,0,0,0,0,0\n", r"column 'time', row 2 \(line 3\): time must increase"),
])
def test_bad_files_are_value_errors_naming_file_column_and_row(tmp_path, text, message):
    f = tmp_path / "bad.csv"
    f.write_text(text)
    with pytest.raises(ValueError, match=r"bad\.csv: " + message):
        realaigym.read_csv(f)


def test_binary_and_broken_compressed_files(tmp_path):
    f = tmp_path / "x.csv"
    f.write_bytes(b"\xff\xfe\x00\x01" * 10)
    with pytest.raises(ValueError, match=r"x\.csv: not a text CSV file"):
        realaigym.read_csv(f)
    z = tmp_path / "x.csv.xz"
    z.write_bytes(b"not xz at all")
    with pytest.raises(ValueError, match=r"x\.csv\.xz: not a readable compressed file"):
        realaigym.read_csv(z)


@pytest.mark.parametrize("T, X, U, message", [
    (np.zeros(3), np.zeros((3, 4)), np.zeros((3, 2)), r"T must increase"),
    (np.arange(3.0), np.zeros((3, 2)), np.zeros((3, 2)), r"X must have shape \(N, 4\)"),
    (np.arange(3.0), np.zeros((3, 4)), np.zeros((2, 2)), r"the same number of rows"),
    (np.arange(1.0), np.zeros((1, 4)), np.zeros((1, 2)), r"at least 2 rows"),
    (np.arange(3.0), np.full((3, 4), np.nan), np.zeros((3, 2)), r"X must be finite"),
])
def test_bad_arrays(T, X, U, message):
    with pytest.raises(ValueError, match=message):
        realaigym.score(T, X, U)


def test_bad_lengths():
    T, X, U = _run([0, 1, 1])
    with pytest.raises(ValueError, match=r"l1 must be"):
        realaigym.score(T, X, U, l1=0.0)
    with pytest.raises(ValueError, match=r"l2 must be"):
        realaigym.score(T, X, U, l2=float("nan"))


# ------------------------------------------------------------------------------------------------------- the CLI
def test_cli_score_json_is_the_library_result(runs, capsys):
    path = DATA / "pendubot_v2_ilqr_riccati_lqr.csv.xz"
    assert cli.main(["realaigym", "score", str(path), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out.pop("file") == str(path)
    assert out == realaigym.score(*runs["pendubot_v2_ilqr_riccati_lqr"])
    assert round(out["score"], 3) == 0.536


def test_cli_score_text(capsys):
    assert cli.main(["realaigym", "score", str(DATA / "acrobot_v2_ilqr_tvlqr.csv.xz")]) == 0
    text = capsys.readouterr().out
    assert "success            yes" in text and "swing-up time      4.046 s" in text
    assert "RealAI score (v2)  0.504" in text


def test_cli_score_lengths(capsys):
    assert cli.main(["realaigym", "score", str(DATA / "pendubot_v1_mcpilco.csv.xz"), "--l1", "0.3", "--l2", "0.2",
                     "--json"]) == 0
    assert round(json.loads(capsys.readouterr().out)["swingup_time"], 2) == 1.43
    assert cli.main(["realaigym", "score", str(DATA / "pendubot_v1_mcpilco.csv.xz"), "--l1", "-1"]) == 2
    assert capsys.readouterr().err == "twolink: error: --l1 must be a length in (0, inf) m, got -1\n"


def test_cli_bad_file_is_exit_2_one_line(tmp_path):
    f = tmp_path / "run.csv"
    f.write_text(HEADER + "0,0,0,0,0,0,0\n0.002,0,0,nan,0,0,0\n")
    for argv in (["realaigym", "score", str(f)], ["realaigym", "score", str(tmp_path / "missing.csv")],
                 ["realaigym", "score", str(tmp_path)]):
        proc = subprocess.run([sys.executable, "-m", "twolink", *argv], capture_output=True, text=True, timeout=120)
        assert proc.returncode == 2, proc.stderr
        assert proc.stderr.count("\n") == 1 and proc.stderr.startswith("twolink: error: "), proc.stderr
        assert "Traceback" not in proc.stderr and proc.stdout == ""
    proc = subprocess.run([sys.executable, "-m", "twolink", "realaigym", "score", str(f)], capture_output=True,
                          text=True, timeout=120)
    assert "run.csv: column 'vel_meas1', row 2 (line 3): 'nan' is not a finite number" in proc.stderr


# ------------------------------------------------------------------------------------------------------ the docs
DOC = Path(__file__).resolve().parents[1] / "docs" / "underactuated.md"


def test_the_docs_worked_example_is_what_the_command_prints():
    import re

    text = DOC.read_text(encoding="utf-8")
    block = re.search(r"```console\n\$ twolink (realaigym score \S+)\n(.*?)```", text, re.S)
    assert block, "no worked example in docs/underactuated.md"
    proc = subprocess.run([sys.executable, "-m", "twolink", *block.group(1).split()], capture_output=True, text=True,
                          timeout=120, cwd=DOC.parents[1])
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout == block.group(2)


def test_the_docs_table_holds_the_published_rows_of_the_checked_entries(runs):
    import re

    text = DOC.read_text(encoding="utf-8")
    labels = {"acrobot_v2_ilqr_tvlqr": "TVLQR", "acrobot_v2_history_sac": "History SAC",
              "acrobot_v2_ar_eapo": "AR-EAPO", "pendubot_v2_ilqr_riccati_lqr": "iLQR Riccati Gains",
              "pendubot_v2_history_sac": "History SAC", "pendubot_v2_ar_eapo": "AR-EAPO"}
    tables = dict(zip(("acrobot", "pendubot"), re.split(r"\*\*Pendubot\*\*", text.split("**Acrobot**")[1])))
    for name, label in labels.items():
        rows = re.findall(rf"^\| {re.escape(label)} ✓ \| published \| (.*) \|\n\| \| twolink \| (.*) \|$",
                          tables[name.split("_")[0]], re.M)
        assert len(rows) == 1, name
        pub, mine = ([float(v) for v in r.split(" | ")] for r in rows[0])
        assert tuple(pub) == LEADERBOARD_V2[name]
        s = realaigym.score(*runs[name])
        keys = ("swingup_time", "energy", "tau_cost", "tau_smoothness", "velocity_cost", "score")
        assert mine == pytest.approx([s[k] for k in keys], rel=1e-3)


def test_docstring_examples():
    import doctest

    from twolink.realaigym import convention, presets

    for mod in (convention, criteria, presets):
        result = doctest.testmod(mod, extraglobs={"np": np})
        assert result.attempted > 0 and result.failed == 0, mod.__name__


def test_write_csv_refuses_what_it_could_not_read_back(tmp_path):
    T, X, U = _run([0, 1, 1])
    with pytest.raises(ValueError, match=r"U must have shape \(N, 2\)"):
        realaigym.write_csv(tmp_path / "a.csv", T, X, U[:, :1])
    X[1, 2] = np.inf
    with pytest.raises(ValueError, match=r"X must be finite, got \[.*inf.*\] in row 1"):
        realaigym.write_csv(tmp_path / "a.csv", T, X, U)
    assert not (tmp_path / "a.csv").exists()
