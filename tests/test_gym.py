"""The Gymnasium environment: check_env, determinism, scripted and random episodes, rendering,
and the README's example run as it stands."""

import re
from pathlib import Path

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

from gymnasium.utils.env_checker import check_env  # noqa: E402

import ddm_mujoco.gym_env  # noqa: E402, F401 - registers the ids

README = Path(__file__).resolve().parents[1] / "README.md"


@pytest.mark.parametrize("env_id", ["ddm_mujoco/Empty-v0", "ddm_mujoco/DynabarnEasy-v0"])
def test_check_env_passes(env_id):
    env = gym.make(env_id)
    check_env(env.unwrapped, skip_render_check=True)
    env.close()


def test_reset_with_a_seed_is_deterministic_step_for_step():
    env = gym.make("ddm_mujoco/DynabarnEasy-v0")
    runs = []
    for _ in range(2):
        obs, _ = env.reset(seed=5)
        seq = [obs]
        for k in range(12):
            seq.append(env.step([0.8, 0.5 * np.sin(k)])[0])
        runs.append(np.array(seq))
    assert np.array_equal(runs[0], runs[1])
    other, _ = env.reset(seed=6)
    assert not np.array_equal(other, runs[0][0])  # another seed draws another case
    env.close()


def test_a_scripted_episode_arrives_and_a_random_one_ends():
    env = gym.make("ddm_mujoco/Empty-v0")
    obs, _ = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    assert obs[-4:-2] == pytest.approx([20.0, 0.0], abs=0.01)  # the destination, straight ahead
    total, steps = 0.0, 0
    while True:
        obs, reward, terminated, truncated, info = env.step([1.0, 0.0])
        total, steps = total + reward, steps + 1
        if terminated or truncated:
            break
    assert terminated and not truncated and info["outcome"] == "success"
    assert total == pytest.approx(19.5 + 10.0 - 0.01 * steps, abs=0.6)  # progress + bonus - time
    env.action_space.seed(0)
    env.reset(seed=1)
    for _ in range(400):
        *_, terminated, truncated, info = env.step(env.action_space.sample())
        if terminated or truncated:
            break
    assert terminated or truncated
    env.close()


def test_rgb_array_frames_follow_the_robot():
    env = gym.make("ddm_mujoco/Empty-v0", render_mode="rgb_array")
    env.reset(seed=0)
    a = env.render()
    for _ in range(8):
        env.step([1.0, 0.0])
    b = env.render()
    assert a.shape == (480, 640, 3) and a.dtype == np.uint8 and a.std() > 1.0
    assert not np.array_equal(a, b)
    env.close()


def test_the_readme_example_runs(capsys):
    text = README.read_text()
    block = re.search(r"### Gymnasium.*?```python\n(.*?)```", text, re.S).group(1)
    exec(compile(block, "README.md", "exec"), {})
    out = capsys.readouterr().out.split()
    # as printed there
    assert out[0] == "success" and float(out[1]) == pytest.approx(28.53, abs=0.005)
