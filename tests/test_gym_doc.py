"""docs/gym.md's examples run as written.

Every ``>>>`` example of the page is executed with doctest, so the numbers it
quotes (returns, distances, forces, energy drift) are checked on each run.
"""

import doctest
import pathlib
import re

import pytest

pytest.importorskip("gymnasium")

PAGE = pathlib.Path(__file__).resolve().parents[1] / "docs" / "gym.md"


def test_gym_page_examples():
    # A closing code fence would otherwise be read as part of the expected output.
    text = re.sub(r"^```.*$", "", PAGE.read_text(encoding="utf-8"), flags=re.M)
    test = doctest.DocTestParser().get_doctest(text, {}, "gym.md", str(PAGE), 0)
    assert len(test.examples) > 20, "docs/gym.md lost its examples"
    runner = doctest.DocTestRunner(optionflags=doctest.NORMALIZE_WHITESPACE | doctest.ELLIPSIS)
    runner.run(test)
    result = runner.summarize(verbose=False)
    assert result.failed == 0, f"{result.failed} of {result.attempted} examples of docs/gym.md failed"


def _summary_table() -> dict:
    """The page's opening table as {row name: {env id: cell}}."""
    lines = PAGE.read_text(encoding="utf-8").splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith("| | `twolink/"))
    ids = [c.strip().strip("`") for c in lines[start].strip("|").split("|")][1:]
    rows = {}
    for line in lines[start + 2:]:
        if not line.startswith("|"):
            break
        cells = [c.strip() for c in line.strip("|").split("|")]
        rows[cells[0]] = dict(zip(ids, cells[1:]))
    return rows


def test_the_summary_table_says_what_the_environments_are():
    import gymnasium as gym

    import twolink.envs  # noqa: F401  (registers the ids)

    rows = _summary_table()
    assert set(rows) >= {"action space", "observation space", "episode", "vector env", "import"}
    for env_id in ("twolink/Reach-v0", "twolink/Push-v0"):
        env = gym.make(env_id)
        base = env.unwrapped
        assert rows["action space"][env_id].startswith(f"`{env.action_space!r}`")
        shape = re.search(r"\((\d+),\), float64\)", rows["observation space"][env_id])
        assert shape and env.observation_space.shape == (int(shape.group(1)),)
        steps, dt = re.match(r"(\d+) steps of ([\d.]+) s", rows["episode"][env_id]).groups()
        assert base.task.episode_steps == int(steps) and base.task.dt == float(dt)
        obs, _ = env.reset(seed=0)
        for _ in range(int(steps)):
            obs, _, terminated, truncated, _ = env.step(env.action_space.sample())
            assert not terminated
        assert truncated   # "truncated, never terminated", after exactly that many steps
        vec = gym.make_vec(env_id, num_envs=3)
        assert vec.observation_space.shape == (3,) + env.observation_space.shape
        env.close()
        vec.close()
