"""``twolink course export``, the course material as package data, and ``twolink lab --script NAME``.

The release is checked against the repository's own files (byte for byte, and the notebooks cell
for cell against jupytext's reading of the MyST source); one exported notebook is executed from
the release's folder, outside the repository, to show that its relative paths hold there; and a
wheel built from the sources is installed into a fresh virtual environment whose only twolink is
that wheel, where ``course export`` and ``lab --script follow`` must work.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import jupytext
import nbformat
import pytest

from twolink import course
from twolink.cli import main

ROOT = Path(__file__).resolve().parents[1]
TUTORIALS = sorted(p.stem for p in (ROOT / "docs" / "tutorials").glob("*.md") if p.name != "index.md")
TEMPLATES = sorted(p.name for p in (ROOT / "examples" / "exercises").glob("*.py"))
SOLUTIONS = sorted(p.name for p in (ROOT / "examples" / "exercises" / "solutions").glob("*.py"))
CONTROLLERS = sorted(p.name for p in (ROOT / "examples" / "controllers").glob("*.py"))
SCRIPTS = sorted(p.stem for p in (ROOT / "docs" / "scripts").glob("*.toml"))


def _export(capsys, *argv):
    rc = main(["course", "export", *map(str, argv)])
    out, err = capsys.readouterr()
    return rc, out, err


def _names(folder, pattern):
    return sorted(p.name for p in folder.glob(pattern))


def test_the_material_is_the_repositorys():
    # The table finds every tutorial, template, controller, script and solution of the checkout.
    assert len(TUTORIALS) >= 6 and "task0_template.py" in TEMPLATES and len(SOLUTIONS) >= 7
    assert course.material_root() == ROOT
    assert sorted(course.notebooks()) == TUTORIALS
    assert sorted(course.shipped_scripts()) == SCRIPTS == ["follow", "spring", "swingup", "wall", "workspace"]


def test_a_student_release_has_notebooks_templates_scripts_and_no_solutions(tmp_path, capsys):
    dest = tmp_path / "handout"
    rc, out, err = _export(capsys, dest)
    assert rc == 0, err
    assert f"{len(TUTORIALS)} notebooks" in out and "no solutions" in out
    nbdir = dest / "docs" / "tutorials"
    assert _names(nbdir, "*") == [f"{n}.ipynb" for n in TUTORIALS]
    for name in TUTORIALS:
        nb = nbformat.read(nbdir / f"{name}.ipynb", as_version=4)
        nbformat.validate(nb)
        source = jupytext.read(ROOT / "docs" / "tutorials" / f"{name}.md")
        assert [(c.cell_type, c.source) for c in nb.cells] == [(c.cell_type, c.source) for c in source.cells]
        assert all(not c.get("outputs") for c in nb.cells if c.cell_type == "code")
        tags = [t for c in nb.cells for t in c.metadata.get("tags", [])]
        assert "exercise" in tags and "check" in tags            # the checker's cells keep their tags
    assert _names(dest / "examples" / "exercises", "*.py") == TEMPLATES
    assert not (dest / "examples" / "exercises" / "solutions").exists()
    assert _names(dest / "examples" / "controllers", "*.py") == CONTROLLERS
    assert _names(dest / "docs" / "scripts", "*.toml") == [f"{s}.toml" for s in SCRIPTS]
    for rel in ("examples/exercises/task0_template.py", "examples/controllers/pd_gravity.py", "docs/scripts/wall.toml"):
        assert (dest / rel).read_bytes() == (ROOT / rel).read_bytes()
    readme = (dest / "README.md").read_text()
    assert "solutions" not in readme and "docs/tutorials/" in readme
    assert not any(p.name.startswith(".handout-") for p in tmp_path.iterdir())   # no temporary folder left
    # The same source gives the same release, byte for byte.
    assert _export(capsys, tmp_path / "again")[0] == 0
    files = sorted(p.relative_to(dest) for p in dest.rglob("*") if p.is_file())
    assert files == sorted(p.relative_to(tmp_path / "again") for p in (tmp_path / "again").rglob("*") if p.is_file())
    for rel in files:
        assert (dest / rel).read_bytes() == (tmp_path / "again" / rel).read_bytes(), rel


def test_the_teachers_copy_has_the_solutions_and_force_takes_them_out_again(tmp_path, capsys):
    dest = tmp_path / "key"
    rc, out, err = _export(capsys, dest, "--with-solutions")
    assert rc == 0, err
    assert f"{len(SOLUTIONS)} solutions" in out
    sol = dest / "examples" / "exercises" / "solutions"
    assert _names(sol, "*.py") == SOLUTIONS
    for name in SOLUTIONS:
        assert (sol / name).read_bytes() == (ROOT / "examples" / "exercises" / "solutions" / name).read_bytes()

    # A non-empty folder is refused: exit 2, one line, nothing touched.
    (dest / "notes.txt").write_text("mine")
    before = sorted(p.relative_to(dest) for p in dest.rglob("*"))
    rc, out, err = _export(capsys, dest)
    assert rc == 2 and err.count("\n") == 1 and "--force" in err and "Traceback" not in err
    assert sorted(p.relative_to(dest) for p in dest.rglob("*")) == before

    # With --force and no --with-solutions, the solutions of the earlier export go; the teacher's own file stays.
    rc, out, err = _export(capsys, dest, "--force")
    assert rc == 0, err
    assert not sol.exists() and (dest / "notes.txt").read_text() == "mine"
    assert (dest / "docs" / "tutorials" / "task0_maths.ipynb").is_file()


def test_bad_folders_and_a_missing_jupytext_give_one_line(tmp_path, capsys, monkeypatch):
    afile = tmp_path / "a.txt"
    afile.write_text("x")
    rc, out, err = _export(capsys, afile)
    assert rc == 2 and err.count("\n") == 1 and "not a folder" in err
    rc, out, err = _export(capsys, tmp_path / "no" / "such" / "parent")
    assert rc == 2 and err.count("\n") == 1 and "parent" in err and not (tmp_path / "no").exists()
    rc, out, err = _export(capsys, "")
    assert rc == 2 and err.count("\n") == 1
    rc, out, err = _export(capsys, tmp_path / "x", "--bogus")
    assert rc == 2 and err.count("\n") == 1

    monkeypatch.setitem(sys.modules, "jupytext", None)          # `import jupytext` now raises ImportError
    rc, out, err = _export(capsys, tmp_path / "nojupytext")
    assert rc == 2 and err.count("\n") == 1, err
    assert "pip install 'twolink[notebooks]'" in err
    assert not (tmp_path / "nojupytext").exists()


def test_an_exported_notebook_runs_from_the_release_folder(tmp_path, capsys):
    # your_controller reads ../../examples/controllers/pd_gravity.py: in the release, outside the repository,
    # that is the release's own copy. The run is the test suite's (tests/test_tutorials.py), from the release.
    import test_tutorials as tt

    rc, _, err = _export(capsys, tmp_path / "handout")
    assert rc == 0, err
    folder = tmp_path / "handout" / "docs" / "tutorials"
    nb = nbformat.read(folder / "your_controller.ipynb", as_version=4)
    env = dict(os.environ)
    env.pop("MPLBACKEND", None)
    import nbclient

    nbclient.NotebookClient(nb, timeout=tt.CELL_TIMEOUT, kernel_name="python3",
                            resources={"metadata": {"path": str(folder)}}).execute(env=env)
    printed = "".join(o.get("text", "") for c in nb.cells if c.cell_type == "code" for o in c.outputs
                      if o.output_type == "stream")
    assert (tmp_path / "handout" / "examples" / "controllers" / "pd_gravity.py").read_text().strip() in printed
    for got, (want, _) in zip(tt._check_outputs(nb.cells), tt.TUTORIALS_TABLE["your_controller"][1]):
        assert want in got, got


# ------------------------------------------------------------------ twolink lab --script NAME

def test_lab_script_takes_a_shipped_name_or_a_path(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    monkeypatch.chdir(tmp_path)                                  # no docs/scripts here: the name is what finds it
    by_name, by_path = tmp_path / "name.json", tmp_path / "path.json"
    assert main(["lab", "--headless", "--script", "wall", "--until", "0.5", "--report", str(by_name)]) == 0
    assert main(["lab", "--headless", "--script", str(ROOT / "docs" / "scripts" / "wall.toml"), "--until", "0.5",
                 "--report", str(by_path)]) == 0
    assert by_name.read_bytes() == by_path.read_bytes()
    assert json.loads(by_name.read_text())["scene"] == "wall"
    capsys.readouterr()
    for bad in ("folow", "Follow", "follow.tom"):
        assert main(["lab", "--headless", "--script", bad]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and repr(bad) in err and "follow, spring, swingup, wall, workspace" in err, err
    # A path is a path: a missing one is reported by the script reader, as before.
    assert main(["lab", "--headless", "--script", "scripts/follow.toml"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "cannot be read" in err, err
    # docs/lab.md shows the message as the lab prints it.
    assert main(["lab", "--headless", "--script", "wal"]) == 2
    err = capsys.readouterr().err
    assert err.strip() in (ROOT / "docs" / "lab.md").read_text(encoding="utf-8").splitlines()


# ------------------------------------------------------------------ from a wheel, in a fresh environment

def _setuptools_version():
    import setuptools

    return tuple(int(x) for x in setuptools.__version__.split(".")[:2])


def test_a_wheel_carries_the_material_and_works_installed(tmp_path):
    if _setuptools_version() < (77, 0):
        pytest.skip("the build backend (setuptools>=77, in the test extra) is not installed here")
    # Build from a copy of the tracked sources, so that the checkout gets no build/ or egg-info.
    src = tmp_path / "src"
    tracked = subprocess.run(["git", "ls-files", "-z", "pyproject.toml", "setup.py", "MANIFEST.in", "README.md",
                              "src", "docs/tutorials", "docs/scripts", "examples"],
                             cwd=ROOT, capture_output=True, check=True).stdout.decode().split("\0")
    for rel in filter(None, tracked):
        (src / rel).parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(ROOT / rel, src / rel)
    dist = tmp_path / "dist"
    subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "--no-build-isolation", "--no-index",
                    "-w", str(dist), str(src)], check=True, capture_output=True, timeout=300)
    (wheel,) = dist.glob("twolink-*.whl")
    with zipfile.ZipFile(wheel) as zf:
        packaged = {n.removeprefix("twolink/_course/") for n in zf.namelist() if n.startswith("twolink/_course/")}
    assert packaged == {p.as_posix() for p in course.material(root=ROOT)}
    assert {f"docs/tutorials/{n}.md" for n in TUTORIALS} <= packaged

    # A venv whose only twolink is the wheel; its dependencies come from this environment's site-packages,
    # added as a plain path (so the editable install's .pth there is not read).
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True, timeout=120)
    py = venv / "bin" / "python"
    purelib = subprocess.run([py, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                             capture_output=True, text=True, check=True).stdout.strip()
    Path(purelib, "_deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    subprocess.run([sys.executable, "-m", "pip", "--python", str(py), "install", "-q", "--no-deps", "--no-index",
                    str(wheel)], check=True, capture_output=True, timeout=300)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env.update(SDL_VIDEODRIVER="dummy", SDL_AUDIODRIVER="dummy")
    work = tmp_path / "work"
    work.mkdir()
    where = subprocess.run([py, "-c", "import twolink.course as c; print(c.material_root())"], cwd=work, env=env,
                           capture_output=True, text=True, check=True).stdout.strip()
    assert where == str(Path(purelib, "twolink", "_course"))

    twolink = venv / "bin" / "twolink"
    run = subprocess.run([twolink, "course", "export", "handout"], cwd=work, env=env, capture_output=True,
                         text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    assert _names(work / "handout" / "docs" / "tutorials", "*.ipynb") == [f"{n}.ipynb" for n in TUTORIALS]
    assert not (work / "handout" / "examples" / "exercises" / "solutions").exists()
    run = subprocess.run([twolink, "lab", "--headless", "--script", "follow", "--until", "0.2", "--report", "r.json"],
                         cwd=work, env=env, capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    assert json.loads((work / "r.json").read_text())["scene"] == "follow"


# ------------------------------------------------------------------ the site's downloads and set-up commands

def _notebooks_ext():
    sys.path.insert(0, str(ROOT / "docs" / "_ext"))
    try:
        import twolink_notebooks
    finally:
        sys.path.pop(0)
    return twolink_notebooks


def test_the_site_generator_writes_valid_notebooks_and_a_link_on_each_page(tmp_path):
    ext = _notebooks_ext()

    class App:
        srcdir = str(tmp_path)

    paths = ext.generate(App())
    assert sorted(p.stem for p in paths) == TUTORIALS
    for path in paths:
        nb = nbformat.read(path, as_version=4)
        nbformat.validate(nb)
        source = jupytext.read(ROOT / "docs" / "tutorials" / f"{path.stem}.md")
        assert [c.source for c in nb.cells] == [c.source for c in source.cells]
    mtime = paths[0].stat().st_mtime_ns
    ext.generate(App())
    assert paths[0].stat().st_mtime_ns == mtime                 # an unchanged notebook is not rewritten

    # The download line goes under the title of a tutorial's page, and nowhere else.
    text = (ROOT / "docs" / "tutorials" / "task3_spring.md").read_text(encoding="utf-8")
    source = [text]
    ext.add_link(App(), "tutorials/task3_spring", source)
    lines = source[0].split("\n")
    title = next(i for i, line in enumerate(lines) if line.startswith("# "))
    assert lines[title + 2] == ext.line("task3_spring") and "../_notebooks/task3_spring.ipynb" in lines[title + 2]
    assert jupytext.reads(source[0], fmt="md:myst").cells[0].source.count("{download}") == 1
    other = [text]
    ext.add_link(App(), "tour", other)
    assert other == [text]
    index = (ROOT / "docs" / "tutorials" / "index.md").read_text(encoding="utf-8")
    for name in TUTORIALS:
        assert f"<../_notebooks/{name}.ipynb>" in index, name


def test_the_tutorials_set_up_commands_exist(tmp_path, capsys, monkeypatch):
    index = (ROOT / "docs" / "tutorials" / "index.md").read_text(encoding="utf-8")
    assert "pip install 'twolink[notebooks]'" in index and "make notebooks" in index
    try:
        import tomllib
    except ImportError:   # Python 3.10
        import tomli as tomllib

    extras = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["optional-dependencies"]
    assert {"jupyterlab", "jupytext"} <= {re.split(r"[<>=\[ ]", r)[0] for r in extras["notebooks"]}
    assert re.search(r"^notebooks: .*\n\t.*jupyter lab --notebook-dir=docs/tutorials$",
                     (ROOT / "Makefile").read_text(), re.M)
    monkeypatch.chdir(tmp_path)
    cmds = [line[2:] for line in index.splitlines() if line.startswith("$ twolink ")]
    assert cmds
    for command in cmds:
        assert main(command.split()[1:]) == 0, capsys.readouterr().err
    assert (tmp_path / "my-course" / "docs" / "tutorials" / "your_controller.ipynb").is_file()
