"""Drake's AcrobotPlant as an independent oracle for twolink's model with joint damping.

Drake (the ``drake`` package on PyPI) writes the acrobot's manipulator equation
``M(q) qdd + bias(q, qd) = B u`` in its own C++ code, with ``bias = C(q, qd) qd - tau_g(q) +
[b1 qd1, b2 qd2]`` and q1 from the downward vertical. twolink's
:func:`twolink.realaigym.drake_acrobot` must give the same ``M``, the same bias (twolink's
``inverse_dynamics(q, qd, 0)``, friction included) and the same damping at random states, to
1e-12 relative. The parameters are varied too, through Drake's own parameter vector.
"""

from __future__ import annotations

import numpy as np
import pytest

examples = pytest.importorskip("pydrake.examples", reason="pydrake (pip install drake) is not installed")

from twolink import Arm, _model, realaigym  # noqa: E402

N = 200
TOL = 1e-12


def _drake(params=None):
    plant = examples.AcrobotPlant()
    context = plant.CreateDefaultContext()
    if params is not None:
        p = plant.get_mutable_parameters(context)
        for name, value in params.items():
            getattr(p, f"set_{name}")(value)
    return plant, context


def _drake_terms(plant, context, X):
    M, bias = [], []
    for x in X:
        context.SetContinuousState(x)
        M.append(plant.MassMatrix(context))
        bias.append(np.ravel(plant.DynamicsBiasTerm(context)))
    return np.array(M), np.array(bias)


def _rel(ours, theirs):
    return float(np.max(np.abs(ours - theirs)) / np.max(np.abs(theirs)))


def _states(seed):
    rng = np.random.default_rng(seed)
    return np.concatenate([rng.uniform(-np.pi, np.pi, (N, 2)), rng.normal(0.0, 4.0, (N, 2))], axis=-1)


def _compare(arm, plant, context, seed):
    X = _states(seed)                                   # the benchmark's (and Drake's) convention
    q, qd = realaigym.from_benchmark(X)
    M, bias = _drake_terms(plant, context, X)
    ours_M = arm.mass_matrix(q)
    ours_bias = arm.inverse_dynamics(q, qd, np.zeros_like(q))
    still = _drake_terms(plant, context, np.concatenate([X[:, :2], np.zeros((N, 2))], axis=-1))[1]
    return _rel(ours_M, M), _rel(ours_bias, bias), _rel(arm.gravity(q), still)


def test_the_drake_preset_is_drakes_acrobot():
    plant, context = _drake()
    p = plant.get_parameters(context)   # (l2, index 3, has no getter: it enters only the drawing)
    arm = realaigym.drake_acrobot()
    assert (arm.m1, arm.m2, arm.l1, arm.l2, arm.lc1, arm.lc2, arm.I1, arm.I2, arm.b1, arm.b2, arm.g) == (
        p.m1(), p.m2(), p.l1(), p.GetAtIndex(3), p.lc1(), p.lc2(), p.Ic1(), p.Ic2(), p.b1(), p.b2(), p.gravity())
    errors = _compare(arm, plant, context, seed=0)
    assert max(errors) <= TOL, errors


def test_the_damping_is_drakes():
    # Drake's bias with damping minus without is its damping; twolink's friction term is the same.
    arm = realaigym.drake_acrobot()
    X = _states(1)
    damped = _drake_terms(*_drake(), X)[1]
    plain = _drake_terms(*_drake({"b1": 0.0, "b2": 0.0}), X)[1]
    _, qd = realaigym.from_benchmark(X)
    ours = np.stack(_model.friction_terms(arm.params, qd), axis=-1)
    assert _rel(ours, damped - plain) <= 1e-12
    assert np.max(np.abs(ours)) > 0.5


@pytest.mark.parametrize("seed", [2, 3, 4])
def test_random_acrobots_agree_with_drake(seed):
    rng = np.random.default_rng(seed)
    params = dict(m1=rng.uniform(0.2, 3.0), m2=rng.uniform(0.2, 3.0), l1=rng.uniform(0.3, 2.0),
                  lc1=rng.uniform(0.1, 1.0), lc2=rng.uniform(0.1, 1.5),
                  Ic1=rng.uniform(0.0, 0.5), Ic2=rng.uniform(0.01, 0.5),
                  b1=rng.uniform(0.0, 2.0), b2=rng.uniform(0.0, 2.0), gravity=rng.uniform(0.0, 15.0))
    plant, context = _drake(params)
    arm = Arm(l1=params["l1"], l2=1.0, m1=params["m1"], m2=params["m2"], lc1=params["lc1"], lc2=params["lc2"],
              I1=params["Ic1"], I2=params["Ic2"], g=params["gravity"], b1=params["b1"], b2=params["b2"])
    errors = _compare(arm, plant, context, seed)
    assert max(errors) <= TOL, errors
