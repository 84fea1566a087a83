"""Angle conventions and the degree edge.

twolink works in *relative* joint angles: ``q1`` is link 1 measured
counter-clockwise from world +x, ``q2`` is link 2 measured from link 1.
The mini-project (and arms whose elbow motor sits at the base and drives the
elbow through a belt or parallelogram) use *absolute* angles, each link
measured from world +x. These are the only functions that convert between
the two; degrees are converted only by :func:`rad_from_deg` and
:func:`deg_from_rad`, used at the CLI and UI edges.
"""

from __future__ import annotations

import numpy as np

from ._validate import as_vec2


def to_absolute(q):
    """Absolute link angles from relative joint angles.

    Parameters
    ----------
    q : array_like, shape (..., 2)
        Relative joint angles (rad). Also valid for joint rates (rad/s) and
        accelerations, since the map is linear.

    Returns
    -------
    q_abs : ndarray, shape (..., 2)
        ``(q1, q1 + q2)`` (rad).
    """
    q = as_vec2("q", q)
    return np.stack([q[..., 0], q[..., 0] + q[..., 1]], axis=-1)


def to_relative(q_abs):
    """Relative joint angles from absolute link angles.

    Parameters
    ----------
    q_abs : array_like, shape (..., 2)
        Absolute link angles (rad), both from world +x.

    Returns
    -------
    q : ndarray, shape (..., 2)
        ``(q_abs1, q_abs2 - q_abs1)`` (rad).
    """
    q_abs = as_vec2("q_abs", q_abs)
    return np.stack([q_abs[..., 0], q_abs[..., 1] - q_abs[..., 0]], axis=-1)


def torque_to_absolute(tau):
    """Generalised forces of the absolute angles from motor torques.

    Virtual work is the same in both coordinates, so with
    ``q_abs = A q`` and ``A = [[1, 0], [1, 1]]`` the motor torques are
    ``tau = A^T tau_abs``. Inverting: ``tau_abs = (tau1 - tau2, tau2)``.

    Parameters
    ----------
    tau : array_like, shape (..., 2)
        Motor torques at the shoulder and elbow joints (N m).

    Returns
    -------
    tau_abs : ndarray, shape (..., 2)
        Generalised forces conjugate to the absolute angles (N m).
    """
    tau = as_vec2("tau", tau)
    return np.stack([tau[..., 0] - tau[..., 1], tau[..., 1]], axis=-1)


def torque_to_relative(tau_abs):
    """Motor torques from generalised forces of the absolute angles.

    The shoulder motor must supply the *sum* of the two absolute-angle
    generalised forces, because it carries link 2 as well; the elbow motor
    supplies the second one.

    Parameters
    ----------
    tau_abs : array_like, shape (..., 2)
        Generalised forces conjugate to the absolute angles (N m).

    Returns
    -------
    tau : ndarray, shape (..., 2)
        ``(tau_abs1 + tau_abs2, tau_abs2)`` (N m).
    """
    tau_abs = as_vec2("tau_abs", tau_abs)
    return np.stack([tau_abs[..., 0] + tau_abs[..., 1], tau_abs[..., 1]], axis=-1)


def jacobian_to_absolute(J):
    """A Jacobian by the relative angles re-expressed by the absolute angles.

    With ``q_abs = A q``, ``d x / d q_abs = (d x / d q) A^-1``: each row maps like a
    torque, ``(J_i1 - J_i2, J_i2)``.

    Parameters
    ----------
    J : array_like, shape (..., k, 2)
        Derivatives by the relative joint angles (e.g. the end-effector Jacobian, m/rad).

    Returns
    -------
    J_abs : ndarray, shape (..., k, 2)
        The same derivatives by the absolute link angles.
    """
    return _covector_to_absolute(as_vec2("J", J))


def jacobian_to_relative(J_abs):
    """A Jacobian by the absolute angles re-expressed by the relative angles: ``J_abs A``, rows ``(J1 + J2, J2)``.

    Parameters
    ----------
    J_abs : array_like, shape (..., k, 2)
        Derivatives by the absolute link angles.

    Returns
    -------
    J : ndarray, shape (..., k, 2)
        The same derivatives by the relative joint angles.
    """
    return _covector_to_relative(as_vec2("J_abs", J_abs))


def mass_to_absolute(M):
    """The mass matrix of the relative angles as that of the absolute angles: ``A^-T M A^-1``.

    The kinetic energy ``qd^T M qd / 2`` is the same in both coordinates.

    Parameters
    ----------
    M : array_like, shape (..., 2, 2)
        Mass matrix of the relative joint angles (kg m^2).

    Returns
    -------
    M_abs : ndarray, shape (..., 2, 2)
        Mass matrix of the absolute link angles (kg m^2).
    """
    half = _covector_to_absolute(_as_mat22("M", M))                    # M A^-1, row by row
    return np.swapaxes(_covector_to_absolute(np.swapaxes(half, -1, -2)), -1, -2)


def mass_to_relative(M_abs):
    """The mass matrix of the absolute angles as that of the relative angles: ``A^T M_abs A``.

    Parameters
    ----------
    M_abs : array_like, shape (..., 2, 2)
        Mass matrix of the absolute link angles (kg m^2).

    Returns
    -------
    M : ndarray, shape (..., 2, 2)
        Mass matrix of the relative joint angles (kg m^2).
    """
    half = _covector_to_relative(_as_mat22("M_abs", M_abs))            # M_abs A, row by row
    return np.swapaxes(_covector_to_relative(np.swapaxes(half, -1, -2)), -1, -2)


def _covector_to_absolute(x):
    """``A^-T x`` over the last axis: ``(x1 - x2, x2)``."""
    return np.stack([x[..., 0] - x[..., 1], x[..., 1]], axis=-1)


def _covector_to_relative(x):
    """``A^T x`` over the last axis: ``(x1 + x2, x2)``."""
    return np.stack([x[..., 0] + x[..., 1], x[..., 1]], axis=-1)


def _as_mat22(name, value):
    arr = as_vec2(name, value)
    if arr.ndim < 2 or arr.shape[-2] != 2:
        raise ValueError(f"{name} must have shape (..., 2, 2), got shape {arr.shape}")
    return arr


def wrap_angle(a):
    """Wrap angles to ``[-pi, pi)``.

    Parameters
    ----------
    a : array_like
        Angles (rad), any shape.
    """
    a = np.asarray(a, dtype=float)
    return (a + np.pi) % (2.0 * np.pi) - np.pi


def rad_from_deg(deg):
    """Radians from degrees; the one conversion used at the CLI and UI edge."""
    return np.deg2rad(np.asarray(deg, dtype=float))


def deg_from_rad(rad):
    """Degrees from radians; the one conversion used at the CLI and UI edge."""
    return np.rad2deg(np.asarray(rad, dtype=float))
