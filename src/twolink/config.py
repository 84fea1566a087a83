"""TOML configuration files.

A config file describes an arm and simulation settings, for example::

    [arm]
    l1 = 1.0          # m
    l2 = 0.7          # m
    m1 = 1.0          # kg
    m2 = 1.0          # kg
    base = [0.0, 0.0] # m
    g = 9.81          # m/s^2
    b1 = 0.0          # N m s/rad, viscous damping of joint 1 (b2 for joint 2)
    cf1 = 0.0         # N m, Coulomb friction of joint 1 (cf2 for joint 2)

    [sim]
    dt = 0.001        # s
    integrator = "rk4"

Every key is optional; command-line options override the file.
"""

from __future__ import annotations

import sys

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

ARM_KEYS = ("l1", "l2", "m1", "m2", "lc1", "lc2", "I1", "I2", "g", "base", "b1", "b2", "cf1", "cf2", "Ir", "gr")
SIM_KEYS = ("dt", "integrator", "duration", "control_dt")
SECTIONS = {"arm": ARM_KEYS, "sim": SIM_KEYS}


def load_config(path) -> dict:
    """Read and check a twolink TOML config file.

    Parameters
    ----------
    path : str or os.PathLike
        The file.

    Returns
    -------
    config : dict
        ``{"arm": {...}, "sim": {...}}`` with only the keys the file gives.

    Raises
    ------
    ValueError
        If the file cannot be read, is not valid TOML, or has an unknown
        section or key; the message names the file and the key.
    """
    try:
        with open(path, "rb") as fh:
            data = tomllib.load(fh)
    except OSError as exc:
        raise ValueError(f"config file {str(path)!r} cannot be read: {exc.strerror or exc}") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ValueError(f"config file {str(path)!r} is not valid TOML: {exc}") from None
    out = {}
    for section, value in data.items():
        if section not in SECTIONS:
            raise ValueError(f"config file {str(path)!r}: unknown section [{section}], "
                             f"expected one of {', '.join('[' + s + ']' for s in SECTIONS)}")
        if not isinstance(value, dict):
            raise ValueError(f"config file {str(path)!r}: {section} must be a table [{section}]")
        for key, v in value.items():
            if key not in SECTIONS[section]:
                raise ValueError(f"config file {str(path)!r}: unknown key {key!r} in [{section}], "
                                 f"expected one of {', '.join(SECTIONS[section])}")
            _check_type(path, section, key, v)
        out[section] = dict(value)
    return out


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _check_type(path, section: str, key: str, v) -> None:
    """A value of the right TOML type: numbers for numbers (``true`` is not 1), a pair for ``base``."""
    where = f"config file {str(path)!r}: [{section}] {key}"
    if key == "integrator":
        if not isinstance(v, str):
            raise ValueError(f"{where} must be a string such as \"rk4\", got {v!r}")
    elif key == "base":
        if not (isinstance(v, list) and len(v) == 2 and all(_is_number(x) for x in v)):
            raise ValueError(f"{where} must be [x, y], two numbers in m, got {v!r}")
    elif not _is_number(v):
        raise ValueError(f"{where} must be a number, got {v!r}")


def arm_from_config(config: dict, **overrides):
    """An :class:`~twolink.Arm` from a config's ``[arm]`` table and overrides.

    Missing values take the CLI's default arm: l1 = 1.0 m, l2 = 0.7 m,
    m1 = m2 = 1 kg, base at the origin, g = 9.81 m/s^2. Overrides that are
    ``None`` are ignored.
    """
    from .arm import Arm

    kwargs = dict(DEFAULT_ARM)
    kwargs.update(config.get("arm", {}))
    kwargs.update({k: v for k, v in overrides.items() if v is not None})
    if "base" in kwargs and isinstance(kwargs["base"], list):
        kwargs["base"] = tuple(kwargs["base"])
    return Arm(**kwargs)


DEFAULT_ARM = {"l1": 1.0, "l2": 0.7, "m1": 1.0, "m2": 1.0, "g": 9.81, "base": (0.0, 0.0)}
