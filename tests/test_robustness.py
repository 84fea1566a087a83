"""realaigym.robustness: the v2 battery's levels and score against the published leaderboard data, and its runs."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from twolink import cli, realaigym
from twolink._kernels import layout as L
from twolink.realaigym import battery as rb
from twolink.realaigym.presets import BENCHMARK_PARAMETERS

DATA = json.loads((Path(__file__).parent / "data" / "robustness_v2.json").read_text())
ENTRIES = [(s, e) for s in DATA["systems"] for e in DATA["systems"][s]["entries"]]


def _bits(x):
    if isinstance(x, str):
        return [c == "1" for c in x]
    if isinstance(x, dict):
        return {k: _bits(v) for k, v in x.items()}
    return [_bits(v) for v in x]


@pytest.mark.parametrize("system, entry", ENTRIES)
def test_the_score_of_the_published_successes_is_the_published_row(system, entry):
    e = DATA["systems"][system]["entries"][entry]
    got = realaigym.battery_score({k: _bits(e[k]) for k in rb.CRITERIA_KEYS})
    pub = e["published"]
    for k in rb.CRITERIA_KEYS:   # the leaderboard prints one decimal of a percentage and three of the score
        assert abs(got[k] - pub[k]) <= 0.05 + 1e-9, (k, got[k], pub[k])
    assert abs(got["score"] - pub["score"]) <= 0.0005 + 1e-9


def test_the_published_runs_have_the_batterys_shape():
    for system, entry in ENTRIES:
        e = DATA["systems"][system]["entries"][entry]
        assert tuple(e["model"]) == rb.MODEL_PARAMETERS
        assert all(len(v) == rb.N_VAR for v in e["model"].values())
        assert len(e["velocity_noise"]) == len(e["torque_noise"]) == rb.N_VAR
        assert all(len(r) == rb.REPETITIONS for r in e["velocity_noise"] + e["torque_noise"])
        assert len(e["torque_response"]) == len(e["delay"]) == rb.N_VAR
        assert len(e["perturbations"]) == rb.PERTURBATION_RUNS


@pytest.mark.parametrize("system", sorted(DATA["systems"]))
def test_the_levels_are_the_published_ones(system):
    v = DATA["systems"][system]["values"]
    mv = realaigym.model_variations()
    for name in rb.MODEL_PARAMETERS:
        np.testing.assert_allclose(mv[name], v["model"][name], rtol=1e-15, atol=1e-18)
    cv = rb.criterion_values()
    for k in ("velocity_noise", "torque_noise", "torque_response", "delay"):
        np.testing.assert_allclose(cv[k], v[k], rtol=1e-15, atol=1e-18)
    # the delays act as whole steps of 2 ms: int(d / dt), the benchmark's count
    assert [int(d / realaigym.DT) for d in cv["delay"]] == list(range(21))


def test_published_pulses_fit_the_pulse_ranges():
    ex = DATA["systems"]["acrobot"]["values"]["perturbation_example"]
    for mu, sigma, amp in zip(ex["mu"], ex["sigma"], ex["amplitude"]):
        t = np.sort(np.ravel(mu))
        assert np.all(np.diff(t) >= rb.PULSES["min_gap"]) and np.shape(mu) == (2, rb.PULSES["per_joint"])
        assert np.all((np.array(sigma) >= 0.05) & (np.array(sigma) <= 0.1))
        assert np.all((np.abs(amp) >= 0.5) & (np.abs(amp) <= 5.0))


def test_varied_arms_change_one_parameter_as_the_benchmark_does():
    nominal = realaigym.arm().packed
    p = BENCHMARK_PARAMETERS
    for name, value in (("I1", p["I1"]), ("I2", p["I2"]), ("m2", p["m2"]), ("m1r1", p["m1"] * p["r1"]),
                        ("m2r2", p["m2"] * p["r2"]), ("b1", 0.0), ("cf2", 0.0), ("Ir", 0.0)):
        np.testing.assert_allclose(rb.varied_arm(name, value), nominal, rtol=1e-14, atol=1e-15)
    row = rb.varied_arm("b1", -0.1)
    assert row[L.P_B1] == -0.1 and row[L.P_FRICTION] == 1.0
    # the rotor with the benchmark plant's gear ratio 6: M11 += (gr^2 + 1) Ir, M12 -= gr Ir, M22 += gr^2 Ir
    row = rb.varied_arm("Ir", 1e-4)
    assert row[L.P_A] - nominal[L.P_A] == pytest.approx(37e-4, rel=1e-12)
    assert row[L.P_D] - nominal[L.P_D] == pytest.approx(36e-4, rel=1e-12)
    assert row[L.P_D12] - nominal[L.P_D12] == pytest.approx(-6e-4, rel=1e-12)
    # m2 at 1.25x with its inertia about the joint kept: twolink's I2 about the centre of mass goes below 0,
    # which the Arm refuses and the battery's trusted rows carry
    row = rb.varied_arm("m2", 1.25 * p["m2"])
    assert row[L.P_G2] == pytest.approx(1.25 * nominal[L.P_G2], rel=1e-14)
    with pytest.raises(ValueError, match="name must be one of"):
        rb.varied_arm("m1", 1.0)


def test_the_success_test_wraps_to_the_top():
    up = np.array([np.pi / 2, 0.0])   # twolink's upright
    assert rb.succeeded(up, np.zeros(2))
    assert rb.succeeded(up + (2 * np.pi * 3 + 0.34, -0.34 + 2 * np.pi), (0.99, -0.99))
    assert not rb.succeeded(up + (0.36, 0.0), np.zeros(2))
    assert not rb.succeeded(up, (0.0, 1.01))
    assert not rb.succeeded(np.array([-np.pi / 2, 0.0]), np.zeros(2))
    assert rb.succeeded(np.array([up, up + (1, 0)]), np.zeros((2, 2))).tolist() == [True, False]


def test_a_small_battery_of_the_energy_swingup():
    ctrl = realaigym.best_controller("acrobot")
    res = realaigym.robustness(ctrl, "acrobot", n_var=2, repetitions=1, perturbation_runs=1)
    s = res["successes"]
    # the nominal levels (every list's middle, the zero noise, delay and response 1 is not a level here)
    assert all(s["model"][k][1] for k in ("m1r1", "I1", "m2r2", "m2", "I2"))
    assert s["model"]["Ir"][0] and s["velocity_noise"][0] == [True] and s["torque_noise"][0] == [True]
    assert s["delay"][0]
    assert res["runs"] == 5 * 3 + 5 * 2 + 2 + 2 + 2 + 2 + 1   # (a level list about a nonzero value is made odd)
    assert set(res) >= set(rb.CRITERIA_KEYS) | {"score", "runs", "seconds"}
    assert res["score"] == pytest.approx(sum(res[k] for k in rb.CRITERIA_KEYS) / 600)
    # seeded, and the same whatever the split over processes
    again = realaigym.robustness(ctrl, "acrobot", n_var=2, repetitions=1, perturbation_runs=1, workers=2)
    assert again["successes"] == s and again["score"] == res["score"]


@pytest.mark.parametrize("kw, word", [({"system": "cartpole"}, "system"), ({"seed": -1}, "seed"),
                                      ({"n_var": 1}, "n_var"), ({"repetitions": 0}, "repetitions"),
                                      ({"duration": 0.0}, "duration"), ({"perturbation_runs": 1.5}, "perturbation")])
def test_bad_battery_options_name_the_parameter(kw, word):
    with pytest.raises(ValueError, match=word):
        realaigym.robustness(realaigym.best_controller("acrobot"), **{"system": "acrobot", **kw})


@pytest.mark.parametrize("argv, message", [
    (["--system", "acrobot", "--levels", "1"], "--levels must be a whole number in 2..1001, got 1"),
    (["--system", "acrobot", "--levels", "1000000000"], "--levels must be a whole number in 2..1001"),
    (["--system", "acrobot", "--workers", "0"], "--workers must be a whole number in 1..256, got 0"),
    (["--system", "acrobot", "--seed", "-1"], "--seed must be a whole number in 0..9223372036854775807, got -1"),
    (["--system", "acrobot", "--controller", "/no/such/file.py"], "no such file"),
])
def test_cli_bad_options_exit_2_with_one_line(argv, message, capsys):
    assert cli.main(["realaigym", "robustness", *argv]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("twolink: error: ") and message in err


def test_cli_unknown_system_exits_2():
    proc = subprocess.run([sys.executable, "-m", "twolink", "realaigym", "robustness", "--system", "cartpole"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr and "cartpole" in proc.stderr


def test_cli_json_keys(tmp_path, capsys):
    f = tmp_path / "zero.py"
    f.write_text("def torque(t, q, qd, goal, arm):\n    return (0.0, 0.0)\n")
    assert cli.main(["realaigym", "robustness", "--system", "pendubot", "--controller", str(f), "--levels", "2",
                     "--repetitions", "1", "--perturbation-runs", "1", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) == set(rb.CRITERIA_KEYS) | {"score", "runs", "seconds", "successes", "controller", "system"}
    assert out["system"] == "pendubot" and out["score"] == 0.0   # a zero torque never swings up


def test_the_pulses_are_the_benchmarks_draws_and_spare_the_passive_joint():
    from twolink.sim import random_gaussian_profile

    for system, passive in (("acrobot", 0), ("pendubot", 1)):
        profs = rb.perturbation_profiles(system, 3, seed=5)
        rng = np.random.default_rng(5)
        for p in profs:
            want, mu, sigma, amp = random_gaussian_profile(rng, 10.0, 0.002, **rb.PULSES)
            assert p.shape == (5000, 2) and np.all(p[:, passive] == 0.0)
            t = np.arange(5000) * 0.002
            active = 1 - passive
            direct = sum(a * np.exp(-(t - m) ** 2 / (2 * s ** 2)) for m, s, a in zip(mu[active], sigma[active],
                                                                                       amp[active]))
            # rows read at int(t / dt) of the benchmark's summed time: the same pulses, at most one row late
            assert np.max(np.abs(p[:, active] - direct)) < 0.05 * np.max(np.abs(direct))
            assert np.max(np.abs(p[:, active] - want[:, active])) <= np.max(np.abs(np.diff(want[:, active])))


def test_the_docs_rows_are_the_batteries():

    from _docs import table_row
    from twolink.control import EnergySwingUp

    for system in ("acrobot", "pendubot"):
        for name, ctrl in (("TVLQR", realaigym.best_controller(system)), ("EnergySwingUp", EnergySwingUp(system))):
            shown = table_row("underactuated.md", system, f"twolink {name} (seed 0)")
            res = realaigym.robustness(ctrl, system)
            assert shown[:6] == [round(res[k], 1) for k in rb.CRITERIA_KEYS], (system, name)
            assert shown[6] == round(res["score"], 3)
