"""The simulator: integrator accuracy against scipy, energy, contact statics, batching, guards."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import twolink as tl
from twolink.control import ComputedTorque, Impedance, KinematicFollower, PDGravity
from twolink.sim import Env, SimulationError, Simulator, Wall, simulate, step


def _reference(arm, q0, duration):
    """Independent reference: scipy DOP853 on the public Arm.forward_dynamics, tight tolerance."""
    def rhs(_t, y):
        return np.concatenate([y[2:], arm.forward_dynamics(y[:2], y[2:], np.zeros(2))])

    sol = solve_ivp(rhs, (0.0, duration), np.r_[q0, 0.0, 0.0], method="DOP853", rtol=1e-13, atol=1e-13)
    return sol.y[:2, -1], sol.y[2:, -1]


ARM11 = tl.Arm(1.0, 1.0, 1.0, 1.0)


def test_energy_drift_passive_rk4():
    res = simulate(ARM11, None, (0.3, 0.5), duration=10.0, dt=1e-3, fast=False)
    e = res.energy()
    assert e[0] == pytest.approx(27.49, abs=0.005)
    drift = np.max(np.abs(e - e[0]))
    assert drift <= 2e-8 * e[0], drift / e[0]


def test_rk4_converges_at_fourth_order():
    # Max error over the run against a dense scipy DOP853 reference (1e-13 tolerances).
    def rhs(_t, y):
        return np.concatenate([y[2:], ARM11.forward_dynamics(y[:2], y[2:], np.zeros(2))])

    ts = np.linspace(0.0, 1.0, 21)
    ref = solve_ivp(rhs, (0.0, 1.0), [0.3, 0.5, 0.0, 0.0], method="DOP853", rtol=1e-13, atol=1e-13, t_eval=ts).y.T
    errs = []
    for dt in (0.01, 0.005, 0.0025):
        res = simulate(ARM11, None, (0.3, 0.5), duration=1.0, dt=dt, fast=False)
        idx = np.round(ts / dt).astype(int)
        errs.append(np.max(np.abs(np.c_[res.q[idx], res.qd[idx]] - ref)))
    ratios = [errs[0] / errs[1], errs[1] / errs[2]]
    assert all(13.0 < r < 19.0 for r in ratios), ratios


def test_semi_implicit_euler_is_first_order():
    q_ref, qd_ref = _reference(ARM11, np.array([0.3, 0.5]), 0.5)
    errs = []
    for dt in (2e-3, 1e-3, 5e-4):
        res = simulate(ARM11, None, (0.3, 0.5), duration=0.5, dt=dt, integrator="semi-implicit-euler")
        errs.append(np.linalg.norm(np.r_[res.q[-1] - q_ref, res.qd[-1] - qd_ref]))
    ratios = [errs[0] / errs[1], errs[1] / errs[2]]
    assert all(1.7 < r < 2.3 for r in ratios), ratios


def test_dop853_agrees_with_rk4_under_control():
    arm = tl.Arm(1.0, 0.7, 1.0, 1.0)
    runs = {}
    for integ in ("rk4", "dop853"):
        ctrl = ComputedTorque(target=(0.6, -0.8), tf=0.3)
        runs[integ] = simulate(arm, ctrl, np.radians([0.0, 90.0]), duration=0.3, dt=2e-3, integrator=integ)
    np.testing.assert_allclose(runs["rk4"].q, runs["dop853"].q, rtol=0, atol=2e-8)
    np.testing.assert_allclose(runs["rk4"].qd, runs["dop853"].qd, rtol=0, atol=2e-7)


def test_step_is_a_pure_transition_matching_simulator():
    arm = tl.Arm(1.0, 0.7, 1.0, 1.0)
    q, qd = np.array([0.3, 0.5]), np.zeros(2)
    res = simulate(arm, None, q, duration=0.05, dt=1e-3, fast=False)
    for _ in range(50):
        q, qd = step(arm, q, qd, np.zeros(2), 1e-3)
    np.testing.assert_array_equal(q, res.q[-1])
    np.testing.assert_array_equal(qd, res.qd[-1])


def test_simulator_steps_equal_simulate_and_time_is_counted():
    arm = tl.Arm(1.0, 0.7, 1.0, 1.0)
    q0 = np.radians([10.0, 80.0])
    res = simulate(arm, ComputedTorque(target=(1.0, 0.5), tf=0.2), q0, duration=0.25, fast=False)
    # Stepped in chunks of 10 the numpy loop gives the bits of the whole run; the compiled stepper (its
    # polynomial sincos is within a few ulp of libm) agrees with it to the kernels' 1e-12.
    ref = Simulator(arm, ComputedTorque(target=(1.0, 0.5), tf=0.2), q0, fast=False)
    sim = Simulator(arm, ComputedTorque(target=(1.0, 0.5), tf=0.2), q0)
    for _ in range(25):
        ref.step(10)
        sim.step(10)
    assert sim.t == pytest.approx(0.25, abs=1e-15) and ref.t == sim.t
    np.testing.assert_array_equal(ref.q, res.q[-1])
    np.testing.assert_allclose(sim.q, res.q[-1], rtol=1e-12, atol=0)
    snap = sim.snapshot()
    snap.q[0] = 99.0  # a copy: the simulator is untouched
    assert sim.q[0] != 99.0
    np.testing.assert_allclose(snap.ee, arm.fk(sim.q))


@pytest.mark.parametrize("batch", [(3,), (2, 2)])
def test_batched_runs_equal_single_runs(batch):
    rng = np.random.default_rng(1)
    arm = tl.Arm(1.0, 0.7, 1.0, 1.0)
    q0 = rng.uniform(-1, 1, size=batch + (2,))
    qd0 = rng.uniform(-1, 1, size=batch + (2,))
    res = simulate(arm, None, q0, qd0, duration=0.05)
    assert res.q.shape == (51,) + batch + (2,)
    for idx in np.ndindex(*batch):
        single = simulate(arm, None, q0[idx], qd0[idx], duration=0.05)
        np.testing.assert_allclose(res.q[(slice(None),) + idx], single.q, rtol=0, atol=1e-14)


def test_torque_limits_clip_and_report():
    arm = tl.Arm(1.0, 0.7, 1.0, 1.0)
    res = simulate(arm, ComputedTorque(target=(0.0, 1.5), tf=0.3), np.radians([-90.0, 0.0]), duration=0.5,
                   torque_limits=(20.0, 8.0))
    assert np.all(np.abs(res.tau) <= np.array([20.0, 8.0]) + 1e-12)
    assert res.saturated.any()
    assert res.summary()["saturated_fraction"] > 0
    with pytest.raises(ValueError, match="torque_limits"):
        simulate(arm, None, (0, 0), duration=0.01, torque_limits=(-1.0, 2.0))


def test_control_period_holds_torque():
    arm = tl.Arm(1.0, 0.7, 1.0, 1.0)
    res = simulate(arm, ComputedTorque(target=(1.0, 0.5), tf=0.2), np.radians([0.0, 90.0]), duration=0.1,
                   dt=1e-3, control_dt=5e-3)
    tau = res.tau[:-1].reshape(20, 5, 2)
    np.testing.assert_array_equal(tau, np.broadcast_to(tau[:, :1], tau.shape))
    assert not np.allclose(tau[0, 0], tau[10, 0])
    with pytest.raises(ValueError, match="control_dt must be a whole multiple of dt"):
        simulate(arm, None, (0, 0), duration=0.01, dt=1e-3, control_dt=2.5e-3)


def test_stiff_contact_is_substepped_and_never_gains_energy():
    # A passive arm dropped on a damped floor can only lose energy; a stiff contact
    # integrated with too large a step would pump energy in.
    arm = tl.Arm(1.0, 0.7, 1.0, 1.0)
    q0 = arm.ik([0.9, -1.19])
    floor = Wall((-3.0, -1.2), (3.0, -1.2), stiffness=1e7, damping=200.0)
    res = simulate(arm, None, q0, duration=0.3, dt=1e-3, env=Env([floor]))
    assert res.substeps > 1
    assert np.any(res.f_contact[:, 1] < -1.0)  # it did touch
    e = res.energy()
    assert np.max(e) <= e[0] * (1 + 1e-6)
    too_stiff = Wall((-3.0, -1.2), (3.0, -1.2), stiffness=1e12)
    with pytest.raises(ValueError, match=r"too stiff for dt = 0.01 s.*use dt <="):
        simulate(arm, None, q0, duration=0.05, dt=1e-2, env=Env([too_stiff]))


def test_gains_too_stiff_for_the_control_period_are_refused():
    arm = tl.Arm(1.0, 0.7, 1.0, 1.0)
    q0 = arm.ik([1.1, 0.4])
    with pytest.raises(ValueError, match=r"too stiff for a control period of 0.001 s.*<= "):
        simulate(arm, Impedance(1e7, 0.0, (1.0, 0.5)), q0, duration=0.05, dt=1e-3)
    # Stiff but sampled fast enough: it runs and springs towards the rest point.
    res = simulate(arm, Impedance(1e5, 200.0, (1.0, 0.5)), q0, duration=0.1, dt=2e-4)
    assert np.linalg.norm(res.ee[-1] - [1.0, 0.5]) < 1e-3


class _NegativeDamping(tl.control.Controller):
    """Pumps energy in: tau = G(q) + c qd with c > 0."""

    def torque(self, arm, t, q, qd, f_contact, dt):
        return arm.gravity(q) + 5.0 * qd

    def rates(self, arm):
        return (0.0, 5.0 * 24.0)


class _NaNController(tl.control.Controller):
    def torque(self, arm, t, q, qd, f_contact, dt):
        return np.full(2, np.nan) if t > 0.01 else np.zeros(2)


def test_divergence_raises_simulation_error():
    arm = tl.Arm(1.0, 0.7, 1.0, 1.0)
    with pytest.raises(SimulationError, match="diverged at t = "):
        simulate(arm, _NegativeDamping(), (0.3, 0.5), (0.1, 0.1), duration=20.0, dt=2e-3)
    with pytest.raises(SimulationError, match=r"diverged at t = 0.012 s"):
        simulate(arm, _NaNController(), (0.3, 0.5), duration=1.0)
    assert issubclass(SimulationError, RuntimeError)


def test_arm_pressing_on_a_wall_is_in_static_balance():
    # PD to a goal behind a frictionless wall: at rest the motor torque minus gravity
    # must equal J^T f_contact, and the contact force must be normal to the wall.
    arm = tl.Arm(1.0, 0.7, 1.0, 1.0)
    wall = Wall((1.1, -1.0), (1.1, 1.0))
    q_goal = arm.ik([1.3, 0.2])
    ctrl = PDGravity(q_goal=q_goal, kp=100.0, tf=0.5)
    res = simulate(arm, ctrl, arm.ik([0.8, 0.0]), duration=3.0, env=Env([wall]))
    assert np.max(np.abs(res.qd[-1])) < 2e-5
    f, q = res.f_contact[-1], res.q[-1]
    assert f[0] > 10.0 and abs(f[1]) < 1e-12
    np.testing.assert_allclose(res.tau[-1] - arm.gravity(q), arm.static_torque(q, f), rtol=1e-4, atol=1e-4)
    # Penetration equals f / k.
    assert res.ee[-1, 0] == pytest.approx(1.1 + f[0] / 2e4, abs=1e-9)


def test_friction_slows_sliding():
    arm = tl.Arm(1.0, 0.7, 1.0, 1.0)
    q0 = arm.ik([0.9, -1.19])
    runs = {}
    for mu in (0.0, 0.8):
        floor = Wall((-3.0, -1.2), (3.0, -1.2), damping=100.0, friction=mu)
        runs[mu] = simulate(arm, None, q0, duration=0.6, env=Env([floor]))
    # Friction acts against the tangential sliding: the tip travels less along x.
    travel = {mu: np.ptp(r.ee[:, 0]) for mu, r in runs.items()}
    assert travel[0.8] < travel[0.0]
    f = runs[0.8].f_contact
    touching = np.abs(f[:, 1]) > 1.0
    assert np.all(np.abs(f[touching, 0]) <= 0.8 * np.abs(f[touching, 1]) + 1e-9)


def test_kinematic_controller_sets_state_and_zero_torque():
    arm = tl.Arm(1.0, 0.7, 1.0, 1.0)
    res = simulate(arm, KinematicFollower(target=(0.2, 1.2), steps=5, step_time=0.01), np.radians([0, 90]),
                   duration=0.1)
    assert res.kinematic
    np.testing.assert_array_equal(res.tau, 0.0)
    assert res.summary()["max_abs_torque"] is None


def test_result_io_roundtrip(tmp_path):
    arm = tl.Arm(1.0, 0.7, 1.0, 1.0)
    res = simulate(arm, None, (0.3, 0.5), duration=0.02)
    res.to_csv(tmp_path / "r.csv")
    data = np.genfromtxt(tmp_path / "r.csv", delimiter=",", names=True)
    np.testing.assert_allclose(data["q1"], res.q[:, 0], rtol=1e-9)
    np.testing.assert_allclose(data["ee_y"], res.ee[:, 1], rtol=1e-9, atol=1e-12)
    res.to_npz(tmp_path / "r.npz")
    z = np.load(tmp_path / "r.npz")
    np.testing.assert_array_equal(z["qd"], res.qd)
    assert float(z["arm_l2"]) == 0.7
    s = res.summary()
    assert s["samples"] == 21 and s["duration"] == pytest.approx(0.02)


def test_ee_arrays_match_arm_kinematics():
    arm = tl.Arm(1.2, 0.5, 1.0, 2.0, base=(0.3, -0.1))
    res = simulate(arm, None, (0.3, 0.5), (1.0, -2.0), duration=0.05)
    np.testing.assert_allclose(res.ee, arm.fk(res.q), atol=1e-15)
    np.testing.assert_allclose(res.ee_vel, arm.ee_velocity(res.q, res.qd), atol=1e-14)


def test_settle_time():
    arm = tl.Arm(1.0, 0.7, 1.0, 1.0)
    res = simulate(arm, None, (0.3, 0.5), duration=0.01)
    res.ee = np.linspace([1.0, 0.0], [0.0, 0.0], len(res.t))  # moves to the origin linearly
    assert res.settle_time([0.0, 0.0], 0.25) == pytest.approx(0.008)  # first sample inside
    assert np.isnan(res.settle_time([5.0, 0.0], 0.1))


@pytest.mark.parametrize("kwargs, match", [
    (dict(dt=0.0), r"dt must be in \(0, inf\)"),
    (dict(dt=-1e-3), r"dt must be in \(0, inf\)"),
    (dict(duration=0.0), r"duration must be in \(0, inf\)"),
    (dict(integrator="euler"), "integrator must be one of rk4, semi-implicit-euler, dop853"),
])
def test_bad_parameters(kwargs, match):
    with pytest.raises(ValueError, match=match):
        simulate(tl.Arm(1.0, 0.7, 1.0, 1.0), None, (0.0, 0.0), **{"duration": 0.1, **kwargs})


def test_wall_validation():
    with pytest.raises(ValueError, match="wall must have a nonzero length"):
        Wall((1.0, 1.0), (1.0, 1.0))
    with pytest.raises(ValueError, match=r"wall stiffness must be in \(0, inf\)"):
        Wall((1.0, 0.0), (1.0, 1.0), stiffness=-5.0)
    with pytest.raises(ValueError, match="lies on the line of the wall"):
        Wall((-1.0, 0.0), (1.0, 0.0)).normal((0.5, 0.0))
    w = Wall((1.0, -1.0), (1.0, 1.0))
    np.testing.assert_allclose(w.normal((0.0, 0.0)), [1.0, 0.0])
    np.testing.assert_allclose(w.normal((2.0, 0.0)), [-1.0, 0.0])
    np.testing.assert_allclose(w.project([[0.0, 5.0], [3.0, 0.2]]), [[1.0, 1.0], [1.0, 0.2]])
    # Walls given as point pairs are turned into default walls, anything else is refused by name.
    env = Env([((1.0, -1.0), (1.0, 1.0)), w])
    assert env.walls == (w, w)
    with pytest.raises(ValueError, match=r"each of walls must be a Wall or \(\(x1, y1\), \(x2, y2\)\), got 3"):
        Env([3])


def test_docstring_examples():
    import doctest

    import twolink.sim
    import twolink.trajectory

    for mod in (twolink.sim.run, twolink.trajectory):  # (simulate lives in twolink.sim.run)
        result = doctest.testmod(mod)
        assert result.attempted > 0 and result.failed == 0, mod.__name__


# ------------------------------------------------------------ which path ran, and why
def test_result_says_which_path_ran_and_why():
    from twolink import _kernels

    ref = simulate(ARM11, None, (0.3, 0.5), duration=0.05, fast=False)
    assert (ref.path, ref.path_reason) == ("reference", "fast=False")
    dop = simulate(ARM11, None, (0.3, 0.5), duration=0.05, integrator="dop853")
    assert dop.path == "reference" and "dop853" in dop.path_reason
    kin = simulate(ARM11, KinematicFollower(target=(1.2, 0.8), steps=10), (0.3, 0.5), duration=0.05)
    assert kin.path == "reference" and "kinematic" in kin.path_reason
    if not _kernels.enabled():
        pytest.skip("compiled kernels off")
    one = simulate(ARM11, None, (0.3, 0.5), duration=0.05)
    batch = simulate(ARM11, PDGravity(q_goal=(0.1, 0.2)), np.zeros((3, 2)), duration=0.05)
    assert (one.path, batch.path) == ("compiled", "compiled")
    assert one.path_reason == "one arm: the time loop" and batch.path_reason == "a batch: arms in SIMD lanes"
    np.testing.assert_allclose(one.q, ref.q, rtol=0, atol=1e-12)


def test_a_subclass_that_overrides_the_law_runs_it_on_the_reference_path():
    class Limp(PDGravity):
        def torque(self, arm, t, q, qd, f_contact, dt):
            return np.zeros(2)

    res = simulate(ARM11, Limp(q_goal=(1.0, 0.2)), (0.3, 0.5), duration=0.1)
    assert res.path == "reference"
    assert res.path_reason == "Limp overrides PDGravity.torque; the compiled law is PDGravity's own"
    # Its own law ran (zero torque: the passive arm's reference, bit for bit), not PDGravity's compiled one.
    passive = simulate(ARM11, None, (0.3, 0.5), duration=0.1, fast=False)
    assert res.q.tobytes() == passive.q.tobytes()
    # The stepper does the same: capabilities are resolved when the controller is assigned.
    s = Simulator(ARM11, None, (0.3, 0.5))
    assert s.capabilities.kernel_spec is None and s.capabilities.reason == ""
    s.controller = Limp(q_goal=(1.0, 0.2))
    assert s.capabilities.kernel_spec is None and "overrides PDGravity.torque" in s.capabilities.reason
    s.controller = PDGravity(q_goal=(1.0, 0.2))
    assert s.capabilities.kernel_spec is not None and s.capabilities.reason == ""


def test_capabilities_of_a_user_controller():
    from twolink.control import UserController

    ctrl = UserController(lambda t, q, qd, goal, arm: -qd, period=0.01)
    s = Simulator(ARM11, ctrl, (0.3, 0.5))
    caps = s.capabilities
    assert caps.held_torque == ctrl.held_torque and caps.sense == ctrl.sense and caps.kernel_spec is None
    assert caps.reason == "UserController has no compiled law" and not caps.kinematic
