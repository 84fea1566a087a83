"""twolink's best controller under the RealAIGym v2 robustness battery.

The battery's outcomes are checked run by run against runs made independently of it (the
varied arm built from the benchmark's parameters here, each run alone through ``simulate``'s
numpy reference path, the success test written out from the benchmark's definition), and its
scores against the published v2 robustness leaderboards (tests/data/robustness_v2.json).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from twolink import realaigym, simulate
from twolink.sim import Perturbations

SYSTEMS = ("acrobot", "pendubot")
KEYS = ("model", "velocity_noise", "torque_noise", "torque_response", "delay", "perturbations")
ROOT = Path(__file__).resolve().parents[1]
PUBLISHED = json.loads((ROOT / "tests" / "data" / "robustness_v2.json").read_text())["systems"]
# the best model-based entries of the v2 robustness leaderboards (TVLQR on both systems)
MODEL_BASED = {"acrobot": "ilqr_tvlqr", "pendubot": "ilqr_tvlqr_lqr"}


@pytest.fixture(scope="module")
def batteries():
    return {(s, seed): realaigym.robustness(realaigym.best_controller(s), s, seed=seed)
            for s in SYSTEMS for seed in (0, 1)}


def _published(system, entry):
    return PUBLISHED[system]["entries"][entry]["published"]


def _success(q, qd):
    """The benchmark's test on the final state: within (0.35, 0.35, 1, 1) of upright at rest, the
    angles wrapped to the top (benchmark convention: q1 from hanging, q2 relative)."""
    X = realaigym.to_benchmark(np.asarray(q), np.asarray(qd))
    d1 = (X[0] - math.pi + math.pi) % (2 * math.pi) - math.pi
    d2 = (X[1] + math.pi) % (2 * math.pi) - math.pi
    return abs(d1) < 0.35 and abs(d2) < 0.35 and abs(X[2]) < 1.0 and abs(X[3]) < 1.0


def _reference_run(system, arm=None, perturb=None):
    """One run of the protocol, alone, on simulate's numpy reference path (fast=False)."""
    base = realaigym.arm()
    res = simulate(base, realaigym.best_controller(system), q0=(-math.pi / 2, 0.0), qd0=(0.0, 0.0), duration=10.0,
                   dt=0.002, integrator="rk4", torque_limits=realaigym.run_limits(system), substeps=1, fast=False,
                   record="final", perturb=perturb, plant=arm)
    assert res.path == "reference"
    q, qd = np.asarray(res.q[-1]).reshape(-1, 2)[0], np.asarray(res.qd[-1]).reshape(-1, 2)[0]
    return bool(_success(q, qd))


@pytest.mark.parametrize("system", SYSTEMS)
def test_it_beats_the_best_model_based_entry(batteries, system):
    pub = _published(system, MODEL_BASED[system])
    # every criterion at least the published TVLQR's, but the pendubot's velocity noise (90.5 and 76.2 %
    # at seeds 0 and 1 against 90.5 %: the known gap, docs/underactuated.md)
    keys = [k for k in KEYS if not (system == "pendubot" and k == "velocity_noise")]
    for seed in (0, 1):                     # seed 1: another draw of the noise and the pulses
        got = batteries[system, seed]
        assert got["score"] > pub["score"] + 0.05, (seed, got["score"], pub["score"])
        for k in keys:
            assert got[k] >= pub[k] - 1e-9, (seed, k, got[k], pub[k])
        assert got["score"] == pytest.approx(sum(got[k] for k in KEYS) / 600.0, abs=1e-12)
    assert batteries[system, 0]["runs"] == 722


def test_model_runs_rerun_alone_on_the_reference_path(batteries):
    # The acrobot with a lighter elbow link (m2 x 0.90 fails, x 0.925 swings up in the battery), the
    # inertia about the elbow joint kept as the benchmark's battery keeps it.
    arm = realaigym.arm()
    I2_joint = arm.I2 + arm.m2 * arm.lc2 ** 2
    got = batteries["acrobot", 0]["successes"]["model"]["m2"]
    for level, scale in ((6, 0.90), (7, 0.925)):
        m2 = scale * arm.m2
        varied = arm.replace(m2=m2, I2=I2_joint - m2 * arm.lc2 ** 2)
        assert _reference_run("acrobot", arm=varied) == bool(got[level]), (level, scale)
    assert (bool(got[6]), bool(got[7])) == (False, True)        # the pair straddles the edge


def test_delay_and_pulse_runs_rerun_alone_on_the_reference_path(batteries):
    got = batteries["pendubot", 0]["successes"]
    # delays of 22 and 24 ms (the benchmark's int(delay / dt) steps of 2 ms): the last pass and the first failure
    for level in (11, 12):
        steps = int(np.linspace(0.0, 0.04, 21)[level] / 0.002)
        assert _reference_run("pendubot", perturb=Perturbations(delay=steps * 0.002)) == bool(got["delay"][level])
    assert (bool(got["delay"][11]), bool(got["delay"][12])) == (True, False)
    # the one pulse profile of the 50 that throws the pendubot off for good, at seed 0
    failed = [i for i, ok in enumerate(got["perturbations"]) if not ok]
    assert len(failed) == 1
    profile = realaigym.battery.perturbation_profiles("pendubot", 50, np.random.SeedSequence(0).spawn(3)[2])[failed[0]]
    assert _reference_run("pendubot", perturb=Perturbations(profile=profile)) is False


def test_the_docs_default_settings_rows_are_their_battery():
    # (test_robustness.py holds the best_controller and EnergySwingUp rows to their batteries)
    from _docs import table_row
    from twolink.control import TVLQR

    for system in SYSTEMS:
        shown = table_row("underactuated.md", system, "twolink TVLQR, default settings (seed 0)")
        got = realaigym.robustness(TVLQR(realaigym.trajectory(system), system), system, seed=0)
        assert shown == [round(got[k], 1) for k in KEYS] + [round(got["score"], 3)]


def _pushed(system, ctrl, draws=40, seed=7):
    """Successes of the balanced arm pushed at 6 s as the lab's click pushes it (3 N at the tip towards a
    random point, for the lab's pulse time, on both joints: the battery's pulses act on the active one only)."""
    from twolink.app.scenes.swingup import PUSH_FORCE, PUSH_SECONDS

    arm = realaigym.arm()
    up = np.array([math.pi / 2, 0.0])
    tip = arm.fk(up)
    points = tip + np.random.default_rng(seed).uniform(-0.5, 0.5, size=(draws, 2))
    n, k0, width = 6000, 3000, int(round(PUSH_SECONDS / 0.002))
    profile = np.zeros((n, draws, 2))
    for i, p in enumerate(points):
        profile[k0:k0 + width, i] = arm.jacobian(up).T @ (PUSH_FORCE * (p - tip) / np.hypot(*(p - tip)))
    res = simulate(arm, ctrl, q0=np.tile([-math.pi / 2, 0.0], (draws, 1)), qd0=np.zeros((draws, 2)), duration=12.0,
                   dt=0.002, integrator="rk4", torque_limits=realaigym.run_limits(system), substeps=1, record="final",
                   perturb=Perturbations(profile=profile))
    return int(sum(_success(q, qd) for q, qd in zip(res.q[-1], res.qd[-1])))


@pytest.mark.parametrize("system", SYSTEMS)
def test_it_catches_the_labs_pushes_at_least_as_often_as_the_default_settings(system):
    from twolink.control import TVLQR
    from twolink.realaigym.evaluate import BEST_SETTINGS

    best = _pushed(system, realaigym.best_controller(system))
    default = _pushed(system, TVLQR(realaigym.trajectory(system), system))
    never = _pushed(system, TVLQR(realaigym.trajectory(system), system,
                                  **{**BEST_SETTINGS[system], "fallback_level": 1e6}))
    # (seed 7: acrobot 40, 37 and 14 of 40; pendubot 34, 18 and 27 of 40; docs/underactuated.md)
    assert best >= default and best > never, (best, default, never)
    assert best >= 0.6 * 40
