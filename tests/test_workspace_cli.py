"""``twolink workspace`` and ``twolink reach``: JSON keys and values, plots, exit codes."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from twolink import Arm, cli
from twolink import workspace as ws


def run(capsys, *argv):
    code = cli.main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def run_json(capsys, *argv):
    code, out, err = run(capsys, *argv, "--json")
    assert code == 0, err
    return json.loads(out)


def test_workspace_preset_json(capsys):
    data = run_json(capsys, "workspace", "--preset", "mini-project")
    assert {"points", "area", "area_sampled", "bounds"} <= set(data)
    assert data["points"] == 111 * 111                       # 35..145 deg in 1 deg steps, both ends
    assert data["limits"]["convention"] == "absolute"
    np.testing.assert_allclose(data["limits"]["q1"], np.radians([35.0, 145.0]))
    assert data["steps"]["dq1"] == pytest.approx(math.radians(1.0))
    # exact area, in m^2, for the default arm l1 = 1, l2 = 0.7
    assert data["area"] == pytest.approx(ws.area(Arm(1.0, 0.7, 1.0, 1.0), ws.MINI_PROJECT), rel=1e-12)
    assert data["area_sampled"] == pytest.approx(data["area"], rel=0.02)
    # bounds: both links at 35 deg gives the lowest and rightmost point, stretched upright the top
    c, s = math.cos(math.radians(35)), math.sin(math.radians(35))
    np.testing.assert_allclose(data["bounds"]["x"], [-1.7 * c, 1.7 * c])
    np.testing.assert_allclose(data["bounds"]["y"], [1.7 * s, 1.7])


def test_workspace_full_rotation_and_overrides(capsys):
    data = run_json(capsys, "workspace", "--l1", "0.5", "--l2", "0.25", "--base", "1", "2",
                    "--dq1", "10", "--dq2", "10")
    assert data["area"] == pytest.approx(4 * math.pi * 0.5 * 0.25, rel=1e-9)
    assert data["points"] == 36 * 36
    np.testing.assert_allclose(data["bounds"]["x"], [0.25, 1.75])
    # explicit options override the preset
    data = run_json(capsys, "workspace", "--preset", "mini-project", "--angles", "relative", "--q1=-30:30",
                    "--dq1", "5")
    assert data["limits"]["convention"] == "relative"
    np.testing.assert_allclose(data["limits"]["q1"], np.radians([-30.0, 30.0]))
    assert data["points"] == 13 * 111


def test_workspace_human_output(capsys):
    code, out, err = run(capsys, "workspace", "--q1", "0:90", "--q2", "10:170", "--dq1", "2", "--dq2", "2")
    assert code == 0 and err == ""
    assert "points: 3726 " in out                             # 46 x 81 configurations
    # q2 in (0, pi) and q1 over 90 deg: one pose per point, area = (pi/2) l1 l2 (cos 10 - cos 170)
    expected = math.pi / 2 * 0.7 * (math.cos(math.radians(10)) - math.cos(math.radians(170)))
    assert f"area (exact): {expected:.6f} m^2" in out


@pytest.mark.parametrize("suffix", [".png", ".svg"])
def test_workspace_writes_a_plot(capsys, tmp_path, suffix):
    out = tmp_path / f"ws{suffix}"
    data = run_json(capsys, "workspace", "--preset", "mini-project", "--dq1", "5", "--dq2", "5",
                    "--out", str(out), "--colour", "manipulability")
    assert data["out"] == str(out)
    assert out.stat().st_size > 5000
    head = out.read_bytes()[:8]
    assert head.startswith(b"\x89PNG") if suffix == ".png" else b"<?xml" in head or b"<svg" in head


@pytest.mark.parametrize("argv, message", [
    (["--q1", "50:10"], "--q1 must have MIN <= MAX"),
    (["--q2", "a:b"], "is not a number"),
    (["--q1", "nan:3"], "is not a finite number"),
    (["--q1", "10"], "--q1 must be MIN:MAX"),
    (["--dq1", "0"], "--dq1 must be a finite step > 0 deg, got 0"),
    (["--dq2", "-1"], "--dq2 must be a finite step > 0 deg, got -1"),
    (["--q1", "0:100", "--dq1", "200"], "--dq1 must be <= the range width 100 deg, got 200"),
    (["--dq2", "400"], "--dq2 must be <= the range width 360 deg"),
    (["--dq1", "x"], "invalid float value"),
    (["--angles", "sideways"], "invalid choice"),
    (["--out", "plot.jpg"], "--out must name a .png, .svg or .pdf file"),
    (["--preset", "nope"], "invalid choice"),
])
def test_workspace_bad_input_exits_2_with_one_line(capsys, argv, message):
    code, out, err = run(capsys, "workspace", *argv)
    assert code == 2
    assert out == ""
    assert err.count("\n") == 1 and message in err


def test_reach_out_of_reach(capsys):
    data = run_json(capsys, "reach", "3", "0")
    assert set(data) >= {"target", "reachable", "closest", "distance", "q"}
    assert data["target"] == [3.0, 0.0] and data["reachable"] is False
    assert data["closest"] == pytest.approx([1.7, 0.0]) and data["distance"] == pytest.approx(1.3)
    assert data["q"] == pytest.approx([0.0, 0.0], abs=1e-12)


def test_reach_with_limits(capsys):
    # the base with the mini-project limits: out of reach, closest point by brute force
    data = run_json(capsys, "reach", "0", "0", "--preset", "mini-project")
    arm = Arm(1.0, 0.7, 1.0, 1.0)
    th = np.radians(np.linspace(35, 145, 551))
    t1, t2 = np.meshgrid(th, th, indexing="ij")
    pts = np.stack([np.cos(t1) + 0.7 * np.cos(t2), np.sin(t1) + 0.7 * np.sin(t2)], -1).reshape(-1, 2)
    brute = np.hypot(*pts.T).min()
    assert data["reachable"] is False
    assert brute - 1e-3 <= data["distance"] <= brute + 1e-12
    np.testing.assert_allclose(arm.fk(data["q"]), data["closest"], atol=1e-12)
    # a point inside, given with a negative coordinate and negative ranges
    data = run_json(capsys, "reach", "-0.5", "1.2", "--q1=-180:180", "--q2=-90:170")
    assert data["reachable"] is True and data["distance"] == 0.0
    assert data["closest"] == pytest.approx([-0.5, 1.2])
    np.testing.assert_allclose(arm.fk(data["q"]), [-0.5, 1.2], atol=1e-12)
    assert math.radians(-90) - 1e-9 <= data["q"][1] <= math.radians(170) + 1e-9
    # the same ranges written with a space, as the help shows them
    assert run_json(capsys, "reach", "-0.5", "1.2", "--q1", "-180:180", "--q2", "-90:170") == data


def test_negative_ranges_with_a_space_reach_the_limits(capsys):
    spaced = run_json(capsys, "workspace", "--q1", "-30:30", "--q2", "-.5:90", "--dq1", "5", "--dq2", "5")
    joined = run_json(capsys, "workspace", "--q1=-30:30", "--q2=-.5:90", "--dq1", "5", "--dq2", "5")
    assert spaced == joined
    assert spaced["points"] == 13 * 19          # -30..30 by 5 deg, -0.5..89.5 by 5 deg
    # Only the range options are rewritten: a negative number elsewhere is left to argparse.
    assert cli._attach_negative_ranges(["reach", "-1", "2", "--q1", "-30:30", "--", "--q2", "-1:2"]) == \
        ["reach", "-1", "2", "--q1=-30:30", "--", "--q2", "-1:2"]
    code, out, err = run(capsys, "workspace", "--q1", "-30")
    assert code == 2 and err.count("\n") == 1 and "--q1" in err


def test_reach_human_output_and_errors(capsys):
    code, out, err = run(capsys, "reach", "0.5", "1.2", "--preset", "mini-project")
    assert code == 0 and "reachable" in out and "deg" in out
    code, out, err = run(capsys, "reach", "1", "nan")
    assert code == 2 and err.count("\n") == 1 and "finite" in err
    code, out, err = run(capsys, "reach", "1", "y")
    assert code == 2 and err.count("\n") == 1 and "invalid float value" in err
    code, out, err = run(capsys, "reach", "1", "0", "--q2", "5:1")
    assert code == 2 and err.count("\n") == 1 and "--q2 must have MIN <= MAX" in err


def test_plot_workspace_draws_the_exact_boundary():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from twolink.plotting.workspace import plot_workspace

    arm = Arm(1.0, 0.7, 1.0, 1.0)
    fig = plot_workspace(arm, ws.MINI_PROJECT, dq1=math.radians(5), dq2=math.radians(5), poses=2)
    ax = fig.axes[0]
    loop = ws.boundary(arm, ws.MINI_PROJECT).loops[0]
    drawn = [np.column_stack(line.get_data()) for line in ax.get_lines()]
    assert any(d.shape == loop.shape and np.allclose(d, loop) for d in drawn)
    assert sum(1 for d in drawn if d.shape == (3, 2)) == 2          # two poses: base, elbow, tip
    assert f"{ws.area(arm, ws.MINI_PROJECT):.4f} m" in ax.get_title()
    assert len(ax.collections[0].get_offsets()) == 23 * 23
    plt.close(fig)
    with pytest.raises(ValueError, match="colour must be None or 'manipulability'"):
        plot_workspace(arm, colour="red")
