"""The lab pictures in docs/img/ are what their documented commands render (issue 13, item 10).

docs/lab.md lists, for each ``docs/img/lab-*.png``, the command that made it from a script in docs/scripts/.
Each command runs here (with the screenshot going to a temporary folder) and its picture is compared with the
committed one, pixel by pixel. Rendering is deterministic up to antialiasing, so the tolerance is small: at most
0.05 % of the pixels (about 500 of 1280 x 780) may differ by more than 32 levels in a channel. The old
lab-follow.png and lab-spring.png, drawn before the parameter panel gained its path and tf rows, differ on
1.2 % and 0.26 % of their pixels and fail.

When a change to the lab is meant to change the pictures, rerun the commands in docs/lab.md and look at them.
"""

import re
import shlex
from pathlib import Path

import numpy as np
import pytest

from twolink.cli import main

ROOT = Path(__file__).resolve().parents[1]
COMMANDS = re.findall(r"^(twolink lab --headless --script \S+ .*--screenshot (docs/img/lab-\S+\.png))$",
                      (ROOT / "docs" / "lab.md").read_text(), flags=re.M)
MAX_FRACTION = 5e-4
LEVELS = 32


def test_every_lab_picture_has_its_command():
    pictures = {p.name for p in (ROOT / "docs" / "img").glob("lab-*.png")}
    assert pictures == {Path(path).name for _, path in COMMANDS} == {
        "lab-follow.png", "lab-wall.png", "lab-spring.png", "lab-workspace.png", "lab-swingup.png"}


def differing_fraction(a: np.ndarray, b: np.ndarray) -> float:
    assert a.shape == b.shape, (a.shape, b.shape)
    return float(np.mean(np.abs(a.astype(int) - b.astype(int)).max(axis=-1) > LEVELS))


def load(path) -> np.ndarray:
    from PIL import Image

    with Image.open(path) as im:
        return np.asarray(im.convert("RGB"))


def test_the_comparison_tells_pictures_apart(tmp_path):
    # The measure itself: the same picture is 0; a wrong row of text in the panel (here: another picture's
    # panel pasted in) is well above the tolerance.
    a = load(ROOT / "docs" / "img" / "lab-follow.png")
    b = a.copy()
    b[80:330, 975:] = load(ROOT / "docs" / "img" / "lab-wall.png")[80:330, 975:]
    assert differing_fraction(a, a) == 0.0
    assert differing_fraction(a, b) > 10 * MAX_FRACTION


@pytest.mark.parametrize("command, picture", COMMANDS, ids=[Path(p).stem for _, p in COMMANDS])
def test_a_documented_picture_matches_what_its_script_renders(tmp_path, monkeypatch, capsys, command, picture):
    argv = shlex.split(command)[1:]
    shot = tmp_path / Path(picture).name
    argv[argv.index("--screenshot") + 1] = str(shot)
    monkeypatch.chdir(ROOT)                  # the script paths in docs/lab.md are relative to the repository
    assert main(argv) == 0, capsys.readouterr().err
    fraction = differing_fraction(load(ROOT / picture), load(shot))
    assert fraction <= MAX_FRACTION, (
        f"{picture} differs from what `{command}` renders on {100 * fraction:.3f} % of its pixels "
        f"(tolerance {100 * MAX_FRACTION:.2f} %); rerun the command and look at the picture")
