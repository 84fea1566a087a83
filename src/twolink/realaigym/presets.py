"""Named underactuated arms from the literature, as twolink :class:`~twolink.arm.Arm` objects.

* :func:`arm`: the RealAIGym benchmark's double pendulum, design C.1 /
  model 1.0 of DFKI's ``double_pendulum`` repository, as its v2 simulation
  leaderboards use it. The benchmark gives each link's inertia about its
  *joint*; twolink's ``I1, I2`` are about the link's centre of mass, so they
  are converted by the parallel-axis theorem, ``I_com = I_joint - m r^2``.
  The parameter file of model 1.0 also has joint friction (b 0.001 N m s/rad,
  Coulomb 0.16 and 0.12 N m) and a rotor inertia (6.29e-5 kg m^2), but the
  leaderboards set all of them to zero (``sim_parameters.py``), which is what
  this arm is; the benchmark calls that model 1.1.
* :func:`gymnasium_acrobot`: Gymnasium's ``Acrobot-v1`` (unit masses and
  lengths, centres of mass at mid-link, inertia 1 kg m^2 about each centre of
  mass, g = 9.8).

* :func:`drake_acrobot`: Drake's ``AcrobotPlant`` with its default
  ``AcrobotParams`` (Spong's acrobot as Tedrake's Underactuated Robotics uses
  it), viscous joint damping b1 = b2 = 0.1 N m s/rad included. Drake measures
  ``q1`` from the downward vertical too.
"""

from __future__ import annotations

from types import MappingProxyType

from ..arm import Arm

__all__ = ["arm", "gymnasium_acrobot", "drake_acrobot", "PRESETS", "BENCHMARK_PARAMETERS", "DRAKE_PARAMETERS"]

#: The benchmark's own numbers for design C.1 / model 1.0 (friction and rotor inertia zeroed as in the
#: v2 leaderboards): masses (kg), lengths and centre-of-mass distances (m), inertias about the JOINT (kg m^2).
BENCHMARK_PARAMETERS = MappingProxyType({
    "m1": 0.5234602302310271, "m2": 0.6255677234174437,
    "l1": 0.2, "l2": 0.3,
    "r1": 0.2, "r2": 0.25569305436052964,
    "I1": 0.031887199591513114, "I2": 0.05086984812807257,
    "g": 9.81,
})


def arm() -> Arm:
    """The RealAIGym benchmark's double pendulum (design C.1, model 1.0, no friction).

    Returns
    -------
    Arm
        ``l1 = 0.2, l2 = 0.3`` m, ``m1 = 0.5235, m2 = 0.6256`` kg, centres of
        mass at ``lc1 = 0.2, lc2 = 0.2557`` m, ``g = 9.81``, and the inertias
        about the centres of mass, ``I - m r^2`` of the benchmark's joint-axis
        inertias. Its torque limits (6 N m on the active joint) are in
        :data:`twolink.realaigym.SYSTEMS`.

    Examples
    --------
    >>> a = arm()
    >>> round(a.I1 + a.m1 * a.lc1 ** 2, 15)   # the benchmark's I1, about the shoulder
    0.031887199591513
    """
    p = BENCHMARK_PARAMETERS
    return Arm(l1=p["l1"], l2=p["l2"], m1=p["m1"], m2=p["m2"], lc1=p["r1"], lc2=p["r2"],
               I1=p["I1"] - p["m1"] * p["r1"] ** 2, I2=p["I2"] - p["m2"] * p["r2"] ** 2, g=p["g"])


def gymnasium_acrobot() -> Arm:
    """Gymnasium's ``Acrobot-v1`` arm.

    Returns
    -------
    Arm
        ``l1 = l2 = 1`` m, ``m1 = m2 = 1`` kg, ``lc1 = lc2 = 0.5`` m, ``I1 = I2 = 1``
        kg m^2 about the centres of mass (Gymnasium's ``LINK_MOI``), ``g = 9.8``.
        Gymnasium measures ``theta1`` from the downward vertical as the
        benchmark does, so :func:`twolink.realaigym.to_benchmark` gives its state.
    """
    return Arm(l1=1.0, l2=1.0, m1=1.0, m2=1.0, lc1=0.5, lc2=0.5, I1=1.0, I2=1.0, g=9.8)


#: Drake's ``AcrobotParams`` defaults (drake/examples/acrobot/acrobot_params.named.yaml): masses (kg), lengths
#: and centre-of-mass distances (m), inertias about the CENTRES OF MASS (kg m^2), damping (N m s/rad), gravity.
DRAKE_PARAMETERS = MappingProxyType({
    "m1": 1.0, "m2": 1.0, "l1": 1.0, "l2": 2.0, "lc1": 0.5, "lc2": 1.0, "Ic1": 0.083, "Ic2": 0.33,
    "b1": 0.1, "b2": 0.1, "gravity": 9.81,
})


def drake_acrobot() -> Arm:
    """Drake's ``AcrobotPlant`` with its default parameters.

    Returns
    -------
    Arm
        ``l1 = 1, l2 = 2`` m, ``m1 = m2 = 1`` kg, ``lc1 = 0.5, lc2 = 1`` m,
        ``I1 = 0.083, I2 = 0.33`` kg m^2 about the centres of mass, viscous
        damping ``b1 = b2 = 0.1`` N m s/rad, ``g = 9.81``. Drake actuates the
        elbow alone: simulate it with ``torque_limits=(0.0, limit)``.

    Examples
    --------
    >>> a = drake_acrobot()
    >>> a.b1, a.b2, a.I2
    (0.1, 0.1, 0.33)
    """
    p = DRAKE_PARAMETERS
    return Arm(l1=p["l1"], l2=p["l2"], m1=p["m1"], m2=p["m2"], lc1=p["lc1"], lc2=p["lc2"], I1=p["Ic1"],
               I2=p["Ic2"], g=p["gravity"], b1=p["b1"], b2=p["b2"])


#: Preset name -> function returning the arm.
PRESETS = MappingProxyType({"realaigym": arm, "gymnasium-acrobot": gymnasium_acrobot,
                            "drake-acrobot": drake_acrobot})
