"""Cross-validation against MuJoCo, another rigid-body engine.

Each test arm is loaded from ``Arm.to_mjcf()``: two bodies on hinge joints
about z, explicit <inertial> elements (centre of mass at lc along the link,
the link's I about z), gravity along -y in the x-y plane, no contacts,
damping or armature. The file carries only the arm's physical parameters
(lengths, masses, centres of mass, inertias, base, g), never an equation of
twolink's: MuJoCo builds its own rigid-body model from them and computes the
mass matrix, bias forces, forward and inverse dynamics, the joint force of a
tip force (mj_applyFT) and the energies with its own algorithms, which are
compared with Arm at hundreds of random states. A mistake in the exporter
shows up here as a disagreement, and the last test checks that the loaded
model holds the arm's parameters where MuJoCo reads them.
"""

from __future__ import annotations

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from _arms import random_arm  # noqa: E402
from twolink import Arm  # noqa: E402

RTOL = 1e-9
N_STATES = 200


def load(arm: Arm):
    """MuJoCo's model of ``arm`` from the exported MJCF, with its energy computation on."""
    model = mujoco.MjModel.from_xml_string(arm.to_mjcf())
    model.opt.enableflags |= mujoco.mjtEnableBit.mjENBL_ENERGY
    return model


def make_arms():
    rng = np.random.default_rng(2024)
    arms = [
        Arm(1.0, 0.7, 1.0, 1.0),                                   # the mini-project's rods
        Arm(0.8, 0.8, 1.5, 0.5, g=0.0, base=(0.3, -0.2)),          # no gravity, equal links
        Arm(0.5, 1.3, 2.0, 0.4, lc1=-0.1, lc2=1.0, I1=0.02, I2=0.3, g=3.7, base=(-1.0, 2.0)),
    ]
    for _ in range(4):
        arms.append(random_arm(rng))
    return arms


ARMS = make_arms()


def full_mass_matrix(m, d):
    M = np.zeros((m.nv, m.nv))
    try:
        mujoco.mj_fullM(m, d, M)           # MuJoCo >= 3.4 signature
    except TypeError:
        mujoco.mj_fullM(m, M, d.qM)        # older releases
    return M


def rel(a, b, floor):
    """Error relative to the reference norm (at least ``floor``, the natural size)."""
    return float(np.linalg.norm(np.subtract(a, b)) / max(np.linalg.norm(b), floor))


@pytest.fixture(scope="module")
def results():
    """Run MuJoCo once per arm on N_STATES random states and collect both sides."""
    out = []
    rng = np.random.default_rng(7)
    for arm in ARMS:
        model = load(arm)
        data = mujoco.MjData(model)
        assert model.nv == 2
        np.testing.assert_array_equal(model.dof_damping, 0.0)
        np.testing.assert_array_equal(model.dof_armature, 0.0)
        tip = model.site("tip").id
        link2 = model.body("link2").id
        q = rng.uniform(-np.pi, np.pi, (N_STATES, 2))
        qd = rng.uniform(-5, 5, (N_STATES, 2))
        tau = rng.normal(0, 10, (N_STATES, 2))
        f_ext = rng.normal(0, 10, (N_STATES, 2))
        qdd = rng.uniform(-20, 20, (N_STATES, 2))
        rec = {k: [] for k in ("M", "bias", "qacc", "qacc_f", "qfrc_f", "tau_inv", "tip", "K", "V")}
        for i in range(N_STATES):
            data.qpos[:] = q[i]
            data.qvel[:] = qd[i]
            data.qfrc_applied[:] = 0.0
            mujoco.mj_forward(model, data)
            rec["M"].append(full_mass_matrix(model, data))
            rec["bias"].append(data.qfrc_bias.copy())
            rec["tip"].append(data.site_xpos[tip, :2].copy())
            rec["V"].append(data.energy[0])
            rec["K"].append(data.energy[1])
            # the generalised force of a world-frame force at the tip, computed by MuJoCo
            qfrc = np.zeros(2)
            mujoco.mj_applyFT(model, data, np.array([*f_ext[i], 0.0]), np.zeros(3),
                              data.site_xpos[tip].copy(), link2, qfrc)
            rec["qfrc_f"].append(qfrc)
            data.qfrc_applied[:] = tau[i]
            mujoco.mj_forward(model, data)
            rec["qacc"].append(data.qacc.copy())
            data.qfrc_applied[:] = tau[i] + qfrc
            mujoco.mj_forward(model, data)
            rec["qacc_f"].append(data.qacc.copy())
            # inverse dynamics: qfrc_inverse = M qdd + bias (nothing applied)
            data.qfrc_applied[:] = 0.0
            data.qacc[:] = qdd[i]
            mujoco.mj_inverse(model, data)
            rec["tau_inv"].append(data.qfrc_inverse.copy())
        mj = {k: np.array(v) for k, v in rec.items()}
        out.append((arm, dict(q=q, qd=qd, tau=tau, f_ext=f_ext, qdd=qdd), mj))
    return out


def max_rel(results, fn, floor_fn):
    worst = 0.0
    for arm, s, mj in results:
        ours, theirs = fn(arm, s, mj)
        floor = floor_fn(arm, s)
        for i in range(len(ours)):
            worst = max(worst, rel(ours[i], theirs[i], floor[i] if np.ndim(floor) else floor))
    return worst


def test_kinematics_agree(results):
    for arm, s, mj in results:
        np.testing.assert_allclose(arm.fk(s["q"]), mj["tip"], rtol=0, atol=1e-12 * (arm.l1 + arm.l2))


def test_mass_matrix_agrees(results):
    err = max_rel(results, lambda a, s, mj: (a.mass_matrix(s["q"]), mj["M"]), lambda a, s: 1e-12)
    assert err < RTOL


def test_bias_forces_agree(results):
    # MuJoCo's qfrc_bias is C qd + G
    def fn(a, s, mj):
        return a.coriolis(s["q"], s["qd"]) + a.gravity(s["q"]), mj["bias"]

    def floor(a, s):
        p = a.params
        return abs(p.b) * np.sum(s["qd"] ** 2, -1) + abs(p.g1) + abs(p.g2) + 1e-12
    assert max_rel(results, fn, floor) < RTOL


def test_forward_dynamics_agree(results):
    err = max_rel(results, lambda a, s, mj: (a.forward_dynamics(s["q"], s["qd"], s["tau"]), mj["qacc"]),
                  lambda a, s: 1e-9)
    assert err < RTOL


def test_tip_force_agrees_with_mj_applyFT(results):
    # J^T f_ext from MuJoCo's own Jacobian machinery, and the dynamics with it.
    err = max_rel(results, lambda a, s, mj: (a.static_torque(s["q"], s["f_ext"]), mj["qfrc_f"]),
                  lambda a, s: 1e-12)
    assert err < RTOL
    err = max_rel(results, lambda a, s, mj: (a.forward_dynamics(s["q"], s["qd"], s["tau"], f_ext=s["f_ext"]),
                                             mj["qacc_f"]), lambda a, s: 1e-9)
    assert err < RTOL


def test_inverse_dynamics_agree(results):
    err = max_rel(results, lambda a, s, mj: (a.inverse_dynamics(s["q"], s["qd"], s["qdd"]), mj["tau_inv"]),
                  lambda a, s: 1e-9)
    assert err < RTOL


def test_energy_agrees_up_to_the_potential_offset(results):
    for arm, s, mj in results:
        K, V = arm.energy(s["q"], s["qd"])
        np.testing.assert_allclose(K, mj["K"], rtol=RTOL)
        # MuJoCo measures V from y = 0; Arm from the hanging pose. The offset is
        # the potential of the hanging arm in MuJoCo's frame: it must be constant.
        offset = (arm.m1 + arm.m2) * arm.g * arm.base[1] - (arm.params.g1 + arm.params.g2)
        scale = 1e-9 + np.max(np.abs(mj["V"]))
        np.testing.assert_allclose(mj["V"] - V, offset, rtol=0, atol=RTOL * scale)


def test_mujoco_model_really_has_the_arm_parameters():
    # Guard against MJCF mistakes that would make the comparison meaningless: the loaded model
    # holds the arm's physical parameters (not its lumped ones) in the places MuJoCo reads them.
    for arm in ARMS:
        model = load(arm)
        np.testing.assert_array_equal(model.body_mass[1:], [arm.m1, arm.m2])
        np.testing.assert_array_equal(model.body_pos[1], [arm.base[0], arm.base[1], 0.0])
        np.testing.assert_array_equal(model.body_pos[2], [arm.l1, 0.0, 0.0])
        np.testing.assert_array_equal(model.body_ipos[1:], [[arm.lc1, 0.0, 0.0], [arm.lc2, 0.0, 0.0]])
        # principal axes aligned with the body frame, the largest moment (about z, the hinge) = I
        np.testing.assert_allclose(np.abs(model.body_iquat[1:]), [[1.0, 0, 0, 0]] * 2, rtol=0, atol=1e-15)
        np.testing.assert_allclose(model.body_inertia[1:, 2], [arm.I1, arm.I2], rtol=1e-15)
        np.testing.assert_array_equal(model.jnt_axis, [[0.0, 0.0, 1.0]] * 2)
        np.testing.assert_array_equal(model.jnt_type, [mujoco.mjtJoint.mjJNT_HINGE] * 2)
        np.testing.assert_array_equal(model.opt.gravity, [0.0, -arm.g, 0.0])
        np.testing.assert_array_equal(model.geom_contype | model.geom_conaffinity, 0)   # no contacts
        np.testing.assert_array_equal(model.site_pos[model.site("tip").id], [arm.l2, 0.0, 0.0])
