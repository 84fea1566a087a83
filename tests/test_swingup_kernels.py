"""The compiled swing-up laws (twolink._kernels.swingup) against their numpy references.

EnergySwingUp and TVLQR run in the compiled loops (kinds ENERGY_SWINGUP and
TVLQR). Checked here: the law at random states, one step (the compiled
stepper against the numpy reference, to 1e-12); whole 10 s runs in the
protocol; and a compiled batch against its single runs, bit for bit.

Whole runs of the energy law are compared where they are not chaotic: the
acrobot's energy pumping from rest starts on rounding noise (``cos(-pi/2)``
is 6e-17, not 0, so the collocated law's first torques are ~1e-17 N m) and
pumping amplifies a 1-ulp difference between two correct implementations
(numpy's ``cos`` and libm's) to 1e-6 within seconds; the TVLQR runs track a
stable nominal and agree to 1e-13.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from twolink import realaigym, simulate
from twolink.control import TVLQR, EnergySwingUp

SYSTEMS = ("acrobot", "pendubot")


def _kw(system, duration):
    return dict(duration=duration, dt=0.002, integrator="rk4", torque_limits=realaigym.run_limits(system),
                substeps=1)


def _random_states(n, seed):
    rng = np.random.default_rng(seed)
    q = np.stack([rng.uniform(-4.0, 4.0, n), rng.uniform(-4.0, 4.0, n)], axis=-1)
    q[: n // 4] = [math.pi / 2, 0.0] + rng.normal(0.0, 0.05, (n // 4, 2))   # a quarter near the upright
    qd = rng.uniform(-8.0, 8.0, (n, 2))
    qd[: n // 4] = rng.normal(0.0, 0.2, (n // 4, 2))
    return q, qd


@pytest.mark.parametrize("system", SYSTEMS)
@pytest.mark.parametrize("make", ["energy", "tvlqr"])
def test_the_law_at_random_states(system, make):
    arm = realaigym.arm()
    q, qd = _random_states(200, 7)

    def ctrl():
        return EnergySwingUp(system) if make == "energy" else realaigym.best_controller(system)

    ref = simulate(arm, ctrl(), q0=q, qd0=qd, fast=False, **_kw(system, 0.01))
    fast = simulate(arm, ctrl(), q0=q, qd0=qd, **_kw(system, 0.01))
    assert fast.path == "compiled", fast.path_reason
    assert np.max(np.abs(fast.tau - ref.tau)) <= 1e-12 * 6.0
    assert np.max(np.abs(fast.q - ref.q)) <= 1e-12
    # every phase is exercised: some arms balance, some swing (and, for TVLQR, some track)
    tau0 = ref.tau[0]
    assert np.all(tau0[:, 1 - EnergySwingUp(system).active] == 0.0)


@pytest.mark.parametrize("system", SYSTEMS)
def test_tvlqr_whole_runs_are_the_reference(system):
    arm = realaigym.arm()
    kw = _kw(system, 10.0)
    ref = simulate(arm, realaigym.best_controller(system), q0=(-math.pi / 2, 0.0), fast=False, **kw)
    ctrl = realaigym.best_controller(system)
    fast = simulate(arm, ctrl, q0=(-math.pi / 2, 0.0), **kw)
    assert fast.path == "compiled", fast.path_reason
    assert np.max(np.abs(fast.q - ref.q)) <= 1e-12
    assert np.max(np.abs(fast.qd - ref.qd)) <= 1e-11
    assert np.max(np.abs(fast.tau - ref.tau)) <= 1e-12 * 6.0
    assert fast.events == ref.events and ctrl.phase == "balance"
    # the same scores, to the digits the leaderboards print
    X = realaigym.to_benchmark
    a = realaigym.score(ref.t, X(ref.q, ref.qd), ref.tau)
    b = realaigym.score(fast.t, X(fast.q, fast.qd), fast.tau)
    assert b["score"] == pytest.approx(a["score"], abs=1e-9)


def test_energy_whole_run_is_the_reference_where_not_chaotic():
    arm = realaigym.arm()
    kw = _kw("pendubot", 10.0)
    ref = simulate(arm, EnergySwingUp("pendubot"), q0=(-math.pi / 2, 0.0), fast=False, **kw)
    fast = simulate(arm, EnergySwingUp("pendubot"), q0=(-math.pi / 2, 0.0), **kw)
    assert fast.path == "compiled"
    assert np.max(np.abs(fast.q - ref.q)) <= 1e-12
    assert np.max(np.abs(fast.tau - ref.tau)) <= 1e-11
    assert fast.events == ref.events
    # the acrobot's filtered law over its first 0.2 s (before pumping has amplified anything)
    kw = _kw("acrobot", 0.2)
    ref = simulate(arm, EnergySwingUp("acrobot"), q0=(-math.pi / 2, 0.3), qd0=(1.0, 0.0), fast=False, **kw)
    fast = simulate(arm, EnergySwingUp("acrobot"), q0=(-math.pi / 2, 0.3), qd0=(1.0, 0.0), **kw)
    assert np.max(np.abs(fast.tau - ref.tau)) <= 1e-11


@pytest.mark.parametrize("make", ["energy", "tvlqr"])
def test_a_compiled_batch_is_its_single_runs_bit_for_bit(make):
    arm = realaigym.arm()
    system = "acrobot"
    q0 = np.array([[-math.pi / 2, 0.0], [-math.pi / 2, 0.0], [-1.0, 0.5], [math.pi / 2 + 0.05, 0.0]])
    qd0 = np.array([[0.0, 0.0], [0.3, -0.2], [7.0, -7.0], [0.0, 0.0]])

    def ctrl():
        return EnergySwingUp(system) if make == "energy" else TVLQR(realaigym.trajectory(system), system)

    kw = _kw(system, 3.0)
    batch = simulate(arm, ctrl(), q0=q0, qd0=qd0, **kw)
    assert batch.path == "compiled"
    for i in range(len(q0)):
        one = simulate(arm, ctrl(), q0=q0[i], qd0=qd0[i], **kw)
        assert one.path == "compiled"
        assert np.array_equal(batch.q[:, i], one.q) and np.array_equal(batch.tau[:, i], one.tau), i


def test_a_subclass_runs_in_numpy():
    class Mine(TVLQR):
        def torque(self, arm, t, q, qd, f_contact, dt):
            return super().torque(arm, t, q, qd, f_contact, dt)

    res = simulate(realaigym.arm(), Mine(realaigym.trajectory("acrobot")), q0=(-math.pi / 2, 0.0),
                   **_kw("acrobot", 0.1))
    assert res.path != "compiled" and "Mine" in res.path_reason


@pytest.mark.parametrize("system", SYSTEMS)
def test_the_lab_stepper_in_chunks_is_the_reference(system):
    # Simulator.step runs the compiled chunk stepper, which stops at each phase change and hands the
    # arm's phase (and the energy law's filter) back through kernel_update before the next chunk
    from twolink.sim import Simulator

    arm = realaigym.arm()
    ctrl = realaigym.best_controller(system)
    sim = Simulator(arm, ctrl, q0=(-math.pi / 2, 0.0), qd0=(0.0, 0.0), dt=0.002, integrator="rk4",
                    torque_limits=realaigym.run_limits(system), substeps=1)
    qs = [sim.q.copy()]
    for _ in range(50):
        sim.step(100)
        qs.append(sim.q.copy())
    ref = simulate(arm, realaigym.best_controller(system), q0=(-math.pi / 2, 0.0), fast=False, **_kw(system, 10.0))
    assert np.max(np.abs(np.array(qs) - ref.q[::100])) <= 1e-12
    assert ctrl.phase == "balance"
