"""The exported model files, loaded by other engines and compared with Arm.

``Arm.to_mjcf()`` is loaded by MuJoCo; ``Arm.to_urdf()`` by MuJoCo's URDF
importer and by Pinocchio. Each engine builds its own rigid-body model from
the file's masses, lengths and inertias and computes the mass matrix and the
forward dynamics with its own algorithms (MuJoCo: CRB and its LDL solve;
Pinocchio: CRBA and ABA). Those are compared with Arm at seeded random states
to 1e-12 relative, for arms with non-uniform centres of mass and inertias,
offset bases, and with and without gravity. The joint limits are read back
from the loaded models.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from _arms import random_arm  # noqa: E402
from twolink import Arm, export  # noqa: E402
from twolink.workspace import JointLimits  # noqa: E402

TOL = 1e-12
N_STATES = 100


def make_arms():
    rng = np.random.default_rng(15)
    arms = [
        Arm(1.0, 0.7, 1.0, 1.0),                                              # uniform rods, g = 9.81
        Arm(0.8, 0.8, 1.5, 0.5, g=0.0, base=(0.3, -0.2)),                     # no gravity, offset base
        Arm(0.5, 1.3, 2.0, 0.4, lc1=-0.1, lc2=1.0, I1=0.02, I2=0.3, g=3.7, base=(-1.0, 2.0)),
    ]
    for _ in range(3):
        arms.append(random_arm(rng))
    return arms


ARMS = make_arms()
IDS = [f"arm{i}" for i in range(len(ARMS))]


def states(seed):
    rng = np.random.default_rng(seed)
    return (rng.uniform(-np.pi, np.pi, (N_STATES, 2)), rng.uniform(-5, 5, (N_STATES, 2)),
            rng.normal(0, 10, (N_STATES, 2)))


def rel(ours, theirs, floor):
    """Largest per-state error relative to the reference norm (at least ``floor``).

    The states are seeded and none of them has a nearly cancelling qdd, so
    the plain relative error is used (``floor`` 1e-300).
    """
    ours, theirs = np.asarray(ours), np.asarray(theirs)
    axes = tuple(range(1, theirs.ndim))
    err = np.sqrt(np.sum((ours - theirs) ** 2, axis=axes))
    return float(np.max(err / np.maximum(np.sqrt(np.sum(theirs ** 2, axis=axes)), floor)))


# ------------------------------------------------------------------ MuJoCo
def full_mass_matrix(m, d):
    M = np.zeros((m.nv, m.nv))
    try:
        mujoco.mj_fullM(m, d, M)           # MuJoCo >= 3.4 signature
    except TypeError:
        mujoco.mj_fullM(m, M, d.qM)        # older releases
    return M


def mujoco_dynamics(model, q, qd, tau):
    """MuJoCo's mass matrix and qacc at each state (torques applied through the joints)."""
    data = mujoco.MjData(model)
    Ms, qacc = [], []
    for i in range(len(q)):
        data.qpos[:] = q[i]
        data.qvel[:] = qd[i]
        data.qfrc_applied[:] = tau[i]
        mujoco.mj_forward(model, data)
        Ms.append(full_mass_matrix(model, data))
        qacc.append(data.qacc.copy())
    return np.array(Ms), np.array(qacc)


def check_against(arm, M, qacc, q, qd, tau):
    assert rel(M, arm.mass_matrix(q), 1e-300) < TOL
    assert rel(qacc, arm.forward_dynamics(q, qd, tau), 1e-300) < TOL


@pytest.mark.parametrize("arm", [Arm(1.0, 0.7, 1.0, 1.0, b1=0.4, b2=0.15),
                                 Arm(0.5, 1.3, 2.0, 0.4, lc1=-0.1, lc2=1.0, I1=0.02, I2=0.3, g=3.7, b1=2.0,
                                     b2=0.01, Ir=0.03, gr=0.0)], ids=["damped", "damped_rotor_gr0"])
def test_mjcf_damping_agrees_in_mujoco(arm):
    # Viscous damping is the joints' damping, and a rotor with gr = 0 (no coupling) the shoulder's armature:
    # MuJoCo's qdd equals twolink's to 1e-12 of max |qdd| at random states.
    text = arm.to_mjcf()
    model = mujoco.MjModel.from_xml_string(text)
    np.testing.assert_array_equal(model.dof_damping, [arm.b1, arm.b2])
    np.testing.assert_array_equal(model.dof_armature, [arm.Ir, 0.0])
    q, qd, tau = states(4)
    M, qacc = mujoco_dynamics(model, q, qd, tau)
    ours = arm.forward_dynamics(q, qd, tau)
    assert np.max(np.abs(qacc - ours)) <= 1e-12 * np.max(np.abs(ours))
    assert np.max(np.abs(arm.replace(b1=0.0, b2=0.0).forward_dynamics(q, qd, tau) - ours)) > 1e-3   # it mattered
    assert "not carried: the smooth Coulomb friction" in text
    assert ("is the shoulder's armature" in text) == (arm.Ir > 0.0)


def test_exports_say_what_they_cannot_carry():
    arm = Arm(1.0, 0.7, 1.0, 1.0, b1=0.4, cf1=0.2, Ir=0.01, gr=6.0)
    mj, ur = arm.to_mjcf(), arm.to_urdf()
    for text in (mj, ur):
        assert "<!-- not carried: the smooth Coulomb friction cf atan(100 qd) (cf1=0.2, cf2=0.0) and the coupled " \
               "rotor inertia" in text
    model = mujoco.MjModel.from_xml_string(mj)
    assert list(model.dof_armature) == [0.0, 0.0] and list(model.dof_frictionloss) == [0.0, 0.0]
    assert '<dynamics damping="0.4" friction="0"/>' in ur and '<dynamics damping="0" friction="0"/>' in ur


@pytest.mark.parametrize("arm", ARMS, ids=IDS)
def test_mjcf_dynamics_agree_in_mujoco(arm):
    model = mujoco.MjModel.from_xml_string(arm.to_mjcf())
    assert (model.nq, model.nv, model.nu) == (2, 2, 2)
    q, qd, tau = states(1)
    M, qacc = mujoco_dynamics(model, q, qd, tau)
    check_against(arm, M, qacc, q, qd, tau)
    # the motors apply the joint torque itself
    data = mujoco.MjData(model)
    data.qpos[:], data.qvel[:], data.ctrl[:] = q[0], qd[0], tau[0]
    mujoco.mj_forward(model, data)
    np.testing.assert_array_equal(data.qacc, qacc[0])


@pytest.mark.parametrize("arm", ARMS, ids=IDS)
def test_urdf_dynamics_agree_in_mujoco(arm):
    model = mujoco.MjModel.from_xml_string(arm.to_urdf())
    assert (model.nq, model.nv) == (2, 2)
    model.opt.gravity[:] = (0.0, -arm.g, 0.0)       # URDF has no gravity: the consumer sets it
    q, qd, tau = states(2)
    M, qacc = mujoco_dynamics(model, q, qd, tau)
    check_against(arm, M, qacc, q, qd, tau)


def test_mjcf_options_and_parameters():
    arm = ARMS[2]
    model = mujoco.MjModel.from_xml_string(arm.to_mjcf(timestep=2.5e-4))
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    assert model.opt.timestep == 2.5e-4
    np.testing.assert_array_equal(model.opt.gravity, [0.0, -arm.g, 0.0])
    np.testing.assert_array_equal(model.body_mass[1:], [arm.m1, arm.m2])
    np.testing.assert_array_equal(model.body_ipos[1:, 0], [arm.lc1, arm.lc2])
    np.testing.assert_array_equal(model.body_pos[1], [*arm.base, 0.0])
    np.testing.assert_array_equal(model.body_pos[2], [arm.l1, 0.0, 0.0])
    # the planar inertia is the moment about z, the hinge axis (MuJoCo sorts the principal moments)
    np.testing.assert_allclose(model.body_inertia[1:].max(axis=1), [arm.I1, arm.I2], rtol=1e-15)
    for name in ("shoulder", "elbow"):
        np.testing.assert_array_equal(model.jnt_axis[model.joint(name).id], [0.0, 0.0, 1.0])
    np.testing.assert_array_equal(model.dof_damping, 0.0)
    np.testing.assert_array_equal(model.dof_armature, 0.0)
    np.testing.assert_array_equal(model.dof_frictionloss, 0.0)
    np.testing.assert_array_equal(model.geom_contype, 0)          # nothing collides
    np.testing.assert_array_equal(model.geom_conaffinity, 0)
    assert not model.jnt_limited.any()
    data = mujoco.MjData(model)
    data.qpos[:] = (0.4, -1.1)
    mujoco.mj_forward(model, data)
    np.testing.assert_allclose(data.site_xpos[model.site("tip").id, :2], arm.fk([0.4, -1.1]), rtol=0,
                               atol=1e-15 * 4)


def test_mjcf_rk4_rollout_matches_simulate():
    # MuJoCo's RK4 at the file's timestep and twolink's RK4 at the same dt integrate the same
    # equations, so one second of passive motion agrees to rounding.
    from twolink import simulate

    arm = ARMS[2]
    model = mujoco.MjModel.from_xml_string(arm.to_mjcf(timestep=1e-3))
    data = mujoco.MjData(model)
    q0, qd0 = np.array([0.3, 0.5]), np.array([-1.0, 2.0])
    data.qpos[:], data.qvel[:] = q0, qd0
    for _ in range(1000):
        mujoco.mj_step(model, data)
    res = simulate(arm, None, q0=q0, qd0=qd0, duration=1.0, dt=1e-3)
    np.testing.assert_allclose(data.qpos, res.q[-1], rtol=0, atol=1e-9)
    np.testing.assert_allclose(data.qvel, res.qd[-1], rtol=0, atol=1e-9)


def test_point_mass_links_stay_within_the_documented_floor():
    # MuJoCo refuses zero inertias: I = 0 is written as INERTIA_FLOOR of the link's inertia about its joint
    arm = Arm(1.0, 0.8, 1.0, 0.5, I1=0.0, I2=0.0, g=9.81)
    model = mujoco.MjModel.from_xml_string(arm.to_mjcf())
    q, qd, tau = states(3)
    M, qacc = mujoco_dynamics(model, q, qd, tau)
    assert rel(M, arm.mass_matrix(q), 1e-300) < 5 * export.INERTIA_FLOOR
    assert rel(qacc, arm.forward_dynamics(q, qd, tau), 1e-300) < 50 * export.INERTIA_FLOOR


# --------------------------------------------------------------- Pinocchio
pin = pytest.importorskip("pinocchio")


def pin_model(text, gravity):
    model = pin.buildModelFromXML(text)
    model.gravity.linear = np.asarray(gravity, dtype=float)
    return model, model.createData()


def pin_configuration(model, q):
    """Pinocchio's q of twolink's angles: (cos, sin) for a continuous joint, the angle for a revolute."""
    parts = []
    for j, angle in zip(model.joints[1:], q):
        parts += [math.cos(angle), math.sin(angle)] if j.nq == 2 else [angle]
    return np.array(parts)


def pin_dynamics(model, data, q, qd, tau):
    Ms, qdd = [], []
    for i in range(len(q)):
        qp = pin_configuration(model, q[i])
        M = pin.crba(model, data, qp)
        Ms.append(np.triu(M) + np.triu(M, 1).T)       # crba fills the upper triangle
        qdd.append(pin.aba(model, data, qp, qd[i], tau[i]).copy())
    return np.array(Ms), np.array(qdd)


@pytest.mark.parametrize("arm", ARMS, ids=IDS)
def test_urdf_dynamics_agree_in_pinocchio(arm):
    model, data = pin_model(arm.to_urdf(), (0.0, -arm.g, 0.0))
    assert [j.shortname() for j in model.joints[1:]] == ["JointModelRUBZ"] * 2   # continuous: free rotation
    q, qd, tau = states(4)
    M, qdd = pin_dynamics(model, data, q, qd, tau)
    check_against(arm, M, qdd, q, qd, tau)


@pytest.mark.parametrize("arm", ARMS[:3], ids=IDS[:3])
def test_urdf_z_up_needs_only_the_usual_gravity(arm):
    text = arm.to_urdf(JointLimits((-3.0, 3.0), (-3.0, 3.0)), z_up=True)
    model, data = pin_model(text, (0.0, 0.0, -arm.g))
    q, qd, tau = states(5)
    q = np.clip(q, -3.0, 3.0)             # inside the limits, which MuJoCo enforces
    M, qdd = pin_dynamics(model, data, q, qd, tau)
    check_against(arm, M, qdd, q, qd, tau)
    # twolink (x, y) is world (x, z)
    pin.framesForwardKinematics(model, data, pin_configuration(model, q[0]))
    tip = data.oMf[model.getFrameId("tip")].translation
    x, y = arm.fk(q[0])
    np.testing.assert_allclose(tip, [x, 0.0, y], rtol=0, atol=1e-14)
    # and MuJoCo's importer, with its default gravity (0, 0, -9.81), agrees for an arm with g = 9.81
    if arm.g == 9.81:
        mj = mujoco.MjModel.from_xml_string(text)
        M, qacc = mujoco_dynamics(mj, q, qd, tau)
        check_against(arm, M, qacc, q, qd, tau)


def test_urdf_tip_frame_is_the_end_effector():
    arm = ARMS[2]
    model, data = pin_model(arm.to_urdf(), (0.0, -arm.g, 0.0))
    q = states(6)[0]
    for qi in q[:10]:
        pin.framesForwardKinematics(model, data, pin_configuration(model, qi))
        np.testing.assert_allclose(data.oMf[model.getFrameId("tip")].translation[:2], arm.fk(qi), rtol=0,
                                   atol=1e-14)


# ------------------------------------------------------------- joint limits
def test_relative_limits_appear_in_every_engine():
    arm = ARMS[2]
    lim = JointLimits((-1.0, 1.5), (0.25, 2.0))
    mj = mujoco.MjModel.from_xml_string(arm.to_mjcf(lim))
    np.testing.assert_array_equal(mj.jnt_limited, [1, 1])
    np.testing.assert_array_equal(mj.jnt_range, [[-1.0, 1.5], [0.25, 2.0]])
    mju = mujoco.MjModel.from_xml_string(arm.to_urdf(lim))
    np.testing.assert_array_equal(mju.jnt_limited, [1, 1])
    np.testing.assert_array_equal(mju.jnt_range, [[-1.0, 1.5], [0.25, 2.0]])
    model, data = pin_model(arm.to_urdf(lim, effort=40.0, velocity=6.0), (0.0, -arm.g, 0.0))
    assert model.nq == 2                                       # revolute joints: one angle each
    np.testing.assert_array_equal(model.lowerPositionLimit, [-1.0, 0.25])
    np.testing.assert_array_equal(model.upperPositionLimit, [1.5, 2.0])
    np.testing.assert_array_equal(model.effortLimit, [40.0, 40.0])
    np.testing.assert_array_equal(model.velocityLimit, [6.0, 6.0])
    # limits do not change the dynamics inside them
    q, qd, tau = states(7)
    q = np.stack([np.clip(q[:, 0], -1.0, 1.5), np.clip(q[:, 1], 0.25, 2.0)], -1)
    M, qdd = pin_dynamics(model, data, q, qd, tau)
    check_against(arm, M, qdd, q, qd, tau)


def test_one_limited_joint_and_a_full_turn_is_free():
    arm = ARMS[0]
    lim = JointLimits(None, (-2.0, 2.0 + 2 * math.pi))   # q1 free; q2 spans a full turn: free too
    mj = mujoco.MjModel.from_xml_string(arm.to_mjcf(lim))
    assert not mj.jnt_limited.any()
    lim = JointLimits(None, (-2.0, 2.0))
    mj = mujoco.MjModel.from_xml_string(arm.to_mjcf(lim))
    np.testing.assert_array_equal(mj.jnt_limited, [0, 1])
    assert 'type="continuous"' in arm.to_urdf(lim) and 'type="revolute"' in arm.to_urdf(lim)


def test_absolute_limits_become_a_tendon_in_mjcf():
    arm = ARMS[2]
    lim = JointLimits.mini_project()           # 35..145 deg for link 1 and link 2 from +x
    model = mujoco.MjModel.from_xml_string(arm.to_mjcf(lim))
    lo, hi = math.radians(35.0), math.radians(145.0)
    np.testing.assert_array_equal(model.jnt_limited, [1, 0])
    np.testing.assert_allclose(model.jnt_range[0], [lo, hi], rtol=1e-15)
    assert model.ntendon == 1 and model.tendon_limited[0]
    np.testing.assert_allclose(model.tendon_range[0], [lo, hi], rtol=1e-15)
    # the tendon's length is link 2's absolute angle q1 + q2
    data = mujoco.MjData(model)
    data.qpos[:] = (0.9, 0.8)
    mujoco.mj_forward(model, data)
    assert data.ten_length[0] == pytest.approx(1.7, rel=1e-15)
    # an arm inside the box feels no limit force; one beyond link 2's range is pushed back
    data.qpos[:] = (1.0, 0.5)
    mujoco.mj_forward(model, data)
    assert data.nefc == 0
    data.qpos[:] = (1.0, 2.0)
    mujoco.mj_forward(model, data)
    assert data.nefc == 1 and data.qfrc_constraint[0] < 0.0


def test_absolute_limits_refused_by_urdf_unless_exact():
    arm = ARMS[0]
    with pytest.raises(ValueError, match=r"absolute q2 range .* q1 \+ q2, which URDF cannot express"):
        arm.to_urdf(JointLimits.mini_project())
    # with link 2's angle free, the absolute box is a box on q1 alone: exact
    text = arm.to_urdf(JointLimits((0.1, 0.2), None, "absolute"))
    model = mujoco.MjModel.from_xml_string(text)
    np.testing.assert_array_equal(model.jnt_limited, [1, 0])
    np.testing.assert_array_equal(model.jnt_range[0], [0.1, 0.2])


def test_bad_arguments_name_the_parameter():
    arm = ARMS[0]
    with pytest.raises(ValueError, match="joint_limits must be a twolink.workspace.JointLimits or None, got tuple"):
        arm.to_mjcf(((0.0, 1.0), None))
    with pytest.raises(ValueError, match=r"timestep must be in \(0, inf\), got -0.001"):
        arm.to_mjcf(timestep=-1e-3)
    with pytest.raises(ValueError, match=r"effort must be in \(0, inf\), got 0"):
        arm.to_urdf(effort=0.0)
    with pytest.raises(ValueError, match=r"velocity must be a finite number"):
        arm.to_urdf(velocity=float("nan"))
    with pytest.raises(ValueError, match="name must be a non-empty string"):
        arm.to_mjcf(name='a"b')


def test_the_files_are_reproducible_and_exact():
    # the same arm gives the same text; every number reads back as the same double
    arm = Arm(1 / 3, 2 / 7, 0.1, 0.3, lc1=1 / 9, base=(1 / 11, -1 / 13), g=9.80665)
    assert arm.to_mjcf() == arm.to_mjcf() and arm.to_urdf() == arm.to_urdf()
    model = mujoco.MjModel.from_xml_string(arm.to_mjcf())
    assert model.body_pos[2, 0] == arm.l1
    assert model.body_ipos[1, 0] == arm.lc1
    np.testing.assert_array_equal(model.body_pos[1, :2], arm.base)
    assert model.opt.gravity[1] == -arm.g
