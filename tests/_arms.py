"""Random arms for the tests that compare twolink with another derivation or engine."""

from __future__ import annotations

from twolink import Arm


def random_arm(rng, mass=(0.2, 5.0), lc=(-0.2, 1.1), inertia=(0.005, 0.5), g=(0.0, 20.0), base=2.0):
    """An arm with link lengths in [0.2, 2] m and the other parameters drawn from the given ranges.

    ``lc`` is a fraction of each link's length (beyond the ends too), ``base`` the half-width (m) of the
    square the base is drawn from. The draws come in a fixed order, so a seed gives the same arm.
    """
    l1, l2 = rng.uniform(0.2, 2.0, 2)
    return Arm(l1, l2, *rng.uniform(*mass, 2), lc1=rng.uniform(*lc) * l1, lc2=rng.uniform(*lc) * l2,
               I1=rng.uniform(*inertia), I2=rng.uniform(*inertia), g=rng.uniform(*g),
               base=tuple(rng.uniform(-base, base, 2)))


# The ranges of the linearisation and SymPy tests (lighter arms, massless inertia allowed, a nearer base).
NARROW = dict(mass=(0.2, 3.0), lc=(-0.3, 1.2), inertia=(0.0, 0.5), g=(0.0, 15.0), base=1.0)
