"""Friction is part of the stiffness guard: a rough wall gets the substeps its sticking friction needs, from a
force bound known before the force builds up, or the run is refused before it starts (issue 13, item 4).

Regularised Coulomb friction sticks like a damper ``mu f_n / v_eps`` along the wall. The old compiled whole
run chose its substeps at the start, when the contact force was still zero, so friction never counted:
``--mu 10`` peaked at 153 N on a 12 N push at dt = 1 ms (41 N at 0.2 ms, 13.8 N at 0.05 ms, substeps 1),
and ``--mu 100`` pressed the end effector through the wall while the run reported phase push and exit 0.
"""

import json

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import twolink as tl
from twolink.cli import main
from twolink.control import Impedance, WallPush
from twolink.sim import Env, Simulator, Wall, simulate

ARM = tl.Arm(1.0, 0.7, 1.0, 1.0)
Q0 = np.radians([0.0, 90.0])
# (a, b, push point): the slanted wall, and a vertical one
WALLS = [((1.5, -0.6), (0.9, 1.3), (1.25, 0.45)), ((1.2, -1.0), (1.2, 1.0), (1.2, 0.3))]
DURATION = 3.2          # move 1 s, approach 1 s at most, then 1.2 s of push


def _depth(wall, ee):
    """Penetration of the end effector into the wall along its normal (m), where it is between the ends."""
    n = wall.normal(ARM.base)
    rel = ee - np.asarray(wall.a)
    along = rel @ wall.tangent
    inside = (along >= 0.0) & (along <= wall.length)
    return np.where(inside, rel @ n, -np.inf)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(mu=st.one_of(st.floats(0.0, 100.0), st.sampled_from([0.0, 0.4, 1.0, 10.0, 100.0])),
       F=st.one_of(st.floats(1.0, 200.0), st.sampled_from([1.0, 12.0, 200.0])),
       which=st.sampled_from([0, 1]))
def test_a_rough_wall_is_pushed_with_F_or_refused_before_the_run(mu, F, which):
    a, b, point = WALLS[which]
    wall = Wall(a, b, friction=mu)
    env = Env([wall])
    try:
        Simulator(ARM, WallPush(wall, point, F), Q0, env=env).check()
    except ValueError as exc:
        # Refused before a single step, with a message that says why and what to change.
        assert f"friction mu = {mu:g} is too stiff for dt = 0.001 s" in str(exc)
        assert "use dt <=" in str(exc) and "friction mu <=" in str(exc)
        with pytest.raises(ValueError, match="friction mu"):
            simulate(ARM, WallPush(wall, point, F), Q0, duration=DURATION, env=env)
        return
    ctrl = WallPush(wall, point, F)
    res = simulate(ARM, ctrl, Q0, duration=DURATION, env=env)   # accepted: it runs to the end at the default dt
    n = wall.normal(ARM.base)
    assert ctrl.phase == "push"
    # After settling the normal force is within 2 % of F ...
    tail = res.t > res.t[-1] - 0.2
    np.testing.assert_allclose(res.f_contact[tail] @ n, F, rtol=0.02)
    # ... and the end effector never went through the wall: at most 5 mm + 2 F / k in, never out the back.
    depth = _depth(wall, res.ee)
    assert np.max(depth) < 0.005 + 2.0 * F / wall.stiffness < wall.thickness
    # No spurious spike on the way: the contact force overshoots F by what a converged run does (13.8 N for
    # F = 12 N at dt = 0.05 ms), not by the 153 N of an unresolved friction damper.
    assert np.max(np.linalg.norm(res.f_contact, axis=1)) <= 1.3 * F + 5.0


@pytest.mark.parametrize("mu, F", [(0.4, 12.0), (1.0, 90.0), (0.5, 180.0), (6.0, 12.0)])
def test_ordinary_friction_is_accepted_at_the_default_dt(mu, F):
    a, b, point = WALLS[0]
    wall = Wall(a, b, friction=mu)
    sim = Simulator(ARM, WallPush(wall, point, F), Q0, env=Env([wall]))
    assert 1 < sim.check() <= 64


def test_the_old_mu_10_case_is_refused_at_the_default_dt_and_right_at_a_small_one(capsys):
    argv = ["simulate", "wall", "--wall", "1.5", "-0.6", "0.9", "1.3", "--at", "1.25", "0.45", "--force", "12",
            "--mu", "10"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "friction mu = 10 is too stiff for dt = 0.001 s" in err
    assert main(argv + ["--dt", "2e-4", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["substeps"] > 1 and out["phase"] == "push"
    assert out["normal_force"] == pytest.approx(12.0, rel=1e-3)
    # The peak force of the accepted run agrees with a run at a quarter of its step (13.8 N, not 153 N).
    wall = Wall((1.5, -0.6), (0.9, 1.3), friction=10.0)
    peaks = []
    for dt in (2e-4, 5e-5):
        res = simulate(ARM, WallPush(wall, (1.25, 0.45), 12.0), Q0, duration=3.5, dt=dt, env=Env([wall]))
        peaks.append(np.max(np.linalg.norm(res.f_contact, axis=1)))
    assert peaks[0] == pytest.approx(peaks[1], rel=0.01) and peaks[1] < 15.0


def test_mu_100_no_longer_passes_through_the_wall(capsys):
    code = main(["simulate", "wall", "--wall", "1.5", "-0.6", "0.9", "1.3", "--at", "1.25", "0.45", "--force", "12",
                 "--mu", "100"])
    assert code == 2 and "friction mu = 100 is too stiff" in capsys.readouterr().err


def test_a_rough_wall_without_a_force_bound_runs_in_the_reference_when_the_force_outgrows_the_start():
    # An impedance controller pulls the end effector into a rough wall: it does not aim at a force, so the
    # substeps chosen at the start (no contact yet) would not hold once it presses. The compiled whole run
    # hands over to the reference, which re-chooses them at every tick; both paths give the same run.
    wall = Wall((1.2, -1.0), (1.2, 1.0), friction=0.3)
    ctrl = lambda: Impedance(200.0, 40.0, (1.3, 0.3))  # noqa: E731  rest point 10 cm behind the wall
    q0 = ARM.ik((1.0, 0.3))
    fast = simulate(ARM, ctrl(), q0, duration=0.35, env=Env([wall]))
    ref = simulate(ARM, ctrl(), q0, duration=0.35, env=Env([wall]), fast=False)
    assert ref.substeps > 1
    assert fast.substeps == ref.substeps
    np.testing.assert_allclose(fast.q, ref.q, rtol=0, atol=1e-10)
    assert np.max(_depth(wall, fast.ee)) < wall.thickness


def test_the_guard_counts_the_force_bound_the_capabilities_resolved():
    # The simulator hands the guard the bound its controller's capabilities resolved, once, when it was
    # assigned; the guard's public function reads the same bound off a controller, and counts 0 N without one.
    from twolink import guard

    wall = Wall((1.2, -1.0), (1.2, 1.0), friction=1.0)
    env = Env([wall])
    ctrl = WallPush(wall, (1.2, 0.3), 90.0)
    sim = Simulator(ARM, ctrl, Q0, env=env)
    bound = 2.0 * 90.0 + ctrl.approach_force   # WallPush's: twice F plus the approach force
    assert sim.capabilities.contact_force_bound() == ctrl.contact_force_bound() == bound
    zero = np.zeros(2)
    pushed = guard.contact_substeps(ARM, env, sim.dt, "rk4", zero, f_bound=bound)
    assert sim.check() == pushed == guard.contact_substeps(ARM, env, sim.dt, "rk4", zero, ctrl)
    assert guard.contact_substeps(ARM, env, sim.dt, "rk4", zero) < pushed   # no bound: 0 N counted

    class Duck:
        """A controller that is no twolink Controller and declares no optional capability."""

        def reset(self, arm, t, q, qd):
            pass

        def torque(self, arm, t, q, qd, f_contact, dt):
            return np.zeros(2)

        def rates(self, arm):
            return (0.0, 0.0)

    duck = Simulator(ARM, Duck(), Q0, env=env)
    assert duck.capabilities.contact_force_bound is None and not duck.capabilities.kinematic
    assert duck.check() == guard.contact_substeps(ARM, env, duck.dt, "rk4", zero)
    duck.step(3)
    assert np.all(np.isfinite(duck.q))
