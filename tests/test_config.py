"""TOML config files: loading, errors naming the file and key, and the arm they build."""

from __future__ import annotations

import re

import pytest

from twolink import Arm
from twolink.config import DEFAULT_ARM, arm_from_config, load_config


def write(tmp_path, text, name="arm.toml", mode="w"):
    path = tmp_path / name
    if mode == "w":
        path.write_text(text)
    else:
        path.write_bytes(text)
    return path


def test_load_full_config(tmp_path):
    path = write(tmp_path, """
[arm]
l1 = 1.2        # m
l2 = 0.8
m1 = 2.0
m2 = 0.5
lc2 = 0.3
I2 = 0.01
g = 3.7
base = [0.5, -0.25]

[sim]
dt = 0.002
integrator = "rk4"
duration = 3.0
control_dt = 0.01
""")
    cfg = load_config(path)
    assert cfg == {"arm": {"l1": 1.2, "l2": 0.8, "m1": 2.0, "m2": 0.5, "lc2": 0.3, "I2": 0.01, "g": 3.7,
                           "base": [0.5, -0.25]},
                   "sim": {"dt": 0.002, "integrator": "rk4", "duration": 3.0, "control_dt": 0.01}}
    arm = arm_from_config(cfg)
    assert arm == Arm(1.2, 0.8, 2.0, 0.5, lc2=0.3, I2=0.01, g=3.7, base=(0.5, -0.25))
    assert arm.lc1 == 0.6 and arm.I1 == pytest.approx(2.0 * 1.44 / 12)  # defaulted ones derived
    assert load_config(str(path)) == cfg  # str and Path both work


def test_empty_and_partial_configs(tmp_path):
    assert load_config(write(tmp_path, "")) == {}
    cfg = load_config(write(tmp_path, "[sim]\ndt = 0.01\n"))
    assert cfg == {"sim": {"dt": 0.01}}
    assert arm_from_config(cfg) == Arm(**DEFAULT_ARM)
    assert Arm(**DEFAULT_ARM) == Arm(1.0, 0.7, 1.0, 1.0, g=9.81, base=(0.0, 0.0))


def test_overrides_win_and_none_is_ignored(tmp_path):
    cfg = load_config(write(tmp_path, "[arm]\nl1 = 2.0\nm2 = 3.0\n"))
    arm = arm_from_config(cfg, l1=1.5, l2=None, g=0.0, base=(1.0, 1.0))
    assert (arm.l1, arm.l2, arm.m2, arm.g, arm.base) == (1.5, 0.7, 3.0, 0.0, (1.0, 1.0))
    assert arm_from_config({}, m1=None) == Arm(**DEFAULT_ARM)


def test_missing_file(tmp_path):
    path = tmp_path / "nope.toml"
    with pytest.raises(ValueError, match=rf"^config file {re.escape(repr(str(path)))} cannot be read: "
                                         r"No such file or directory"):
        load_config(path)


def test_directory_is_not_a_config(tmp_path):
    with pytest.raises(ValueError, match=rf"config file {re.escape(repr(str(tmp_path)))} cannot be read"):
        load_config(tmp_path)


@pytest.mark.parametrize("text", ["[arm\nl1 = 1", "[arm]\nl1 = = 2\n", "[arm]\nl1 = 1\nl1 = 2\n"])
def test_bad_toml(tmp_path, text):
    path = write(tmp_path, text, "bad.toml")
    with pytest.raises(ValueError, match=rf"^config file {re.escape(repr(str(path)))} is not valid TOML: .*line"):
        load_config(path)


def test_binary_file_is_not_toml(tmp_path):
    path = write(tmp_path, b"\xff\xfe\x00[arm]", "bin.toml", mode="wb")
    with pytest.raises(ValueError, match=r"bin\.toml' is not valid TOML"):
        load_config(path)


def test_unknown_key_and_section(tmp_path):
    path = write(tmp_path, "[arm]\nl1 = 1.0\nlength2 = 0.5\n", "k.toml")
    with pytest.raises(ValueError, match=r"k\.toml': unknown key 'length2' in \[arm\], expected one of "
                                         r"l1, l2, m1, m2, lc1, lc2, I1, I2, g, base, b1, b2, cf1, cf2, Ir, gr$"):
        load_config(path)
    path = write(tmp_path, "[sim]\nstep = 0.1\n", "s.toml")
    with pytest.raises(ValueError, match=r"s\.toml': unknown key 'step' in \[sim\], expected one of dt, "):
        load_config(path)
    path = write(tmp_path, "[robot]\nl1 = 1.0\n", "r.toml")
    with pytest.raises(ValueError, match=r"r\.toml': unknown section \[robot\], expected one of \[arm\], \[sim\]$"):
        load_config(path)
    path = write(tmp_path, "arm = 3\n", "t.toml")
    with pytest.raises(ValueError, match=r"t\.toml': arm must be a table \[arm\]"):
        load_config(path)


@pytest.mark.parametrize("line, match", [
    ("l1 = -1.0", r"l1 must be in \[0\.001, 1000\] m, got -1"),
    ("g = -9.81", r"g must be in \[0, 1000\] m/s\^2, got -9\.81"),
    ('m1 = "heavy"', r"\[arm\] m1 must be a number, got 'heavy'"),
    ("l1 = true", r"\[arm\] l1 must be a number, got True"),
    ("base = [1.0]", r"\[arm\] base must be \[x, y\], two numbers in m, got \[1\.0\]"),
    ("I1 = nan", r"I1 must be a finite number"),
])
def test_bad_values_are_reported_by_the_arm(tmp_path, line, match):
    # Wrong TOML types are refused by load_config (naming the file and the key), bad numbers by the Arm.
    with pytest.raises(ValueError, match=match):
        arm_from_config(load_config(write(tmp_path, f"[arm]\n{line}\n")))


def test_a_command_reads_its_config_file_once(tmp_path, capsys, monkeypatch):
    # `simulate spring` takes the arm and the [sim] settings from the same file: one read, so a
    # file that changes (or a pipe that can be read once) gives one consistent configuration.
    import builtins
    import json

    import twolink.config
    from twolink.cli import main

    path = write(tmp_path, '[arm]\nl1 = 1.0\nl2 = 1.0\n[sim]\ndt = 0.002\nduration = 0.2\n', "once.toml")
    opened = []

    def counting_open(file, *args, **kwargs):
        opened.append(str(file))
        return builtins.open(file, *args, **kwargs)

    monkeypatch.setattr(twolink.config, "open", counting_open, raising=False)
    rc = main(["simulate", "spring", "--k", "100", "--b", "10", "--rest", "1.0", "0.5", "--start", "1.2", "0.3",
               "--config", str(path), "--json"])
    out, err = capsys.readouterr()
    assert rc == 0, err
    assert opened == [str(path)]
    report = json.loads(out)
    assert report["dt"] == 0.002 and report["duration"] == pytest.approx(0.2)
    # The [arm] table was used too: the effective masses at the rest pose are those of l1 = l2 = 1 m
    # (Lambda = J^-T M J^-1, computed here with numpy), not of the default arm (l2 = 0.7 m).
    import numpy as np

    arm = Arm(1.0, 1.0, 1.0, 1.0)
    q = arm.ik_near([1.0, 0.5], arm.ik([1.2, 0.3]))
    j_inv = np.linalg.inv(arm.jacobian(q))
    masses = np.linalg.eigvalsh(j_inv.T @ arm.mass_matrix(q) @ j_inv)
    assert sorted(report["effective_mass"]) == pytest.approx(masses, rel=1e-9)
