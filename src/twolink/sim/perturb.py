"""Perturbations of a run: sensor noise and its filter, measurement delay, motor lag and noise, pushes.

:class:`Perturbations` is the one public, validated description of what
goes wrong between the arm and its controller; :func:`twolink.simulate`
and :class:`twolink.sim.Simulator` take it as ``perturb=``. Its numbers
follow the RealAIGym benchmark's simulator (``double_pendulum``'s
``simulation.py``), which its robustness battery varies
(:func:`twolink.realaigym.robustness`). Per physics step ``k`` of ``dt``:

1. **Measurement** (at a controller tick): the controller sees the state
   ``delay`` seconds old (the start state before that), plus Gaussian noise
   of standard deviation ``q_noise`` (rad) and ``qd_noise`` (rad/s), passed
   through a first-order low-pass filter ``y <- y + alpha (x - y)``
   (``q_filter``, ``qd_filter`` are ``alpha``, 1 = no filter; the filter
   starts at the start state).
2. **Motor**: the command latched at the tick (clipped to the torque
   limits) reaches the joints through a first-order response
   ``u_k = u_{k-1} + torque_response (tau_cmd - u_{k-1})`` with
   ``u_{-1} = 0`` (1 = immediate; above 1 it overshoots), plus Gaussian
   noise of standard deviation ``torque_noise`` (N m), clipped to the torque
   limits again: that is the applied motor torque, which the run records as
   ``tau``, and ``u_k`` for the next step.
3. **External torque**: ``profile[k]`` (N m, one row per step) and any live
   :meth:`twolink.sim.Simulator.push` are added to the joint torques in the dynamics,
   past the torque limits (a hit on the arm, not a motor command).

Noise is drawn from ``numpy.random.Generator`` streams seeded by ``seed``,
two per arm: the measurement's (four standard normals per physics step, for
``q1, q2, qd1, qd2``, drawn when a measurement sigma of the run is nonzero)
and the motor's (two per step, for ``tau1, tau2``, drawn when a torque sigma
is). With a batch, ``seed`` may be one per arm; a scalar seed gives arm ``i``
(in flat order) the streams ``SeedSequence((seed, i, 0))`` and
``SeedSequence((seed, i, 1))``, a single arm those of ``i = 0``, so arm ``i``
of a batch with per-arm seeds ``s_i`` runs exactly as a single arm with
``seed=s_i``.

Every field may be per arm: a batch shape ``(B,)`` leading the joint axis
(``(B, 2)`` for the per-joint fields, ``(B,)`` for ``delay`` and
``torque_response``, ``(n, B, 2)`` for ``profile``).

The one difference from the benchmark's simulator: its motor response
remembers the torque *with* the external perturbation added (its recorded
torque); here ``u_{k-1}`` is the motor's own torque. The benchmark never
combines the two.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .._kernels import layout as L

__all__ = ["Perturbations", "gaussian_profile", "random_gaussian_profile", "PerturbState", "NORMALS"]

NORMALS = 6   # normals per arm and step: the measurement's (q1, q2, qd1, qd2), the motor's (tau1, tau2)
_CHUNK = 1024  # steps of normals drawn at a time (the stream does not depend on it)


def _field(name, value, lo, hi, unit, *, lo_open=False, joint=True):
    """A float array of ``value``, every entry finite and in [lo, hi] (or (lo, hi]), the message naming ``name``."""
    try:
        a = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number or an array of numbers ({unit}), got {value!r}") from None
    if joint and a.ndim and a.shape[-1] != 2:
        raise ValueError(f"{name} must be one number, one per joint (..., 2) or one per arm and joint, got shape "
                         f"{a.shape}")
    bad = ~np.isfinite(a) | (a > hi) | ((a <= lo) if lo_open else (a < lo))
    if np.any(bad):
        x = float(a[bad].flat[0]) if a.ndim else float(a)
        rng = f"({lo:g}, {hi:g}]" if lo_open else f"[{lo:g}, {hi:g}]"
        raise ValueError(f"{name} must be in {rng} ({unit}), got {x:g}")
    return a


@dataclasses.dataclass(frozen=True, eq=False)
class Perturbations:
    """What comes between the arm and its controller in a run (see the module docstring for the rules).

    Parameters
    ----------
    q_noise, qd_noise : float or array_like (..., 2)
        Standard deviation of the Gaussian noise on the measured angles (rad) and rates (rad/s),
        >= 0; per joint, or per arm and joint. 0 by default.
    q_filter, qd_filter : float or array_like (..., 2)
        ``alpha`` of the first-order low-pass filter on the measured angles and rates, in (0, 1]
        (``y <- y + alpha (x - y)`` at each controller tick; 1: no filter, the default). At a
        tick every ``T`` seconds its time constant is ``-T / ln(1 - alpha)``.
    delay : float or array_like (...)
        Measurement delay (s), >= 0, a whole number of physics steps (to 1e-9 s): the
        controller sees the state ``delay / dt`` steps old. 0 by default.
    torque_response : float or array_like (...) or (..., 2)
        The motor's step response factor ``k`` of ``u <- u + k (tau_cmd - u)`` per physics step,
        in (0, 2]: 1 is immediate (the default), below 1 a lag (time constant
        ``-dt / ln(1 - k)``), above 1 an overshoot.
    torque_noise : float or array_like (..., 2)
        Standard deviation of the Gaussian noise on the motor torque (N m), >= 0, drawn every
        physics step before the torque limits (a passive joint's zero limit removes it).
    profile : array_like (n, 2) or (n, ..., 2), optional
        External joint torque (N m) added at physics step ``k`` for ``k < n`` (zero after),
        past the torque limits: a perturbation profile such as :func:`random_gaussian_profile`.
    seed : int or array_like of int (...)
        Seed of the noise streams (>= 0); one per arm for a batch, or one for all (see the module).

    Raises
    ------
    ValueError
        Naming the field, its value and the allowed range.

    Examples
    --------
    >>> p = Perturbations(qd_noise=0.1, delay=0.01, seed=3)
    >>> p.active, p.noisy
    (True, True)
    """

    q_noise: object = 0.0
    qd_noise: object = 0.0
    q_filter: object = 1.0
    qd_filter: object = 1.0
    delay: object = 0.0
    torque_response: object = 1.0
    torque_noise: object = 0.0
    profile: object = None
    seed: object = 0

    def __post_init__(self):
        set_ = object.__setattr__
        set_(self, "q_noise", _field("q_noise", self.q_noise, 0.0, 1e6, "rad"))
        set_(self, "qd_noise", _field("qd_noise", self.qd_noise, 0.0, 1e6, "rad/s"))
        set_(self, "q_filter", _field("q_filter", self.q_filter, 0.0, 1.0, "the filter's alpha", lo_open=True))
        set_(self, "qd_filter", _field("qd_filter", self.qd_filter, 0.0, 1.0, "the filter's alpha", lo_open=True))
        set_(self, "delay", _field("delay", self.delay, 0.0, 1e6, "s", joint=False))
        r = _field("torque_response", self.torque_response, 0.0, 2.0, "the response factor per step",
                   lo_open=True, joint=False)
        set_(self, "torque_response", r)
        set_(self, "torque_noise", _field("torque_noise", self.torque_noise, 0.0, 1e6, "N m"))
        if self.profile is not None:
            prof = _field("profile", self.profile, -1e9, 1e9, "N m")
            if prof.ndim < 2:
                raise ValueError(f"profile must have shape (steps, 2) or (steps, ..., 2), got shape {prof.shape}")
            set_(self, "profile", prof)
        try:
            seed = np.array(self.seed)
            ok = seed.dtype.kind in "iu" or (seed.dtype.kind == "f" and np.all(seed == np.round(seed)))
        except (TypeError, ValueError):
            ok = False
        if not ok or np.any(seed < 0):
            raise ValueError(f"seed must be an integer >= 0 or an array of them (one per arm), got {self.seed!r}")
        set_(self, "seed", seed.astype(np.int64))
        for a in (self.q_noise, self.qd_noise, self.q_filter, self.qd_filter, self.delay, self.torque_response,
                  self.torque_noise, self.profile, self.seed):
            if a is not None:
                a.setflags(write=False)

    @property
    def noisy(self) -> bool:
        """Whether any noise is drawn."""
        return self.measurement_noisy or self.motor_noisy

    @property
    def measurement_noisy(self) -> bool:
        """Whether the measurement's noise stream is drawn (a sigma of ``q_noise`` or ``qd_noise`` is nonzero)."""
        return bool(np.any(self.q_noise > 0) or np.any(self.qd_noise > 0))

    @property
    def motor_noisy(self) -> bool:
        """Whether the motor's noise stream is drawn (a sigma of ``torque_noise`` is nonzero)."""
        return bool(np.any(self.torque_noise > 0))

    @property
    def active(self) -> bool:
        """Whether these perturbations change a run at all (False: a run is exactly an unperturbed one)."""
        return bool(self.noisy or np.any(self.q_filter < 1) or np.any(self.qd_filter < 1) or np.any(self.delay > 0)
                    or np.any(self.torque_response != 1) or (self.profile is not None and np.any(self.profile != 0)))

    def delay_steps(self, dt: float) -> np.ndarray:
        """The delay in whole physics steps of ``dt`` (int array of the delay's shape).

        Raises
        ------
        ValueError
            If a delay is not a whole number of steps (to 1e-9 s).
        """
        d = np.round(self.delay / dt)
        if np.any(np.abs(d * dt - self.delay) > 1e-9):
            bad = float(self.delay[np.abs(d * dt - self.delay) > 1e-9].flat[0]) if self.delay.ndim else float(
                self.delay)
            raise ValueError(f"delay must be a whole number of physics steps of dt = {dt:g} s, got {bad:g} s")
        return d.astype(np.int64)

    def check_batch(self, bshape: tuple) -> None:
        """Raise ``ValueError`` if a per-arm field does not fit the batch shape ``bshape``."""
        for name in ("q_noise", "qd_noise", "q_filter", "qd_filter", "torque_noise"):
            a = getattr(self, name)
            if a.ndim > 1 and a.shape[:-1] != bshape:
                raise ValueError(f"{name} has the per-arm shape {a.shape[:-1]}, the batch is {bshape}")
        for name in ("delay", "seed"):
            a = getattr(self, name)
            if a.ndim and a.shape != bshape:
                raise ValueError(f"{name} has the per-arm shape {a.shape}, the batch is {bshape}")
        r = self.torque_response
        if r.ndim and r.shape != bshape and r.shape != bshape + (2,) and not (r.ndim == 1 and r.shape == (2,)):
            raise ValueError(f"torque_response has shape {r.shape}; the batch is {bshape}")
        if self.profile is not None and self.profile.ndim > 2 and self.profile.shape[1:-1] != bshape:
            raise ValueError(f"profile has the per-arm shape {self.profile.shape[1:-1]}, the batch is {bshape}")

    def response(self, bshape: tuple) -> np.ndarray:
        """``torque_response`` as an array of shape ``bshape + (2,)``."""
        r = self.torque_response
        if r.ndim == len(bshape) and r.shape == bshape:
            r = r[..., None]
        return np.broadcast_to(r, bshape + (2,))

    def streams(self, bshape: tuple, which: int) -> list:
        """One seeded ``numpy.random.Generator`` per arm of the batch ``bshape`` (flat order): the
        measurement's streams (``which = 0``) or the motor's (1)."""
        B = int(np.prod(bshape)) if bshape else 1
        if self.seed.ndim:
            return [np.random.default_rng(np.random.SeedSequence((int(s), 0, which))) for s in self.seed.reshape(-1)]
        return [np.random.default_rng(np.random.SeedSequence((int(self.seed), i, which))) for i in range(B)]

    def draws(self, bshape: tuple, n: int, which: int) -> np.ndarray:
        """The standard normals of ``n`` steps of stream ``which`` (0: the measurement's, 4 per step; 1: the
        motor's, 2), arm by arm: shape ``(B, n, 4 or 2)``."""
        gens = self.streams(bshape, which)
        Z = np.empty((len(gens), n, 4 if which == 0 else 2))
        for b, g in enumerate(gens):
            g.standard_normal(out=Z[b])
        return Z

    def kernel_tables(self, bshape: tuple, n: int, dt: float):
        """The compiled loop's arrays for a run of ``n`` steps of a batch ``bshape``: ``(PR, ZM, ZT, EXT, H)``.

        The layouts are the ``PR_`` entries of :mod:`twolink._kernels.layout`: one row of constants
        per arm, the measurement's and the motor's normals of steps ``0 .. n`` arm by arm (no steps
        without that noise), the external torque per step and a zeroed ring for the delayed states.
        """
        self.check_batch(bshape)
        B = int(np.prod(bshape)) if bshape else 1
        shape = bshape + (2,)
        PR = np.empty((B, L.PR_SIZE))
        for col, a in ((L.PR_SIG, self.q_noise), (L.PR_SIG + 2, self.qd_noise), (L.PR_SIG + 4, self.torque_noise),
                       (L.PR_ALPHA, self.q_filter), (L.PR_ALPHA + 2, self.qd_filter),
                       (L.PR_RESP, self.response(bshape))):
            PR[:, col:col + 2] = np.broadcast_to(a, shape).reshape(B, 2)
        d = np.broadcast_to(self.delay_steps(dt), bshape).reshape(B)
        PR[:, L.PR_DELAY] = d
        ZM = self.draws(bshape, n + 1, 0) if self.measurement_noisy else np.zeros((B, 0, 4))
        ZT = self.draws(bshape, n + 1, 1) if self.motor_noisy else np.zeros((B, 0, 2))
        if self.profile is None:
            EXT = np.zeros((0, B, 2))
        else:
            prof = self.profile[: n + 1]
            EXT = np.ascontiguousarray(np.broadcast_to(prof.reshape(len(prof), -1, 2) if prof.ndim > 2 else
                                                       prof[:, None, :], (len(prof), B, 2)))
        H = np.zeros((B, int(d.max()) + 1 if B else 1, 4))
        # Writable C arrays only: a read-only view (one arm's broadcast profile, a frozen profile) is another
        # numba signature, which `twolink warmup` has not compiled.
        return tuple(np.require(a, np.float64, ("C", "W")) for a in (PR, ZM, ZT, EXT, H))

    def normals(self, bshape: tuple, n: int) -> np.ndarray:
        """The standard normals of ``n`` physics steps, shape ``(n,) + bshape + (6,)``: what a fresh run draws,
        the measurement's four then the motor's two (zeros for a stream not drawn)."""
        B = int(np.prod(bshape)) if bshape else 1
        Z = np.zeros((B, n, NORMALS))
        if self.measurement_noisy:
            Z[..., :4] = self.draws(bshape, n, 0)
        if self.motor_noisy:
            Z[..., 4:] = self.draws(bshape, n, 1)
        return np.moveaxis(Z, 0, 1).reshape((n,) + bshape + (NORMALS,))


def gaussian_profile(duration: float, dt: float, mu, sigma, amplitude) -> np.ndarray:
    """A sum of Gaussian pulses per joint, ``a exp(-(t - mu)^2 / (2 sigma^2))`` at ``t = k dt`` (N m).

    ``mu``, ``sigma`` (s) and ``amplitude`` (N m) are two sequences each, one per joint (either may be
    empty). Returns shape ``(steps, 2)`` with ``steps = len(arange(0, duration, dt))``, as the benchmark's
    ``get_gaussian_perturbation_array``.
    """
    t = np.arange(0.0, duration, dt)
    out = np.zeros((len(t), 2))
    for j in range(2):
        for m, s, a in zip(mu[j], sigma[j], amplitude[j]):
            out[:, j] += a * np.exp(-np.power(t - m, 2.0) / (2 * s ** 2.0))
    return out


def random_gaussian_profile(rng, duration: float, dt: float, per_joint: int = 3, min_gap: float = 1.0,
                            sigma_range=(0.05, 0.1), amplitude_range=(0.5, 5.0)):
    """Random pulses as the benchmark's ``get_random_gauss_perturbation_array`` draws them.

    ``2 per_joint`` pulse times at least ``min_gap`` (s) apart over ``duration``, shuffled between
    the joints; widths uniform in ``sigma_range`` (s); amplitudes with a random sign and magnitude
    uniform in ``amplitude_range`` (N m). The draws use ``rng`` (a ``numpy.random.Generator``) in the
    benchmark's order. Returns ``(profile, mu, sigma, amplitude)``, ``profile`` of shape ``(steps, 2)``.
    """
    n = 2 * per_joint
    wiggle = (duration - (n + 1) * min_gap) / n
    mu = []
    for i in range(n):
        mu.append((min_gap if i == 0 else mu[-1] + min_gap) + rng.random() * wiggle)
    mu = np.array(mu)
    rng.shuffle(mu)
    mu = mu.reshape(2, per_joint)
    sigma = sigma_range[0] + rng.random((2, per_joint)) * (sigma_range[1] - sigma_range[0])
    span = amplitude_range[1] - amplitude_range[0]
    amp = rng.uniform(-span, span, size=(2, per_joint))
    amp += amplitude_range[0] * np.sign(amp)
    return gaussian_profile(duration, dt, mu, sigma, amp), mu, sigma, amp


class PerturbState:
    """The numpy reference of the perturbation rules for a run of a batch ``bshape`` (the Simulator's part).

    Built at a reset from the start state; :meth:`measure` gives the state a controller tick sees,
    :meth:`motor` the applied motor torque of a step, :meth:`external` the step's external torque and
    :meth:`commit` records the state after a step (for the delay).
    """

    def __init__(self, pert: Perturbations, dt: float, q, qd):
        self.p = pert
        bshape = q.shape[:-1]
        pert.check_batch(bshape)
        self.bshape = bshape
        self.d = np.broadcast_to(pert.delay_steps(dt), bshape)
        self.dmax = int(np.max(self.d)) if self.d.size else 0
        x = np.concatenate([q, qd], axis=-1)
        # The last dmax + 1 true states, oldest first (the start state repeated before the start).
        self.hist = np.repeat(x[None], self.dmax + 1, axis=0)
        self.y = x.copy()                      # the filter's state
        self.u = np.zeros(q.shape)             # the motor's last torque
        self.resp = pert.response(bshape)
        self.alpha = np.concatenate([np.broadcast_to(pert.q_filter, q.shape),
                                     np.broadcast_to(pert.qd_filter, q.shape)], axis=-1)
        self.sig = np.concatenate([np.broadcast_to(pert.q_noise, q.shape), np.broadcast_to(pert.qd_noise, q.shape),
                                   np.broadcast_to(pert.torque_noise, q.shape)], axis=-1)
        self.gens = [pert.streams(bshape, 0) if pert.measurement_noisy else None,
                     pert.streams(bshape, 1) if pert.motor_noisy else None]
        self.Z = [None, None]
        self.z0 = [0, 0]   # the step of each block's first row
        self.filtered = bool(np.any(self.alpha < 1.0))

    def _normals(self, k, which):
        """Stream ``which``'s standard normals of step ``k`` per arm, shape bshape + (4 or 2,) (drawn in chunks)."""
        Z = self.Z[which]
        if Z is None or k >= self.z0[which] + len(Z):
            self.z0[which] = k if Z is None else self.z0[which] + len(Z)
            width = 4 if which == 0 else 2
            Z = np.stack([g.standard_normal((_CHUNK, width)) for g in self.gens[which]], axis=1)
            Z = self.Z[which] = Z.reshape((_CHUNK,) + self.bshape + (width,))
        return Z[k - self.z0[which]]

    def measure(self, k, q, qd):
        """``(q, qd)`` as the controller sees them at step ``k`` (delay, noise, filter)."""
        if self.dmax:
            idx = (self.dmax - self.d)[None, ..., None]          # row of the state d steps old
            x = np.take_along_axis(self.hist, np.broadcast_to(idx, (1,) + self.hist.shape[1:]), axis=0)[0]
        else:
            x = np.concatenate([q, qd], axis=-1)
        if self.gens[0] is not None:
            x = x + self.sig[..., :4] * self._normals(k, 0)
        if self.filtered:   # (per component: alpha = 1 is no filter, bit for bit, as in the compiled loop)
            x = np.where(self.alpha < 1.0, self.y + self.alpha * (x - self.y), x)
        self.y = x
        return x[..., :2], x[..., 2:]

    def motor(self, k, tau_cmd, limits):
        """The applied motor torque of step ``k`` (N m): response, noise, limits."""
        u = self.u + self.resp * (tau_cmd - self.u)
        if self.gens[1] is not None:
            u = u + self.sig[..., 4:] * self._normals(k, 1)
        if limits is not None:
            u = np.clip(u, -limits, limits)
        self.u = u
        return u

    def external(self, k):
        """The profile's external torque at step ``k`` (N m), or None."""
        prof = self.p.profile
        if prof is None or k >= len(prof):
            return None
        return prof[k]

    def commit(self, q, qd):
        """Record the true state after a step (for the delay)."""
        if self.dmax:
            self.hist[:-1] = self.hist[1:]
            self.hist[-1] = np.concatenate([q, qd], axis=-1)


def time_constant(alpha: float, period: float) -> float:
    """The time constant (s) of ``y <- y + alpha (x - y)`` applied every ``period`` s (inf for alpha = 0)."""
    return math.inf if alpha <= 0 else (0.0 if alpha >= 1 else -period / math.log(1.0 - alpha))
