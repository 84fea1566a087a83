"""Compiled chunks of Simulator.step against the numpy reference loop.

Each test drives two simulators through the same sequence of ``step(k)``
calls and live edits, the way the lab does (new targets, gains, rest point,
drag point, release, push force), one with the compiled chunk steppers and
one with ``fast=False`` (the numpy reference loop), and compares everything
a caller can read after every call: state, latched torque, saturation,
contact force, substeps, time, and the controller's phase and integral. The
compiled side must also really have run (a stepper that declined everything
would pass trivially). Speed is never tested here (see benchmarks/).
"""

from __future__ import annotations

import numpy as np
import pytest

import twolink
from _lockstep import close, drive, same_state
from twolink import Arm
from twolink.control import ComputedTorque, Impedance, KinematicFollower, PDGravity, WallPush
from twolink.sim import Env, SimulationError, Simulator, Wall

pytest.importorskip("numba")

ARM = Arm(1.0, 0.7, 1.0, 1.0)
MODEL = Arm(1.0, 0.7, 1.3, 0.8)          # a wrong mass estimate for the controller
WALL = Wall((1.3, -0.5), (1.3, 1.0))
Q0 = (0.5, 0.9)


@pytest.fixture
def counted(monkeypatch):
    """Counts, per controller type, the steps the compiled stepper ran."""
    assert twolink._kernels.load("step") is not None
    kern = twolink.sim.fast
    counts = {}
    fn = kern.advance_simulator

    def wrapped(s, n):
        done = fn(s, n)
        key = None if s.controller is None else type(s.controller)
        counts[key] = counts.get(key, 0) + done
        return done

    monkeypatch.setattr(kern, "advance_simulator", wrapped)
    return counts


def _pair(make, **kwargs):
    """A compiled and a reference simulator with equal, separately built controllers."""
    fast = Simulator(kwargs.pop("arm", ARM), make(), **kwargs)
    ref = Simulator(fast.arm, make(), fast=False, **kwargs)
    return fast, ref


def _same(fast, ref, where=""):
    same_state(fast, ref, where)
    cf, cr = fast.controller, ref.controller
    if cr is not None:
        assert cf.phase == cr.phase, f"phase {where}: {cf.phase} vs {cr.phase}"
        if getattr(cr, "integral", None) is not None:
            close(cf.integral, cr.integral, f"integral {where}")


def _drive(fast, ref, script):
    drive(fast, ref, script, _same)


CHUNKS = [1, 10, 7, 10, 3, 10, 10, 2, 10, 10]   # the lab's history sampling makes chunks of <= 10


# ------------------------------------------------------------ computed torque
def test_computed_torque_with_retargets_hold_and_saturation(counted):
    def retarget(p, tf=None):
        return lambda s: s.retarget(p, **({} if tf is None else {"tf": tf}))

    fast, ref = _pair(lambda: ComputedTorque(target=(1.2, 0.5), tf=0.3, ki=50.0, model=MODEL), q0=Q0,
                      torque_limits=(40.0, 15.0))
    script = (CHUNKS * 4 + [retarget((0.4, 1.2))] + CHUNKS * 2 + [retarget((3.0, 3.0), tf=0.2)]  # out of reach
              + CHUNKS * 3 + [retarget((-0.5, -0.9), tf=0.15)] + CHUNKS * 2 + [retarget((1.0, 0.2))]
              + [1] * 20 + CHUNKS * 4)
    _drive(fast, ref, script)
    assert ref.controller.phase == "hold"
    assert counted[ComputedTorque] > 0.95 * ref.steps_taken
    # The limits did clip during the run (the test covers saturation, not only free motion).
    _drive(fast, ref, [retarget((-1.2, 0.9), tf=0.1), 5])
    assert np.any(ref.saturated)


def test_computed_torque_with_a_slower_controller_period(counted):
    # control_dt = 3 dt: ticks fall inside chunks at every offset, the torque is held in between.
    fast, ref = _pair(lambda: ComputedTorque(target=(0.9, 0.9), tf=0.25), q0=Q0, control_dt=3e-3,
                      integrator="semi-implicit-euler")
    _drive(fast, ref, CHUNKS * 4 + [lambda s: s.retarget((1.3, -0.3))] + CHUNKS * 3)
    assert counted[ComputedTorque] > 0.95 * ref.steps_taken


def test_hold_controllers(counted):
    # The wall scene's "stop here": computed torque to the current angles; and PD with gravity compensation.
    fast, ref = _pair(lambda: ComputedTorque(q_goal=(0.2, 1.1), tf=0.2), q0=Q0, qd0=(1.0, -2.0))
    _drive(fast, ref, CHUNKS * 5)
    assert ref.controller.phase == "hold"
    fast, ref = _pair(lambda: PDGravity(kp=60.0, model=MODEL), q0=Q0, qd0=(1.0, -2.0))
    _drive(fast, ref, CHUNKS * 5)
    fast, ref = _pair(lambda: PDGravity(q_goal=(1.0, 0.3), kp=(80.0, 40.0), tf=0.2), q0=Q0)
    _drive(fast, ref, CHUNKS * 5)
    assert ref.controller.phase == "hold"
    assert counted[PDGravity] > 0.95 * 2 * ref.steps_taken


# ------------------------------------------------------------ impedance
def test_impedance_in_every_phase_with_live_edits(counted):
    def ctl(fn):
        return lambda s: fn(s.controller, s)

    fast, ref = _pair(lambda: Impedance(k=400.0, b=20.0, rest=(1.0, 0.5), tf=0.2, hold=0.05, model=MODEL,
                                        kp=(500.0, 300.0), kd=(40.0, 30.0)),
                      q0=Q0, torque_limits=30.0)
    script = (CHUNKS * 2
              + [ctl(lambda c, s: c.move_to(s.arm, (0.6, 1.1), s.t, s.q, s.qd))] + CHUNKS * 4  # move, hold, release
              + [ctl(lambda c, s: c.set_gains(k=900.0, b=45.0))] + CHUNKS
              + [ctl(lambda c, s: setattr(c, "rest", np.array([0.8, -0.4])))] + CHUNKS * 2
              + [ctl(lambda c, s: c.grab((1.2, 0.3)))] + CHUNKS)
    for i in range(12):   # drag along a circle, one new point per "frame"
        p = (1.0 + 0.3 * np.cos(0.4 * i), 0.5 + 0.3 * np.sin(0.4 * i))
        script += [ctl(lambda c, s, p=p: c.drag(p)), 10, 6]
    script += ([ctl(lambda c, s: c.release())] + CHUNKS * 2
               + [ctl(lambda c, s: c.move_to(s.arm, (1.5, 0.2), s.t, s.q, s.qd, tf=0.1, hold=0.0))] + [5]
               + [ctl(lambda c, s: c.move_to(s.arm, (0.3, 0.9), s.t, s.q, s.qd))]   # replan mid-move
               + CHUNKS * 3)
    _drive(fast, ref, script)
    assert ref.controller.phase == "spring"
    assert counted[Impedance] > 0.95 * ref.steps_taken


def test_impedance_matrix_gains_without_gravity_compensation(counted):
    K = [[600.0, 150.0], [150.0, 300.0]]
    B = [[25.0, 5.0], [5.0, 15.0]]
    fast, ref = _pair(lambda: Impedance(k=K, b=B, rest=(0.9, 0.7), gravity_compensation=False), q0=Q0)
    _drive(fast, ref, CHUNKS * 4)
    assert counted[Impedance] == ref.steps_taken


# ------------------------------------------------------------ wall push
def test_wall_push_through_all_phases_with_live_force(counted):
    env = Env([WALL, Wall((-1.0, 1.4), (1.0, 1.6))])   # a second wall the arm never touches

    fast, ref = _pair(lambda: WallPush(WALL, (1.3, 0.4), 20.0, tf=0.4), q0=Q0, env=env)
    _drive(fast, ref, [10] * 200)
    assert ref.controller.phase == "push"
    _drive(fast, ref, [lambda s: s.controller.set_force(35.0)] + [10] * 60 + [7, 3, 1])
    n = WALL.normal(ARM.base)
    assert abs(float(ref.f_contact @ n) - 35.0) < 0.5   # and it does push with F
    assert counted[WallPush] > 0.95 * ref.steps_taken


def test_passive_fall_onto_a_wall_is_substepped(counted):
    # Stiff enough for 2 substeps at dt = 1 ms; a much stiffer bounce would amplify rounding past 1e-12.
    stiff = Wall((-2.0, -0.6), (2.0, -0.6), stiffness=2e5, damping=500.0)
    fast, ref = _pair(lambda: None, q0=(-0.3, 0.2), env=Env([stiff]))
    _drive(fast, ref, CHUNKS * 6)
    assert ref.substeps > 1 and np.any(ref.f_contact != 0.0)
    assert counted[None] == ref.steps_taken


def test_walls_with_friction_are_left_to_the_reference(counted):
    rough = Wall((1.3, -0.5), (1.3, 1.0), friction=0.3)
    fast, ref = _pair(lambda: WallPush(rough, (1.3, 0.4), 20.0, tf=0.3), q0=Q0, env=Env([rough]))
    _drive(fast, ref, [10] * 10)
    assert counted.get(WallPush, 0) == 0


# ------------------------------------------------------------ kinematic
def test_kinematic_follower(counted, monkeypatch):
    # A kinematic controller's chunks skip to their last step in the simulator itself (no kernel).
    skip = Simulator._skip_kinematic

    def wrapped(s, n):
        done = skip(s, n)
        counted[KinematicFollower] = counted.get(KinematicFollower, 0) + done
        return done

    monkeypatch.setattr(Simulator, "_skip_kinematic", wrapped)
    fast, ref = _pair(lambda: KinematicFollower(target=(1.0, 1.0), steps=12, step_time=0.02), q0=Q0)
    script = CHUNKS * 3 + [lambda s: s.retarget((0.2, -1.2))] + CHUNKS * 2
    script += [lambda s: setattr(s.controller, "steps", 30), lambda s: s.retarget((1.5, 0.1))] + CHUNKS * 9
    _drive(fast, ref, script)
    assert ref.controller.phase == "hold"
    assert counted[KinematicFollower] == ref.steps_taken


# ------------------------------------------------------------ errors
def test_divergence_raises_at_the_same_step():
    fast, ref = _pair(lambda: None, arm=Arm(1.0, 0.7, 1.0, 1.0, g=0.0), q0=(0.0, 0.0), qd0=(0.0, 3000.0))
    errors = []
    for s in (fast, ref):
        with pytest.raises(SimulationError, match="diverged at t = ") as info:
            s.step(10)
        errors.append(info.value.t)
    assert errors[0] == errors[1] == pytest.approx(0.003)
    _same(fast, ref, "at the divergence")


def test_the_stiffness_guard_trips_at_the_same_tick(counted):
    # Location move with spring gains too stiff for dt: the move runs, the release tick refuses them.
    def make():
        c = Impedance(k=500.0, b=20.0, rest=(1.0, 0.5), location=(0.7, 1.0), tf=0.05)
        return c

    fast, ref = _pair(make, q0=Q0)
    _drive(fast, ref, [10, lambda s: s.controller.set_gains(k=5e7)])
    for s in (fast, ref):
        with pytest.raises(ValueError, match="too stiff for a control period"):
            for _ in range(20):
                s.step(10)
    _same(fast, ref, "where the guard tripped")
    assert ref.controller.phase == "spring" and ref.steps_taken == 51
    # Entering drag with a coupling too stiff for dt is refused at the next tick, by both.
    fast, ref = _pair(lambda: Impedance(k=500.0, b=20.0, rest=(1.0, 0.5), drag_k=5e7), q0=Q0)
    _drive(fast, ref, [10, lambda s: s.controller.drag((1.1, 0.6))])
    for s in (fast, ref):
        with pytest.raises(ValueError, match="too stiff for a control period"):
            s.step(10)
    _same(fast, ref, "drag refused")


def test_fast_false_and_batches_use_the_reference(counted):
    s = Simulator(ARM, ComputedTorque(target=(1.0, 1.0)), q0=Q0, fast=False)
    s.step(10)
    b = Simulator(ARM, ComputedTorque(target=(1.0, 1.0)), q0=[Q0, (0.1, 0.2)])
    b.step(10)
    assert counted.get(ComputedTorque, 0) == 0


# ------------------------------------------------- joint friction, a rotor and a passive joint
@pytest.mark.parametrize("limits", [(40.0, 15.0), (0.0, 15.0), (40.0, 0.0)], ids=["actuated", "acrobot", "pendubot"])
def test_chunks_of_a_frictional_arm_with_a_passive_joint(counted, limits):
    rough = ARM.replace(b1=0.4, b2=0.2, cf1=0.3, cf2=0.15, Ir=0.003, gr=6.0)
    fast, ref = _pair(lambda: ComputedTorque(target=(1.2, 0.5), tf=0.3, model=rough), arm=rough, q0=Q0,
                      qd0=(1.0, -2.0), torque_limits=limits)
    _drive(fast, ref, CHUNKS * 6)
    assert counted[ComputedTorque] > 0.95 * ref.steps_taken
    for j in range(2):
        if limits[j] == 0.0:
            assert fast.tau[j] == 0.0 and ref.tau[j] == 0.0 and fast.saturated[j]
