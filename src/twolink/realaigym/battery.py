"""The RealAIGym v2 robustness battery: a controller's swing-up under model errors, noise, lag, delay and pushes.

The battery and its score are the benchmark's (``double_pendulum``'s
``analysis/benchmark.py`` as ``leaderboard/{acrobot,pendubot}/robustness_v2/
benchmark_controller.py`` calls it, scored by ``analysis/benchmark_scores.py``
and ``create_leaderboard.py``). Every run is the nominal protocol (start
hanging at rest, RK4 at 2 ms, 10 s, 6 N m on the active joint) with one thing
changed; it succeeds when its *final* state, wrapped to the top, is within
``EPSILON = (0.35, 0.35, 1, 1)`` (rad, rad, rad/s, rad/s) of upright at rest.
The six criteria (``N_VAR = 21`` levels each):

* ``model``: each of ``Ir, m1r1, I1, b1, cf1, m2r2, m2, I2, b2, cf2`` varied
  alone (:func:`model_variations`: 0.75 to 1.25 times nominal for the masses
  and inertias, -0.1 to 0.1 N m s/rad and -0.2 to 0.2 N m for the friction,
  0 to 1e-4 kg m^2 for the rotor with the benchmark plant's gear ratio 6)
  while the controller keeps the nominal arm: 210 runs, the share that
  succeed;
* ``velocity_noise``: Gaussian noise of 0 to 0.5 rad/s on the measured
  rates, 10 runs per level; a level passes when more than half succeed;
* ``torque_noise``: 0 to 1.1 N m on the active motor, 10 runs per level, the same;
* ``torque_response``: the motor's step response ``tau = tau_prev + k (tau_des -
  tau_prev)`` for ``k`` from 0.1 to 2;
* ``delay``: the measured angles and rates 0 to 40 ms old;
* ``perturbations``: 50 runs with random Gaussian torque pulses, three per
  joint (widths 0.05 to 0.1 s, amplitudes 0.5 to 5 N m, at least 1 s apart);
  as in the benchmark, whose plant multiplies the torque by its actuation
  matrix, the passive joint's pulses are drawn but do not act.

The score is the mean of the six shares. The perturbations are
:class:`twolink.sim.Perturbations`, so the same rules run in every simulation.
"""

from __future__ import annotations

import math
import time
from types import MappingProxyType

import numpy as np

from .. import _model
from ..errors import SimulationError
from ..sim import Perturbations, simulate
from ..sim.perturb import random_gaussian_profile
from .convention import to_benchmark
from .evaluate import PASSIVE_LIMIT, Q0, run_limits
from .presets import BENCHMARK_PARAMETERS
from .presets import arm as benchmark_arm
from .protocol import DT, SYSTEMS, T_FINAL

__all__ = ["robustness", "perturbation_profiles", "model_variations", "criterion_values", "succeeded",
           "battery_score", "varied_arm", "CRITERIA_KEYS", "MODEL_PARAMETERS", "EPSILON", "N_VAR", "REPETITIONS",
           "PERTURBATION_RUNS", "GEAR_RATIO", "PULSES"]

#: The criteria, in the leaderboard's column order.
CRITERIA_KEYS = ("model", "velocity_noise", "torque_noise", "torque_response", "delay", "perturbations")
#: The model parameters the battery varies, in the benchmark's order.
MODEL_PARAMETERS = ("Ir", "m1r1", "I1", "b1", "cf1", "m2r2", "m2", "I2", "b2", "cf2")
#: The success test's tolerances on the final state (benchmark convention: rad, rad, rad/s, rad/s).
EPSILON = (0.35, 0.35, 1.0, 1.0)
#: Levels per criterion.
N_VAR = 21
#: Runs per noise level.
REPETITIONS = 10
#: Runs with random perturbation profiles.
PERTURBATION_RUNS = 50
#: The benchmark plant's gear ratio (its ``DoublePendulumPlant`` default), for the rotor inertia ``Ir``.
GEAR_RATIO = 6.0
#: The most levels, repetitions and perturbation runs a battery takes (about 10^5 runs of 10 s at most).
MAX_LEVELS, MAX_REPETITIONS, MAX_PERTURBATION_RUNS = 1001, 100, 10_000
#: The random pulses: per joint, the least time between pulses (s), widths (s), amplitudes (N m).
PULSES = MappingProxyType({"per_joint": 3, "min_gap": 1.0, "sigma_range": (0.05, 0.1),
                           "amplitude_range": (0.5, 5.0)})
_RANGES = MappingProxyType({"velocity_noise": (0.0, 0.5), "torque_noise": (0.0, 1.1), "torque_response": (0.1, 2.0),
                            "delay": (0.0, 0.04)})


def _par_list(x0, lo, hi, n):
    """The benchmark's ``get_par_list``: ``linspace(lo, hi, n) x0`` (n made odd), or ``linspace(0, hi, n) x0`` at 0."""
    if x0 != 0:
        if n % 2 == 0:
            n += 1
        return np.linspace(lo, hi, n) * x0
    return np.linspace(0, hi, n) * x0


def model_variations(n: int = N_VAR) -> dict:
    """The values each model parameter takes in the battery (benchmark units: kg m, kg m^2, kg, N m s/rad, N m)."""
    p = BENCHMARK_PARAMETERS
    return {
        "Ir": np.linspace(0.0, 1e-4, n),
        "m1r1": _par_list(p["m1"] * p["r1"], 0.75, 1.25, n),
        "I1": _par_list(p["I1"], 0.75, 1.25, n),
        "b1": np.linspace(-0.1, 0.1, n),
        "cf1": np.linspace(-0.2, 0.2, n),
        "m2r2": _par_list(p["m2"] * p["r2"], 0.75, 1.25, n),
        "m2": _par_list(p["m2"], 0.75, 1.25, n),
        "I2": _par_list(p["I2"], 0.75, 1.25, n),
        "b2": np.linspace(-0.1, 0.1, n),
        "cf2": np.linspace(-0.2, 0.2, n),
    }


def criterion_values(n: int = N_VAR) -> dict:
    """The levels of the other criteria: noise sigmas (rad/s, N m), response factors, delays (s)."""
    return {k: np.linspace(lo, hi, n) for k, (lo, hi) in _RANGES.items()}


def varied_arm(name: str, value: float) -> np.ndarray:
    """The packed parameters (the layout of :attr:`twolink.Arm.packed`) of the benchmark's arm with one
    parameter changed as the battery changes it.

    ``m1r1`` and ``m2r2`` change the centre of mass (``r = value / m``), ``m2`` the mass alone; the
    inertias about the joints stay (so the inertia about the centre of mass follows); ``b`` and ``cf``
    may be negative (the battery's trusted arms: :class:`twolink.Arm` refuses them).
    """
    p = dict(BENCHMARK_PARAMETERS)
    fr = {"b1": 0.0, "b2": 0.0, "cf1": 0.0, "cf2": 0.0}
    Ir = 0.0
    if name == "Ir":
        Ir = float(value)
    elif name == "m1r1":
        p["r1"] = value / p["m1"]
    elif name == "m2r2":
        p["r2"] = value / p["m2"]
    elif name in ("I1", "I2", "m2"):
        p[name] = float(value)
    elif name in fr:
        fr[name] = float(value)
    else:
        raise ValueError(f"name must be one of {', '.join(MODEL_PARAMETERS)}, got {name!r}")
    P = _model.lumped(p["l1"], p["l2"], p["m1"], p["m2"], p["r1"], p["r2"], p["I1"] - p["m1"] * p["r1"] ** 2,
                      p["I2"] - p["m2"] * p["r2"] ** 2, p["g"], (0.0, 0.0), fr["b1"], fr["b2"], fr["cf1"],
                      fr["cf2"], Ir, GEAR_RATIO)
    return np.array(P, dtype=float)


def succeeded(q, qd) -> np.ndarray:
    """Whether final states (twolink's angles, (..., 2) each) pass the leaderboard's test: the benchmark state,
    wrapped to the top (``q1 mod 2 pi``, ``q2`` to ``[-pi, pi)``), within :data:`EPSILON` of ``(pi, 0, 0, 0)``."""
    X = to_benchmark(np.asarray(q, float), np.asarray(qd, float))
    y1 = X[..., 0] % (2 * np.pi)
    y2 = (X[..., 1] + np.pi) % (2 * np.pi) - np.pi
    e = EPSILON
    return ((np.abs(y1 - np.pi) < e[0]) & (np.abs(y2) < e[1]) & (np.abs(X[..., 2]) < e[2])
            & (np.abs(X[..., 3]) < e[3]))


def battery_score(successes: dict) -> dict:
    """The leaderboard's percentages and score from the runs' successes.

    ``successes`` maps each of :data:`CRITERIA_KEYS` to booleans: ``model`` a dict of one sequence per
    parameter (all runs count), ``velocity_noise`` and ``torque_noise`` one sequence of repetitions per
    level (a level passes when more than half succeed), the others one per run. Returns the six
    percentages (0-100) and ``score`` (their mean over 100), as ``benchmark_scores.get_scores`` and
    ``create_leaderboard.py`` compute them.
    """
    out = {}
    model = [bool(x) for runs in successes["model"].values() for x in runs]
    out["model"] = sum(model) / len(model)
    for k in ("velocity_noise", "torque_noise"):
        levels = [bool(np.average(np.asarray(r, dtype=float)) > 0.5) for r in successes[k]]
        out[k] = sum(levels) / len(levels)
    for k in ("torque_response", "delay", "perturbations"):
        runs = [bool(x) for x in successes[k]]
        out[k] = sum(runs) / len(runs)
    score = float(sum(out[k] / 6.0 for k in CRITERIA_KEYS))
    res = {k: 100.0 * out[k] for k in CRITERIA_KEYS}
    res["score"] = score
    return res


def _steps_and_index(duration):
    """The benchmark's steps (``while t < tf: t += dt``) and the perturbation row it reads at each
    (``int(t / dt)`` of its accumulated time)."""
    t, idx = 0.0, []
    while t < duration:
        idx.append(int(t / DT))
        t += DT
    return len(idx), np.array(idx)


def perturbation_profiles(system: str, runs: int, seed=0, duration: float = T_FINAL) -> list:
    """The battery's external torque profiles (N m), one ``(steps, 2)`` array per run, one row per step.

    Drawn as the benchmark's ``get_random_gauss_perturbation_array`` draws them (:data:`PULSES`; the
    generator seeded by ``seed``, an int or a ``SeedSequence``), read at each step at the row its
    simulator reads (``int(t / dt)`` of its summed time), and zero on the passive joint, whose pulses
    the benchmark's plant multiplies by zero (its actuation matrix).
    """
    n, idx = _steps_and_index(duration)
    passive = SYSTEMS[system].index(0.0)
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(runs):
        prof, _mu, _sigma, _amp = random_gaussian_profile(rng, duration, DT, **PULSES)
        rows = np.zeros((n, 2))
        ok = idx < len(prof)
        rows[ok] = prof[idx[ok]]
        rows[:, passive] = 0.0
        out.append(rows)
    return out


class _Runner:
    """Runs a criterion's variations: one batch for a controller with a compiled law, else one run at a time;
    with ``workers`` or ``dask``, in chunks spread over processes (the same outcomes whatever the split)."""

    def __init__(self, controller, system, duration, batch, workers=1, dask=None):
        self.controller, self.system = controller, system
        self.arm = benchmark_arm()
        self.limits = run_limits(system, PASSIVE_LIMIT)
        self.duration = duration
        self.batch = batch
        self.runs = 0
        self.workers, self.dask = workers, dask

    def spread(self, plants, perturbs):
        """Successes of the runs, split over the workers in chunks (in order)."""
        B = len(plants if plants is not None else perturbs)
        if self.workers == 1 and self.dask is None:
            return self.run(plants, perturbs)
        from functools import partial

        from ..parallel import chunk_slices, default_chunk_size, run_chunks

        self.runs += B
        slices = chunk_slices(B, default_chunk_size(B, self.workers))
        chunks = [(None if plants is None else plants[s], None if perturbs is None else perturbs[s]) for s in slices]
        job = partial(_chunk, self.controller, self.system, self.duration, self.batch)
        return [x for part in run_chunks(job, chunks, workers=self.workers, dask=self.dask) for x in part]

    def _one(self, plant, perturb, B):
        q0 = np.broadcast_to(np.asarray(Q0), (B, 2)) if B else Q0
        try:
            res = simulate(self.arm, self.controller, q0=q0, qd0=np.zeros_like(q0), duration=self.duration, dt=DT,
                           integrator="rk4", torque_limits=self.limits, substeps=1, record="final",
                           perturb=perturb, plant=plant)
        except SimulationError:
            return None
        return succeeded(res.q[-1], res.qd[-1])

    def run(self, plants, perturbs):
        """Successes of the runs ``(plants[i], perturbs[i])`` (either list may be None: no change)."""
        B = len(plants if plants is not None else perturbs)
        self.runs += B
        if self.batch and B > 1:
            plant = None if plants is None else np.array(plants)
            pert = None if perturbs is None else _stack(perturbs)
            ok = self._one(plant, pert, B)
            if ok is not None:
                return [bool(x) for x in ok]
        out = []
        for i in range(B):
            ok = self._one(None if plants is None else plants[i], None if perturbs is None else perturbs[i], 0)
            out.append(False if ok is None else bool(ok))
        return out


def _chunk(controller, system, duration, batch, runs):
    """A worker's share of a criterion: ``runs = (plants, perturbs)`` (module level, so that it pickles)."""
    return _Runner(controller, system, duration, batch).run(*runs)


def _stack(perts):
    """One per-arm :class:`Perturbations` from single-arm ones (each arm's seed its own)."""
    f = {}
    for name in ("q_noise", "qd_noise", "q_filter", "qd_filter", "torque_noise"):
        f[name] = np.array([np.broadcast_to(getattr(p, name), (2,)) for p in perts])
    for name in ("delay", "torque_response"):
        f[name] = np.array([float(getattr(p, name)) for p in perts])
    f["seed"] = np.array([int(p.seed) for p in perts])
    profs = [p.profile for p in perts]
    if any(x is not None for x in profs):
        n = max(len(x) for x in profs if x is not None)
        P = np.zeros((n, len(perts), 2))
        for i, x in enumerate(profs):
            if x is not None:
                P[:len(x), i] = x
        f["profile"] = P
    return Perturbations(**f)


def robustness(controller, system: str = "acrobot", *, seed: int = 0, n_var: int = N_VAR,
               repetitions: int = REPETITIONS, perturbation_runs: int = PERTURBATION_RUNS,
               duration: float = T_FINAL, batch: bool | None = None, velocity_filter: float | None = None,
               workers: int = 1, dask=None) -> dict:
    """The RealAIGym v2 robustness battery of ``controller`` on ``system`` (see the module docstring).

    Parameters
    ----------
    controller : Controller
        A twolink controller (a user's too); its ``model`` or, without one, the nominal arm
        is what it computes with in every run, the model error runs included.
    system : {"acrobot", "pendubot"}
    seed : int
        Seeds every noise stream and perturbation profile (>= 0): the same seed, the same result.
    n_var, repetitions, perturbation_runs : int
        Levels per criterion (21), runs per noise level (10) and random perturbation runs (50): the
        leaderboard's numbers by default; smaller ones give a quick, coarser battery.
    duration : float
        Run length (s), 10 by default.
    batch : bool, optional
        Run each criterion's variations as one batch (default for a controller with a compiled
        law, whose arms run independently) or one run at a time (any other controller, as the
        benchmark does).
    workers : int
        Local processes to spread the runs over (>= 1; 1: this process), in chunks of each criterion;
        the outcomes do not depend on the split. The controller must pickle.
    dask : str or distributed.Client, optional
        A Dask scheduler's address or client instead of local processes.
    velocity_filter : float, optional
        Also run the velocity noise criterion with the measured rates through the simulator's
        first-order low-pass filter of this ``alpha`` (in (0, 1]; the same noise draws), reported as
        ``velocity_noise_filtered``. The v2 leaderboard runs it unfiltered only, so it is not in
        ``score``.

    Returns
    -------
    dict
        ``model``, ``velocity_noise``, ``torque_noise``, ``torque_response``, ``delay``,
        ``perturbations`` (percent, 0-100), ``score`` (their mean / 100), ``runs`` (simulations run),
        ``seconds`` (wall time) and ``successes`` (each run's outcome, as :func:`battery_score` takes them).
    """
    if system not in SYSTEMS:
        raise ValueError(f"system must be one of {sorted(SYSTEMS)}, got {system!r}")
    for name, v, lo, hi in (("seed", seed, 0, 2 ** 63 - 1), ("n_var", n_var, 2, MAX_LEVELS),
                            ("repetitions", repetitions, 1, MAX_REPETITIONS),
                            ("perturbation_runs", perturbation_runs, 1, MAX_PERTURBATION_RUNS)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not lo <= v <= hi:
            raise ValueError(f"{name} must be a whole number in {lo}..{hi}, got {v!r}")
    if not (isinstance(duration, (int, float)) and math.isfinite(duration) and duration > 0):
        raise ValueError(f"duration must be a number of seconds > 0, got {duration!r}")
    if velocity_filter is not None and not (isinstance(velocity_filter, (int, float)) and 0.0 < velocity_filter <= 1.0):
        raise ValueError(f"velocity_filter must be the filter's alpha in (0, 1], got {velocity_filter!r}")
    if batch is None:
        from ..control.base import capabilities

        caps = capabilities(controller)
        batch = caps.kernel_spec is not None and not caps.reason
    t_start = time.perf_counter()
    if isinstance(workers, bool) or not isinstance(workers, (int, np.integer)) or workers < 1:
        raise ValueError(f"workers must be a whole number >= 1, got {workers!r}")
    runner = _Runner(controller, system, duration, bool(batch), int(workers), dask)
    ss = np.random.SeedSequence(int(seed))
    s_vn, s_tn, s_pert = ss.spawn(3)
    active = SYSTEMS[system].index(max(SYSTEMS[system]))
    succ = {}

    # Model errors: each parameter alone, the controller keeping the nominal arm.
    mv = model_variations(n_var)
    rows = [varied_arm(name, v) for name in MODEL_PARAMETERS for v in mv[name]]
    flat = runner.spread(rows, None)   # (one batch of all the model's runs)
    succ["model"], at = {}, 0
    for name in MODEL_PARAMETERS:
        succ["model"][name] = flat[at:at + len(mv[name])]
        at += len(mv[name])

    levels = criterion_values(n_var)

    def noisy(levels_, make, seq):
        seeds = np.random.default_rng(seq).integers(0, 2 ** 62, size=(len(levels_), repetitions))
        perts = [make(lv, int(s)) for lv, row in zip(levels_, seeds) for s in row]
        flat = runner.spread(None, perts)
        return [flat[i * repetitions:(i + 1) * repetitions] for i in range(len(levels_))]

    succ["velocity_noise"] = noisy(levels["velocity_noise"],
                                   lambda s, sd: Perturbations(qd_noise=s, seed=sd), s_vn)
    filtered = None
    if velocity_filter is not None:
        filtered = noisy(levels["velocity_noise"],
                         lambda s, sd: Perturbations(qd_noise=s, qd_filter=float(velocity_filter), seed=sd), s_vn)
    tn = np.zeros(2)

    def torque_noise(s, sd):
        tn[:] = 0.0
        tn[active] = s
        return Perturbations(torque_noise=tn.copy(), seed=sd)

    succ["torque_noise"] = noisy(levels["torque_noise"], torque_noise, s_tn)
    succ["torque_response"] = runner.spread(None, [Perturbations(torque_response=k) for k in levels["torque_response"]])
    # The benchmark's delay in steps is int(delay / dt) (+ 1 rows back in its record): the delay as it acts.
    succ["delay"] = runner.spread(None, [Perturbations(delay=int(d / DT) * DT) for d in levels["delay"]])

    perts = [Perturbations(profile=p) for p in perturbation_profiles(system, perturbation_runs, s_pert, duration)]
    succ["perturbations"] = runner.spread(None, perts)

    out = battery_score(succ)
    if filtered is not None:
        out["velocity_noise_filtered"] = 100.0 * sum(float(np.average(r)) > 0.5 for r in filtered) / len(filtered)
        succ["velocity_noise_filtered"] = filtered
    out["runs"] = runner.runs
    out["seconds"] = time.perf_counter() - t_start
    out["successes"] = succ
    return out

