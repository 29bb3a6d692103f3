"""The project's env on a deploy contract against the plain loops of tests/third_party_loops.py,
transcribed from each policy's upstream deploy script: the same observations, actions and states,
bit for bit, on the nominal body (one world, no reset noise). The 2 s runs are fast; the 20 s runs
(and their distances, within 5% of the third-party README's) are slow."""

from __future__ import annotations

import numpy as np
import pytest
import third_party_loops as tpl
import torch

pytest.importorskip("onnxruntime")

from torchrl_abs.envs import MultiBodyEnv
from torchrl_abs.policies import load_policy
from torchrl_abs.robots.deploy_task import register_contract

#: loop name -> the shipped contract that runs it
CONTRACTS = {
    "unitree_rl_lab_g1": "unitree-rl-lab-g1",
    "unitree_rl_mjlab_g1": "unitree-rl-mjlab-g1",
    "mujoco_playground_g1": "playground-g1",
    "mujoco_playground_go1": "playground-go1",
    "mujoco_playground_t1": "playground-t1",
    "mujoco_playground_berkeley_humanoid": "playground-berkeley-humanoid",
}


@pytest.fixture(scope="module")
def third_party():
    root = tpl.third_party_root()
    if not root.is_dir():
        pytest.skip(f"the third-party policies are absent: {root} does not exist (set {tpl.THIRD_PARTY_ENV})")
    return root


def _folder(root, name):
    missing = tpl.missing_files(name, root)
    if missing:
        pytest.skip(f"{root / tpl.FOLDERS[name]} lacks {', '.join(missing)}")
    return root / tpl.FOLDERS[name]


def run_contract(name: str, folder, seconds: float) -> dict:
    """The env's episode of the contract's policy: observations, actions, states after each step."""
    robot = register_contract(CONTRACTS[name], root=str(folder))
    policy = load_policy(robot.contract.policy)
    env = MultiBodyEnv(robot.name, num_worlds=1, reset_noise_scale=0.0)
    td = env.reset()
    obs, actions, qpos = [], [], []
    steps = round(seconds / (robot.contract.physics_dt * robot.contract.decimation))
    with torch.no_grad():
        for _ in range(steps):
            obs.append(td["observation"][0].numpy().copy())
            action = policy.actions(td["observation"], torch.zeros(1, env.nu))
            td["action"] = action
            actions.append(action[0].numpy().copy())
            td = env.step(td)["next"]
            qpos.append(env.worlds.state["qpos"][0].copy())
            assert not td["terminated"].any()  # truncated at the episode's end
    env.close()
    return {"obs": np.array(obs), "actions": np.array(actions), "qpos": np.array(qpos)}


def _loop(name, folder, seconds):
    if name == "mujoco_playground_t1":  # the contract masks the head's observation, not its simulated qvel
        return tpl.run_mujoco_playground_t1(folder, seconds, qvel_writeback=False)
    return tpl.LOOPS[name](folder, seconds)


def _assert_same(ours, theirs):
    n = len(theirs["obs"])
    assert len(ours["obs"]) == n
    np.testing.assert_array_equal(ours["obs"], theirs["obs"])
    np.testing.assert_array_equal(ours["actions"], theirs["actions"])
    np.testing.assert_array_equal(ours["qpos"], np.asarray(theirs["qpos"]))


@pytest.mark.parametrize("name", list(CONTRACTS))
def test_the_env_runs_each_deploy_as_its_upstream_loop_bit_for_bit(third_party, name):
    folder = _folder(third_party, name)
    _assert_same(run_contract(name, folder, 2.0), _loop(name, folder, 2.0))


@pytest.mark.slow
@pytest.mark.parametrize("name", list(CONTRACTS))
def test_20s_of_each_deploy_match_its_loop_and_the_readme_distance(third_party, name):
    folder = _folder(third_party, name)
    ours, theirs = run_contract(name, folder, 20.0), _loop(name, folder, 20.0)
    _assert_same(ours, theirs)
    distance = ours["qpos"][-1, 0] - theirs["qpos0"][0]
    assert distance == pytest.approx(tpl.README_DISTANCES[name], rel=0.05)
