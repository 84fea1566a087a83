"""Batched simulate: the arms-inner loop against the numpy reference, bit-identity, recording, memory.

* The batch loop (``twolink._kernels.sim.run_batch``) equals the numpy reference loop of
  ``simulate(..., fast=False)`` to 1e-12 for every controller it runs, with the reference's
  batch semantics (global phase switches, per-batch gains, limits, substeps, control period).
* An arm's run does not depend on the batch it is in: the same arm alone (the single-arm loop
  ``run``), in batches of 7, 256 and 1000 (across a block boundary), through the batch loop
  forced for one arm, and with the run cut into segments gives the same bits.
* ``record="final"`` and ``record=K`` keep exactly the rows of ``record="all"``, in both
  compiled loops and in numpy; bad values and recordings too large for memory are refused.

Speed is never tested here (see benchmarks/).
"""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

import twolink
from _lockstep import same_run
from twolink import Arm
from twolink.control import ComputedTorque, Impedance, PDGravity, WallPush
from twolink.sim import Env, SimulationError, Simulator, Wall, simulate

kern = pytest.importorskip("twolink._kernels.sim")
from twolink._kernels._math import SINCOS_MAX  # noqa: E402
from twolink._kernels.layout import BLOCK  # noqa: E402
from twolink.sim import fast as sim_fast  # noqa: E402

ARM = Arm(1.0, 0.7, 1.0, 1.0)
MODEL = Arm(1.0, 0.7, 1.2, 0.9)
ARRAYS = ("q", "qd", "tau", "f_contact", "saturated")


@pytest.fixture
def loops(monkeypatch):
    """Counts the calls of each compiled loop (so that a test knows which one ran)."""
    calls = {"run": 0, "run_batch": 0}
    for name in calls:
        fn = getattr(kern, name)

        def wrapped(*args, _fn=fn, _name=name):
            calls[_name] += 1
            return _fn(*args)

        monkeypatch.setattr(kern, name, wrapped)
    return calls


def _close(fast, ref):
    """Every recorded array agrees to 1e-12 of its own scale; saturation, time and events exactly."""
    same_run(fast, ref)
    assert fast.events == ref.events


def _both(make, **kwargs):
    fast = simulate(ARM, make(), fast=True, **kwargs)
    ref = simulate(ARM, make(), fast=False, **kwargs)
    return fast, ref


def _get(run, name):
    return np.asarray(run[name] if isinstance(run, dict) else getattr(run, name))


def _same_bits(a, b, what=""):
    """The same arrays, bit for bit (``-0.0`` and ``0.0`` differ)."""
    for name in ARRAYS:
        x, y = _get(a, name), _get(b, name)
        assert x.shape == y.shape, f"{name} {what}"
        assert x.tobytes() == y.tobytes(), f"{name} differs {what}: max {np.max(np.abs(x.astype(float) - y)):.3g}"


def _q0(B, seed=0):
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(-0.6, 0.9, B), rng.uniform(0.4, 2.2, B)]), rng.normal(0.0, 0.5, (B, 2))


# ------------------------------------------------------- against the reference
@pytest.mark.parametrize("integrator, substeps, control_dt", [("rk4", None, None), ("rk4", 3, 6e-3),
                                                              ("semi-implicit-euler", 2, 2e-3)])
def test_batch_passive_equals_reference(loops, integrator, substeps, control_dt):
    q0, qd0 = _q0(9)
    fast, ref = _both(lambda: None, q0=q0, qd0=qd0, duration=0.4, dt=2e-3, integrator=integrator,
                      substeps=substeps, control_dt=control_dt, torque_limits=1.0)
    assert loops["run_batch"] >= 1 and loops["run"] == 0
    _close(fast, ref)


def test_batch_passive_into_walls_equals_reference(loops):
    env = Env(walls=[Wall((1.2, -2.0), (1.2, 2.0), damping=20.0), ((-2.0, -1.2), (2.0, -1.2))])
    q0, qd0 = _q0(6, seed=1)
    fast, ref = _both(lambda: None, q0=q0, qd0=qd0 * 4.0, duration=1.0, env=env)
    assert loops["run_batch"] >= 1
    assert np.max(np.linalg.norm(ref.f_contact, axis=-1)) > 1.0  # they did touch
    _close(fast, ref)


def test_batch_computed_torque_equals_reference(loops):
    q0, qd0 = _q0(11, seed=2)
    targets = np.column_stack([np.linspace(0.4, 1.2, 11), np.linspace(1.0, -0.5, 11)])
    kp = np.linspace(150.0, 500.0, 11)[:, None]
    # The quintic plans end at different times; the batch switches to hold at the latest (global).
    make = lambda: ComputedTorque(target=targets, tf=np.linspace(0.2, 0.35, 11), kp=kp, ki=30.0, model=MODEL)  # noqa: E731
    fast, ref = _both(make, q0=q0, qd0=qd0, duration=0.5, control_dt=2e-3, torque_limits=(25.0, 8.0))
    assert loops["run_batch"] >= 1
    assert np.any(ref.saturated) and [e[1] for e in ref.events] == ["hold"]
    _close(fast, ref)


def test_batch_computed_torque_on_a_line_plan_equals_reference(loops):
    # A Cartesian line is followed through IK: the plan is sampled in numpy, a segment at a time.
    q0 = np.array([[0.0, np.pi / 2], [0.2, 1.4], [-0.1, 1.7]])
    make = lambda: ComputedTorque(target=[[0.3, 1.2], [0.6, 1.0], [0.2, 1.1]], tf=0.2, path="line")  # noqa: E731
    fast, ref = _both(make, q0=q0, duration=0.3)
    assert loops["run_batch"] >= 1
    _close(fast, ref)
    seg = sim_fast.run_simulator(Simulator(ARM, make(), q0=q0), 300, segment=7)
    _same_bits(seg, fast, "(segments of 7 steps)")


def test_batch_pd_gravity_and_impedance_equal_reference(loops):
    q0, qd0 = _q0(5, seed=3)
    fast, ref = _both(lambda: PDGravity(q_goal=q0[::-1] * 0.5, kp=np.linspace(20, 60, 5)[:, None], tf=0.2,
                                        model=MODEL), q0=q0, qd0=qd0, duration=0.4)
    assert [e[1] for e in ref.events] == ["hold"]
    _close(fast, ref)
    K = np.array([[300.0, 40.0], [40.0, 120.0]])
    for make in (lambda: Impedance(k=np.linspace(50, 400, 5), b=np.linspace(2, 30, 5), rest=(0.9, 0.6),
                                   model=MODEL),
                 lambda: Impedance(k=K, b=np.eye(2) * 12.0, rest=(0.8, 0.8), gravity_compensation=False)):
        fast, ref = _both(make, q0=q0, qd0=qd0, duration=0.5, torque_limits=(12.0, 6.0))
        _close(fast, ref)
    assert loops["run_batch"] >= 3 and loops["run"] == 0


def test_batch_wall_push_switches_when_every_arm_touches(loops):
    # The reference pushes when every arm's measured force passes the threshold (np.all): the arm
    # starting farthest away decides when the batch switches, and the compiled loop must agree.
    env = Env(walls=[((1.5, -1.0), (1.5, 1.5))])
    q0 = np.array([[0.2, 0.9], [1.2, -1.0], [-0.2, 1.3]])  # elbows up and down: they touch at different times
    make = lambda: WallPush(wall=env.walls[0], point=(1.5, 0.3), force=8.0, tf=0.4)  # noqa: E731
    fast, ref = _both(make, q0=q0, duration=2.0, env=env)
    assert loops["run_batch"] >= 1
    assert [e[1] for e in ref.events] == ["approach", "push"]
    _close(fast, ref)
    # The switch comes at the first tick at which every arm's force passes the threshold, not before.
    k = int(round((ref.events[1][0] - ref.t[0]) / ref.dt)) - 1
    f_n, threshold = ref.f_contact[:, :, 0], make().threshold
    assert np.all(f_n[k] > threshold) and not np.all(f_n[k - 1] > threshold)
    assert np.any(f_n[k - 1] > threshold)   # some arm touched earlier and waited
    c1, c2 = make(), make()
    simulate(ARM, c1, q0=q0, duration=2.0, env=env)
    simulate(ARM, c2, q0=q0, duration=2.0, env=env, fast=False)
    assert c1.phase == c2.phase == "push"


def test_batch_declines_what_the_reference_must_do():
    # dop853 and friction go to numpy; a diverging batch raises the reference's error.
    sim = Simulator(ARM, None, q0=np.zeros((3, 2)), integrator="dop853")
    assert sim_fast.run_simulator(sim, 10) is None
    rough = Env(walls=[Wall((1.2, -2.0), (1.2, 2.0), friction=0.1)])
    assert sim_fast.run_simulator(Simulator(ARM, None, q0=np.zeros((3, 2)), env=rough), 10) is None
    qd0 = np.zeros((4, 2))
    qd0[2] = (2e4, 0.0)
    assert sim_fast.run_simulator(Simulator(ARM, None, q0=np.zeros((4, 2)), qd0=qd0), 10) is None
    with pytest.raises(SimulationError, match="diverged"):
        simulate(ARM, None, q0=np.zeros((4, 2)), qd0=qd0, duration=0.1)


def test_batch_with_an_angle_beyond_the_polynomial_range():
    # One arm past SINCOS_MAX takes libm in its block; the reference agrees, and the other arms keep
    # the bits they have in a batch without it.
    q0, qd0 = _q0(6, seed=4)
    q0[4] = (SINCOS_MAX + 3.0, 0.4)
    ctrl = lambda: Impedance(k=100.0, b=10.0, rest=(0.9, 0.6))  # noqa: E731
    fast, ref = _both(ctrl, q0=q0, qd0=qd0, duration=0.3)
    # The reference rounds q1 + q2 before its cosine: at 1e5 rad that is up to 1e-11 rad of angle.
    for name in ("q", "qd", "tau"):
        np.testing.assert_allclose(getattr(fast, name), getattr(ref, name), rtol=0, atol=1e-9)
    keep = [0, 1, 2, 3, 5]
    alone = simulate(ARM, ctrl(), q0=q0[keep], qd0=qd0[keep], duration=0.3)
    for name in ARRAYS:
        assert getattr(fast, name)[:, keep].tobytes() == getattr(alone, name).tobytes(), name


# ------------------------------------------------------------- bit-identity
def _embedded(B, pos, q0, qd0, seed):
    """A batch of B arms with arm ``(q0, qd0)`` at position ``pos``, the others random."""
    Q, QD = _q0(B, seed)
    Q[pos], QD[pos] = q0, qd0
    return Q, QD


CASES = {
    "passive": (lambda B, pos: None, {}),
    "computed torque": (lambda B, pos: ComputedTorque(target=_targets(B, pos), tf=0.2, kp=300.0, ki=20.0,
                                                      model=MODEL), {"torque_limits": (20.0, 6.0)}),
    "impedance": (lambda B, pos: Impedance(k=_per_arm(B, pos, 250.0), b=_per_arm(B, pos, 15.0), rest=(0.9, 0.5)),
                  {"control_dt": 2e-3}),
    "passive, walls, euler": (lambda B, pos: None, {"env": Env(walls=[((1.1, -2.0), (1.1, 2.0))]),
                                                    "integrator": "semi-implicit-euler", "dt": 5e-4}),
}


def _targets(B, pos):
    if B == 1:
        return (0.7, 1.1)
    t = np.column_stack([np.linspace(0.3, 1.3, B), np.full(B, 0.8)])
    t[pos] = (0.7, 1.1)
    return t


def _per_arm(B, pos, value):
    if B == 1:
        return value
    v = np.linspace(0.5, 1.5, B) * value
    v[pos] = value
    return v


@pytest.mark.parametrize("case", list(CASES))
def test_an_arm_gives_the_same_bits_in_any_batch(case):
    make, kwargs = CASES[case]
    q0, qd0 = np.array([0.35, 1.1]), np.array([0.8, -1.5])
    runs = {1: simulate(ARM, make(1, 0), q0=q0, qd0=qd0, duration=0.3, **kwargs)}
    n = len(runs[1].t) - 1
    for B, pos in ((7, 3), (256, 255), (1000, BLOCK + 88)):
        Q, QD = _embedded(B, pos, q0, qd0, seed=B)
        res = simulate(ARM, make(B, pos), q0=Q, qd0=QD, duration=0.3, record=10, **kwargs)
        runs[B] = {name: getattr(res, name)[:, pos] for name in ARRAYS}
    alone = runs[1]
    thinned = {name: getattr(alone, name)[::10] for name in ARRAYS}
    for B in (7, 256, 1000):
        _same_bits(runs[B], thinned, f"(batch of {B})")
    # The batch loop forced onto the single arm, and cut into segments, gives the same bits too.
    forced = sim_fast.run_simulator(Simulator(ARM, make(1, 0), q0=q0, qd0=qd0, **_sim_kwargs(kwargs)), n,
                                batch_loop=True, segment=37)
    _same_bits(forced, alone, "(batch loop, one arm, segments of 37)")


def _sim_kwargs(kwargs):
    return {k: v for k, v in kwargs.items() if k in ("env", "integrator", "dt", "control_dt", "torque_limits")}


def test_segments_and_blocks_do_not_change_a_wall_push():
    # A wall push's switch depends on the whole batch, so its bits are the batch's: they must not
    # depend on how the run is cut into calls.
    env = Env(walls=[((1.5, -1.0), (1.5, 1.5))])
    q0 = np.array([[0.2, 0.9], [1.2, -1.0], [-0.2, 1.3]])  # elbows up and down: they touch at different times
    runs = [sim_fast.run_simulator(Simulator(ARM, WallPush(wall=env.walls[0], point=(1.5, 0.3), force=8.0, tf=0.4),
                                         q0=q0, env=env), 1500, segment=seg) for seg in (None, 1, 250)]
    assert all(r is not None for r in runs)
    for r in runs[1:]:
        _same_bits(r, runs[0])
        assert r.events == runs[0].events


# ---------------------------------------------------------------- recording
@pytest.mark.parametrize("fast, B", [(True, 1), (True, 5), (False, 5)])
@pytest.mark.parametrize("record", ["final", 1, 7, 100, 400, 401, 1000])
def test_record_keeps_the_rows_of_a_full_recording(fast, B, record):
    q0, qd0 = _q0(B, seed=5)
    q0, qd0 = (q0[0], qd0[0]) if B == 1 else (q0, qd0)
    make = lambda: ComputedTorque(target=(0.8, 0.9), tf=0.2)  # noqa: E731
    full = simulate(ARM, make(), q0=q0, qd0=qd0, duration=0.4, fast=fast)
    part = simulate(ARM, make(), q0=q0, qd0=qd0, duration=0.4, fast=fast, record=record)
    n = len(full.t) - 1
    rows = [n] if record == "final" else sorted(set(range(0, n + 1, record)) | {n})
    for name in ARRAYS + ("ee", "ee_vel"):
        assert getattr(part, name).tobytes() == getattr(full, name)[rows].tobytes(), name
    np.testing.assert_array_equal(part.t, full.t[rows])
    assert part.events == full.events  # every step is watched whatever is kept
    s, f = part.summary(), full.summary()
    assert s["duration"] == pytest.approx(f["duration"], rel=1e-15)
    assert s["final_q"] == f["final_q"] and s["energy_end"] == f["energy_end"]
    if record in ("final", 1):
        assert part.record == ("final" if record == "final" else "all")
    else:
        assert part.record == record and s["record"] == record and s["steps"] == n
    assert ("energy_start" in s) == (record != "final")


@pytest.mark.parametrize("record", [0, -1, "x", 1.5, True, None, [10]])
def test_bad_record_values_are_refused_by_name(record):
    with pytest.raises(ValueError, match=r"record must be 'all', 'final' or a whole number of steps K >= 1, got"):
        simulate(ARM, None, q0=(0.1, 0.2), duration=0.01, record=record)


def test_a_recording_too_large_for_memory_is_refused_up_front(monkeypatch):
    q0 = np.zeros((100_000, 2))   # 1e5 arms x 1e6 steps: about 10 TB for every step
    with pytest.raises(ValueError, match=r"^record='all' \(every step of 100000 arm\(s\) over 1000000 steps\) would "
                                         r"need 9\.8e\+03 GB, more than the [\d.]+ GB a run may record here \(half of "
                                         r"this machine's memory\); pass record=\d+ or more \(a row every \d+ steps: "
                                         r"[\d.]+ GB\), or record='final' for the final state alone \(0\.0098 GB\)$"):
        simulate(ARM, None, q0=q0, duration=1000.0, dt=1e-3)
    # The suggested stride fits, and one less would not.
    monkeypatch.setattr(twolink.sim.run, "record_memory_limit", lambda: 100 * 9808)
    with pytest.raises(ValueError, match=r"pass record=1011 or more \(a row every 1011 steps"):
        simulate(ARM, None, q0=np.zeros((100, 2)), duration=100.0, record=10)
    simulate(ARM, None, q0=np.zeros((100, 2)), duration=0.2, dt=2e-3, record="final")
    # Only the final state fits, then nothing does.
    monkeypatch.setattr(twolink.sim.run, "record_memory_limit", lambda: 10_000)
    with pytest.raises(ValueError, match=r"^record=50 \(a row every 50 steps of 100 arm\(s\) over 10 steps\) would "
                                         r"need 1\.96e-05 GB, more than the 1e-05 GB .*; pass record='final' for the "
                                         r"final state alone \(9\.81e-06 GB\)$"):
        simulate(ARM, None, q0=np.zeros((100, 2)), duration=0.01, record=50)
    monkeypatch.setattr(twolink.sim.run, "record_memory_limit", lambda: 5_000)
    with pytest.raises(ValueError, match=r"even record='final' needs 9\.81e-06 GB: simulate fewer arms per call$"):
        simulate(ARM, None, q0=np.zeros((100, 2)), duration=0.01, record="final")


def test_ten_thousand_arms_for_ten_seconds_fit_well_under_a_gigabyte():
    # The example, in a fresh process: 1e4 arms x 1e4 steps, every 100th step kept. A short run of the
    # same kind first, so that loading (or, on a cold cache, compiling) the kernels is not counted: numpy's
    # allocations are traced by tracemalloc, and the run's peak must stay far below what `record="all"` would
    # need (1e4 x 1e4 x 10 float64 = 8 GB). The whole process, interpreter and kernels included, under 1 GB.
    code = ("import resource, tracemalloc, numpy as np, twolink; "
            "arm = twolink.Arm(1.0, 0.7, 1.0, 1.0); "
            "q0 = np.column_stack([np.linspace(-0.5, 1.0, 10000), np.full(10000, 0.8)]); "
            "twolink.simulate(arm, None, q0=q0[:64], duration=0.2, record=100); "
            "tracemalloc.start(); "
            "res = twolink.simulate(arm, None, q0=q0, duration=10.0, record=100); "
            "peak = tracemalloc.get_traced_memory()[1]; "
            "assert res.q.shape == (101, 10000, 2); "
            "print(peak, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    traced, rss = r.stdout.split()
    run_mb, peak_mb = int(traced) / 2**20, int(rss) / 1024   # ru_maxrss is in KiB on Linux
    kept_mb = 101 * 10000 * 10 * 8 / 2**20                    # q, qd, tau, f_contact, ee (2 each), kept rows
    assert kept_mb <= run_mb < 3 * kept_mb + 50, f"the run allocated {run_mb:.0f} MB (kept rows {kept_mb:.0f} MB)"
    assert peak_mb < 1000, f"peak RSS {peak_mb:.0f} MB"


def test_the_batch_loop_reports_progress():
    seen = []
    simulate(ARM, None, q0=np.zeros((4, 2)), duration=0.5, callback=lambda done, total: seen.append((done, total)))
    assert seen[-1] == (500, 500) and len(seen) >= 50
    assert all(a[0] < b[0] for a, b in zip(seen, seen[1:]))


# ------------------------------------------------------- against another engine
def test_a_batch_agrees_with_mujoco_rollout_to_1e_9_rad():
    # The benchmark's anchor: mujoco.rollout of the model Arm.to_mjcf() writes (RK4 at the same dt, open loop,
    # zero torque) from the same start states. Two engines, the same equations: the final states agree to
    # rounding (about 1e-14 rad here); 1e-9 rad is the bound.
    mujoco = pytest.importorskip("mujoco")
    rollout = pytest.importorskip("mujoco.rollout")
    B, n, dt = 300, 1000, 1e-3
    q0, qd0 = _q0(B, seed=11)
    model = mujoco.MjModel.from_xml_string(ARM.to_mjcf(timestep=dt))
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    x0 = np.zeros((B, mujoco.mj_stateSize(model, spec)))   # (time, qpos, qvel) for this model
    x0[:, 1:3], x0[:, 3:5] = q0, qd0
    with rollout.Rollout(nthread=0) as r:
        state, _ = r.rollout(model, mujoco.MjData(model), x0, np.zeros((1, 1, model.nu)), nstep=n)
    res = simulate(ARM, None, q0=q0, qd0=qd0, duration=n * dt, dt=dt, record="final")
    assert res.q.shape == (1, B, 2)
    np.testing.assert_allclose(state[:, -1, 0], n * dt, rtol=1e-12)
    assert np.max(np.abs(res.q[-1] - state[:, -1, 1:3])) < 1e-9
    assert np.max(np.abs(res.qd[-1] - state[:, -1, 3:5])) < 1e-8
    # Not vacuous: the arms moved far from where they started.
    assert np.min(np.max(np.abs(res.q[-1] - q0), axis=1)) > 0.05
