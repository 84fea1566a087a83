"""The swing-up controllers' designs kept for the process (twolink.control._designs) change no result bit.

The shipped regions of attraction of the benchmark's arm are checked against a fresh ``estimate_rho``, and a
fresh ``best_controller`` run through ``realaigym.evaluate`` against one designed from scratch (nothing kept,
nothing shipped): the same scores and the same recorded run, bit for bit.
"""

from __future__ import annotations

import numpy as np
import pytest

from twolink import realaigym
from twolink.control import EnergySwingUp, _designs
from twolink.control.swingup import estimate_rho, rho_key


@pytest.fixture
def nothing_kept(monkeypatch):
    """No design kept and none shipped: every controller designs from scratch (as before the memo)."""
    _designs.clear()
    monkeypatch.setattr(_designs, "SHIPPED_RHO", {})
    yield
    _designs.clear()


def _run(system):
    ctrl = realaigym.best_controller(system)
    scores, res = realaigym.evaluate(ctrl, system)
    return ctrl, scores, res


def _same_bits(a, b):
    a, b = np.asarray(a), np.asarray(b)
    return a.shape == b.shape and a.tobytes() == b.tobytes()


@pytest.mark.parametrize("system", ["acrobot", "pendubot"])
def test_the_shipped_rho_is_a_fresh_estimate_and_a_kept_design_changes_no_bit(system, monkeypatch):
    shipped = dict(_designs.SHIPPED_RHO)
    _designs.clear()
    monkeypatch.setattr(_designs, "SHIPPED_RHO", {})
    ctrl0, scores0, res0 = _run(system)                   # designed from scratch, rho estimated by sampling
    up = ctrl0.upright
    fresh = estimate_rho(realaigym.arm(), up.active, up.K, up.S, up.torque_limit)
    assert up.rho == fresh
    key = rho_key(realaigym.arm().params, up.active, up.Q, up.R, up.torque_limit)
    assert shipped[key] == fresh                           # bit for bit
    monkeypatch.setattr(_designs, "SHIPPED_RHO", shipped)
    _designs.clear()
    runs = [_run(system) for _ in range(2)]                # the shipped rho, then everything kept
    for ctrl, scores, res in runs:
        assert ctrl is not ctrl0 and ctrl.upright.rho == fresh
        assert scores == scores0
        for name in ("t", "q", "qd", "tau"):
            assert _same_bits(getattr(res, name), getattr(res0, name)), name
        assert _same_bits(ctrl.K, ctrl0.K) and _same_bits(ctrl.P, ctrl0.P)
        assert _same_bits(ctrl.upright.K, up.K) and _same_bits(ctrl.upright.S, up.S)
    _designs.clear()


def test_every_controller_gets_its_own_copy_and_another_model_another_design(nothing_kept):
    arm = realaigym.arm()
    a = EnergySwingUp("acrobot", rho=1.0)
    a.design(arm)
    K = a.K.copy()
    a.K[0] = 123.0                                         # one controller's change ...
    b = EnergySwingUp("acrobot", rho=1.0)
    b.design(arm)
    assert _same_bits(b.K, K)                              # ... is not the next one's
    heavy = arm.replace(m2=2.0 * arm.m2)
    c = EnergySwingUp("acrobot", rho=1.0)
    c.design(heavy)
    assert not np.allclose(c.K, K)                         # another model, its own LQR
    assert rho_key(heavy.params, 1, a.Q, a.R, 6.0) != rho_key(arm.params, 1, a.Q, a.R, 6.0)


def test_the_key_tells_apart_what_a_design_depends_on():
    base = _designs.key_of("x", (0.1, 0.2), np.eye(2), 1.0, None)
    assert base == _designs.key_of("x", (0.1, 0.2), np.eye(2), 1.0, None)
    for other in [_designs.key_of("y", (0.1, 0.2), np.eye(2), 1.0, None),
                  _designs.key_of("x", (0.1, np.nextafter(0.2, 1.0)), np.eye(2), 1.0, None),
                  _designs.key_of("x", (0.1, 0.2), 2.0 * np.eye(2), 1.0, None),
                  _designs.key_of("x", (0.1, 0.2), np.eye(2, dtype=np.float32), 1.0, None),
                  _designs.key_of("x", (0.1, 0.2), np.eye(2), 1.0, np.eye(2)),
                  _designs.key_of("x", (0.1, 0.2), np.eye(2)[:, :1], 1.0, None)]:
        assert other != base
    with pytest.raises(TypeError, match="cannot key a design on object"):
        _designs.key_of("x", object())


def test_every_shipped_rho_is_a_fresh_estimate(monkeypatch):
    # best_controller's designs are checked above; EnergySwingUp's default upright weights here, and no entry is
    # left that neither design uses
    monkeypatch.setattr(_designs, "SHIPPED_RHO", {})
    used = set()
    for system in ("acrobot", "pendubot"):
        for ctrl in (EnergySwingUp(system), realaigym.best_controller(system)):
            up = ctrl.upright if hasattr(ctrl, "upright") else ctrl
            _designs.clear()
            up.design(realaigym.arm())
            key = rho_key(realaigym.arm().params, up.active, up.Q, up.R, up.torque_limit)
            used.add(key)
            if key in SHIPPED:
                assert SHIPPED[key] == estimate_rho(realaigym.arm(), up.active, up.K, up.S, up.torque_limit)
    assert set(SHIPPED) <= used
    _designs.clear()


SHIPPED = dict(_designs.SHIPPED_RHO)
