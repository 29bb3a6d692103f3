"""Batched multi-body env and MorphologyTransform, checked against Gymnasium's own envs.

Tolerance of the oracle tests: the physics is bit-identical (the same ``mj_step`` /
``mj_rnePostConstraint`` calls on models that are equal field by field, see
test_morphology), so observations match exactly; rewards are sums of the same terms in
another order, so they match to a few ulps (atol 1e-9 leaves room for that, nothing more).
"""

from __future__ import annotations

import numpy as np
import pytest
import torch
from tensordict import TensorDict
from torchrl.envs import (
    DMControlEnv,
    GymEnv,
    ParallelEnv,
    RewardSum,
    SerialEnv,
    StepCounter,
    TransformedEnv,
    VecNormV2,
    check_env_specs,
    step_mdp,
)

from torchrl_abs.envs import DELTA_KEY, MorphologyTransform, MultiBodyEnv
from torchrl_abs.morphology import BodyShapeSpace

gymnasium = pytest.importorskip("gymnasium")

GYM = [
    ("walker2d", "Walker2d-v5"),
    ("ant", "Ant-v5"),
    ("humanoid", "Humanoid-v5"),
    ("hopper", "Hopper-v5"),
    ("halfcheetah", "HalfCheetah-v5"),
]
ATOL = 1e-9


def _gym_twins(env: MultiBodyEnv, gym_id: str, deltas: np.ndarray, tmp_path, **kwargs):
    """One Gymnasium env per world, built from the exported MJCF and set to the world's state."""
    twins = []
    for i, d in enumerate(deltas):
        path = env.space.write_xml(d, tmp_path / f"{gym_id}_{i}.xml")
        g = gymnasium.make(gym_id, xml_file=str(path), **kwargs)
        g.reset(seed=0)
        g.unwrapped.set_state(env.worlds.get_data(i).qpos.copy(), env.worlds.get_data(i).qvel.copy())
        twins.append(g)
    return twins


@pytest.mark.parametrize(("robot", "gym_id"), GYM)
def test_matches_gymnasium_for_300_steps(robot, gym_id, tmp_path):
    env = MultiBodyEnv(robot, num_worlds=3, eps=0.1, seed=0, dtype=torch.float64)
    deltas = env.space.sample(3, 1)
    deltas[0] = 0.0  # world 0 is the clean body
    td = env.reset(env.reset_with_delta(torch.as_tensor(deltas)))
    twins = _gym_twins(env, gym_id, deltas, tmp_path)
    for i, g in enumerate(twins):  # the reset observation too
        np.testing.assert_allclose(td["observation"][i].numpy(), g.unwrapped._get_obs(), atol=0, rtol=0)
    rng = np.random.default_rng(0)
    high = env.action_spec.high.numpy()
    terminated_seen = 0
    for t in range(300):
        action = rng.uniform(-1, 1, size=(3, env.nu)) * high[0]
        td["action"] = torch.as_tensor(action)
        td = env.step(td)
        for i, g in enumerate(twins):
            obs, reward, terminated, truncated, info = g.step(action[i])
            np.testing.assert_allclose(td["next", "observation"][i].numpy(), obs, atol=0, rtol=0, err_msg=f"t={t}")
            np.testing.assert_allclose(td["next", "reward"][i, 0].item(), reward, atol=ATOL, rtol=0)
            assert bool(td["next", "terminated"][i]) == terminated, f"world {i} step {t}"
            assert bool(td["next", "truncated"][i]) == truncated
            np.testing.assert_allclose(td["next", "info", "x_velocity"][i].item(), info["x_velocity"], atol=ATOL)
            np.testing.assert_allclose(td["next", "info", "reward_ctrl"][i].item(), info["reward_ctrl"], atol=ATOL)
            terminated_seen += terminated
        td = step_mdp(td)
    for g in twins:
        g.close()
    env.close()


@pytest.mark.parametrize(("robot", "gym_id"), [GYM[0], GYM[1]])
def test_truncation_matches_gymnasium_time_limit(robot, gym_id, tmp_path):
    env = MultiBodyEnv(robot, num_worlds=1, seed=0, max_episode_steps=25, dtype=torch.float64)
    td = env.reset()
    (twin,) = _gym_twins(env, gym_id, np.zeros((1, env.space.dim)), tmp_path, max_episode_steps=25)
    for _ in range(25):
        td["action"] = torch.zeros(1, env.nu, dtype=torch.float64)
        td = env.step(td)
        _, _, terminated, truncated, _ = twin.step(np.zeros(env.nu))
        assert bool(td["next", "truncated"][0]) == truncated
        assert bool(td["next", "done"][0]) == (truncated or terminated)
        td = step_mdp(td)
    assert truncated


def _rollout(env: MultiBodyEnv, deltas: np.ndarray | None, steps: int, seed: int = 0) -> np.ndarray:
    env.set_seed(seed)
    td = env.reset(None if deltas is None else env.reset_with_delta(torch.as_tensor(deltas)))
    rng = np.random.default_rng(seed)
    obs = []
    for _ in range(steps):
        td["action"] = torch.as_tensor(rng.uniform(-0.4, 0.4, size=(env.batch_size[0], env.nu)))
        td = step_mdp(env.step(td))
        obs.append(td["observation"].numpy().copy())
    return np.stack(obs, axis=1)


def test_worlds_are_independent_of_their_neighbours():
    """World i's trajectory does not depend on how many or which bodies share the batch."""
    deltas = BodyShapeSpace("walker2d", "length", 0.1).sample(4, 3)
    env4 = MultiBodyEnv("walker2d", num_worlds=4, eps=0.1, dtype=torch.float64, num_threads=2)
    env4.reset(env4.reset_with_delta(torch.as_tensor(deltas)))
    start_q = np.stack([env4.worlds.get_data(i).qpos.copy() for i in range(4)])
    start_v = np.stack([env4.worlds.get_data(i).qvel.copy() for i in range(4)])
    actions = np.random.default_rng(0).uniform(-1, 1, size=(80, 4, env4.nu))
    td = TensorDict({}, batch_size=[4])
    traj4 = []
    for a in actions:
        td["action"] = torch.as_tensor(a)
        traj4.append(env4.step(td)["next", "observation"].numpy().copy())
    traj4 = np.stack(traj4, axis=1)
    for i in range(4):
        env1 = MultiBodyEnv("walker2d", num_worlds=1, eps=0.1, dtype=torch.float64, num_threads=1)
        env1.reset(env1.reset_with_delta(torch.as_tensor(deltas[i : i + 1])))
        env1.worlds.reset(np.array([0]), start_q[i : i + 1], start_v[i : i + 1])
        td1 = TensorDict({}, batch_size=[1])
        traj1 = []
        for a in actions:
            td1["action"] = torch.as_tensor(a[i : i + 1])
            traj1.append(env1.step(td1)["next", "observation"].numpy()[0].copy())
        np.testing.assert_array_equal(np.stack(traj1), traj4[i])


@pytest.mark.parametrize(("robot", "attack"), [("walker2d", "length"), ("walker2d", "thickness"), ("ant", "length")])
def test_every_part_changes_the_physics(robot, attack):
    space = BodyShapeSpace(robot, attack, 0.1)
    D = space.dim
    env = MultiBodyEnv(robot, num_worlds=D + 1, attack=attack, eps=0.1, dtype=torch.float64)
    deltas = np.zeros((D + 1, D))
    deltas[1:] = 0.1 * np.eye(D)  # world 0 clean, world i+1 has part i 10% larger
    env.reset(env.reset_with_delta(torch.as_tensor(deltas)))
    # the same reset noise everywhere, on each body's own initial pose (root shift included)
    noise_q = env.worlds.get_data(0).qpos - env._init_qpos[0]
    start_v = env.worlds.get_data(0).qvel.copy()
    env.worlds.reset(np.arange(D + 1), env._init_qpos + noise_q, np.tile(start_v, (D + 1, 1)))
    td = TensorDict({}, batch_size=[D + 1])
    obs = []
    for a in np.random.default_rng(0).uniform(-0.3, 0.3, size=(40, env.nu)):
        td["action"] = torch.as_tensor(np.tile(a, (D + 1, 1)))
        obs.append(env.step(td)["next", "observation"].numpy().copy())
    obs = np.stack(obs, axis=1)
    for i in range(1, D + 1):
        assert np.abs(obs[i] - obs[0]).max() > 1e-6, f"part {space.names[i - 1]} did not change the physics"


def test_same_delta_and_seed_reproduce_the_rollout():
    env = MultiBodyEnv("walker2d", num_worlds=3, eps=0.1, dtype=torch.float64)
    deltas = env.space.sample(3, 0)
    a = _rollout(env, deltas, 50, seed=11)
    _rollout(env, env.space.sample(3, 1), 20, seed=3)  # something else in between
    b = _rollout(env, deltas, 50, seed=11)
    np.testing.assert_array_equal(a, b)
    c = _rollout(env, deltas, 50, seed=12)
    assert not np.array_equal(a, c)


def test_delta_holds_until_a_reset_brings_another():
    env = MultiBodyEnv("walker2d", num_worlds=2, eps=0.1)
    d = np.array([[0.1] * 7, [-0.1] * 7])
    td = env.reset(env.reset_with_delta(torch.as_tensor(d)))
    np.testing.assert_array_equal(td[DELTA_KEY].numpy(), d)
    model0 = env.worlds.models[0]
    env.reset()  # no delta: bodies kept
    assert env.worlds.models[0] is model0
    np.testing.assert_array_equal(env.delta, d)
    # a partial reset with a delta changes only the world being reset
    reset = env.reset_with_delta(torch.zeros(2, 7))
    reset["_reset"] = torch.tensor([[False], [True]])
    td = env.reset(reset)
    np.testing.assert_array_equal(env.delta, [[0.1] * 7, [0.0] * 7])
    np.testing.assert_array_equal(td[DELTA_KEY][1].numpy(), env.delta[1])


def test_partial_reset_keeps_the_other_worlds_running():
    env = MultiBodyEnv("walker2d", num_worlds=2, seed=0, dtype=torch.float64)
    td = env.reset()
    for _ in range(5):
        td["action"] = torch.zeros(2, env.nu, dtype=torch.float64)
        td = step_mdp(env.step(td))
    q_running = env.worlds.get_data(1).qpos.copy()
    td["_reset"] = torch.tensor([[True], [False]])
    out = env.reset(td)
    np.testing.assert_array_equal(env.worlds.get_data(1).qpos, q_running)
    np.testing.assert_allclose(out["observation"][0, 0].item(), 1.25, atol=6e-3)  # world 0 back at rest


@pytest.mark.parametrize("robot", ["walker2d", "ant", "humanoid"])
def test_specs(robot):
    env = MultiBodyEnv(robot, num_worlds=3, eps=0.05, seed=0)
    check_env_specs(env)
    stacked = TransformedEnv(env, VecNormV2(in_keys=["observation"], decay=0.99))
    stacked.append_transform(RewardSum())
    stacked.append_transform(StepCounter())
    check_env_specs(stacked)


def test_collector_with_partial_resets():
    from torchrl.collectors import Collector

    env = TransformedEnv(MultiBodyEnv("walker2d", num_worlds=8, seed=0, max_episode_steps=30), StepCounter())
    collector = Collector(env, policy=None, frames_per_batch=8 * 40, total_frames=8 * 80)
    batches = list(collector)
    collector.shutdown()
    assert len(batches) == 2
    data = batches[-1]
    assert data.batch_size == torch.Size([8, 40])
    assert data["next", "done"].any()  # truncation at 30 steps at least
    assert int(data["next", "step_count"].max()) <= 30


@pytest.mark.parametrize(("robot", "backend"), [("walker2d", "batch"), ("walker2d", "threads"), ("ant", "auto")])
def test_unstable_world_ends_as_a_fall(robot, backend):
    env = MultiBodyEnv(robot, num_worlds=2, seed=0, backend=backend)
    td = env.reset()
    q = env.worlds.get_data(1).qpos.copy()
    env.worlds.reset(np.array([1]), q[None], np.full((1, env.nv), 1e12))  # blow one world up
    td["action"] = torch.zeros(2, env.nu)
    out = env.step(td)
    assert bool(out["next", "info", "unstable"][1]) and bool(out["next", "terminated"][1])
    assert not bool(out["next", "terminated"][0])
    assert torch.isfinite(out["next", "observation"]).all()


def test_bad_arguments():
    with pytest.raises(ValueError, match="robot must be one of"):
        MultiBodyEnv("quadcopter")
    with pytest.raises(ValueError, match="num_worlds must be an int >= 1"):
        MultiBodyEnv("walker2d", num_worlds=0)
    env = MultiBodyEnv("walker2d", num_worlds=2, eps=0.05)
    with pytest.raises(ValueError, match=r"\|delta\| <= eps = 0.05"):
        env.reset(env.reset_with_delta(torch.full((2, 7), 0.2)))


# ---------------------------------------------------------------------- MorphologyTransform
def test_transform_on_gymenv_rebuilds_only_on_new_delta():
    env = TransformedEnv(GymEnv("Walker2d-v5"), MorphologyTransform("walker2d", attack="length", eps=0.05))
    check_env_specs(env)
    t = env.transform
    delta = torch.tensor([0.05, -0.05, 0.05, 0.0, 0.02, -0.03, 0.01], dtype=torch.float64)
    td = env.reset(TensorDict({DELTA_KEY: delta}))
    model = env.base_env._env.unwrapped.model
    expected = t.space.apply(delta.numpy())
    for field in ("geom_size", "geom_pos", "body_pos", "body_mass", "body_inertia", "qpos0"):
        np.testing.assert_array_equal(getattr(model, field), getattr(expected, field), err_msg=field)
    assert t.rebuilds == 1
    np.testing.assert_allclose(td["observation"][0].item(), expected.qpos0[1], atol=6e-3)  # rootz
    env.reset(TensorDict({DELTA_KEY: delta}))
    env.reset()
    assert t.rebuilds == 1
    np.testing.assert_array_equal(env.reset()[DELTA_KEY].numpy(), delta.numpy())
    env.reset(TensorDict({DELTA_KEY: torch.zeros(7)}))
    np.testing.assert_array_equal(model.geom_size, t.space.body.model.geom_size)
    r = env.rollout(20)
    assert r[DELTA_KEY].shape == (r.batch_size[0], 7)


def test_transform_on_gymenv_matches_batched_env():
    delta = BodyShapeSpace("humanoid", "both", 0.05).sample(1, 2)[0]
    gym_env = TransformedEnv(GymEnv("Humanoid-v5"), MorphologyTransform("humanoid", attack="both", eps=0.05))
    gym_env.reset(TensorDict({DELTA_KEY: torch.as_tensor(delta)}))
    batched = MultiBodyEnv("humanoid", num_worlds=1, attack="both", eps=0.05, dtype=torch.float64)
    batched.reset(batched.reset_with_delta(torch.as_tensor(delta[None])))
    u = gym_env.base_env._env.unwrapped
    u.set_state(batched.worlds.get_data(0).qpos.copy(), batched.worlds.get_data(0).qvel.copy())
    rng = np.random.default_rng(0)
    td = TensorDict({}, batch_size=[1])
    for _ in range(50):
        a = rng.uniform(-0.4, 0.4, size=batched.nu)
        td["action"] = torch.as_tensor(a[None])
        ours = batched.step(td)["next", "observation"][0].numpy()
        theirs = gym_env.step(TensorDict({"action": torch.as_tensor(a)}))["next", "observation"].numpy()
        np.testing.assert_array_equal(ours, theirs)


def _make_worker(robot_gym_id=("walker2d", "Walker2d-v5")):
    robot, gym_id = robot_gym_id
    return TransformedEnv(GymEnv(gym_id), MorphologyTransform(robot, attack="length", eps=0.1))


@pytest.mark.parametrize("kind", [SerialEnv, pytest.param(ParallelEnv, marks=pytest.mark.slow)])
def test_transform_one_body_per_worker(kind):
    env = kind(2, _make_worker, mp_start_method="spawn") if kind is ParallelEnv else kind(2, _make_worker)
    try:
        delta = torch.stack([torch.full((7,), 0.1), torch.full((7,), -0.1)]).double()
        td = env.reset(TensorDict({DELTA_KEY: delta}, batch_size=[2]))
        np.testing.assert_array_equal(td[DELTA_KEY].numpy(), delta.numpy())
        space = BodyShapeSpace("walker2d", "length", 0.1)
        heights = [space.apply(d.numpy()).qpos0[1] for d in delta]
        np.testing.assert_allclose(td["observation"][:, 0].numpy(), heights, atol=6e-3)  # rootz per body
        assert heights[0] - heights[1] > 0.2
        r = env.rollout(5, break_when_any_done=False)
        assert r["next", "observation"].shape[:2] == (2, 5)
    finally:
        env.close()


def test_transform_on_dm_control_walker():
    env = TransformedEnv(DMControlEnv("walker", "walk"), MorphologyTransform("dmc-walker", attack="thickness", eps=0.1))
    check_env_specs(env)
    delta = torch.linspace(-0.1, 0.1, 7, dtype=torch.float64)
    env.reset(TensorDict({DELTA_KEY: delta}))
    model = env.base_env._env.physics.model.ptr
    expected = env.transform.space.apply(delta.numpy())
    np.testing.assert_array_equal(model.geom_size, expected.geom_size)
    np.testing.assert_array_equal(model.body_mass, expected.body_mass)
    assert env.rollout(10)["next", "reward"].shape == (10, 1)


def test_transform_rejects_bad_delta_and_env():
    env = TransformedEnv(GymEnv("Walker2d-v5"), MorphologyTransform("walker2d", eps=0.05))
    with pytest.raises(ValueError, match="delta must satisfy"):
        env.reset(TensorDict({DELTA_KEY: torch.full((7,), 0.5)}))
    with pytest.raises(ValueError, match="delta must have shape"):
        env.reset(TensorDict({DELTA_KEY: torch.zeros(3)}))
    other = TransformedEnv(MultiBodyEnv("walker2d"), MorphologyTransform("walker2d", eps=0.05))
    with pytest.raises(ValueError, match="needs a GymEnv of a Gymnasium MuJoCo env or a DMControlEnv"):
        other.reset(TensorDict({DELTA_KEY: torch.full((1, 7), 0.01)}, batch_size=[1]))


def test_dmc_walker_matches_dm_control(tmp_path):
    from dm_control.rl import control
    from dm_control.suite import walker

    env = MultiBodyEnv("dmc-walker", num_worlds=2, eps=0.1, seed=0, dtype=torch.float64)
    deltas = np.stack([np.zeros(7), env.space.sample(1, 4)[0]])
    td = env.reset(env.reset_with_delta(torch.as_tensor(deltas)))
    twins = []
    for i, d in enumerate(deltas):
        physics = walker.Physics.from_xml_string(env.space.to_xml(d))
        twin = control.Environment(
            physics, walker.PlanarWalker(move_speed=walker._WALK_SPEED), time_limit=25, control_timestep=0.025
        )
        twin.reset()
        with physics.reset_context():
            physics.data.qpos[:] = env.worlds.get_data(i).qpos
            physics.data.qvel[:] = env.worlds.get_data(i).qvel
        twins.append(twin)
    rng = np.random.default_rng(0)
    for t in range(200):
        action = rng.uniform(-1, 1, size=(2, env.nu))
        td["action"] = torch.as_tensor(action)
        td = env.step(td)
        for i, twin in enumerate(twins):
            ts = twin.step(action[i])
            obs = np.concatenate(
                [ts.observation["orientations"], [ts.observation["height"]], ts.observation["velocity"]]
            )
            np.testing.assert_allclose(td["next", "observation"][i].numpy(), obs, atol=0, rtol=0, err_msg=f"t={t}")
            np.testing.assert_allclose(td["next", "reward"][i, 0].item(), ts.reward, atol=ATOL, rtol=0)
        td = step_mdp(td)
    assert not td["done"].any()


def test_episode_seed_gives_the_same_start_on_every_body_and_every_world():
    env = MultiBodyEnv("walker2d", num_worlds=3, eps=0.1, seed=0)
    reset = env.reset_with_delta(torch.zeros(3, 7))
    reset["episode_seed"] = torch.tensor([7, 7, 8])
    env.reset(reset)
    q = np.stack([env.worlds.get_data(i).qpos.copy() for i in range(3)])
    np.testing.assert_array_equal(q[0], q[1])
    assert not np.array_equal(q[0], q[2])
    env2 = MultiBodyEnv("walker2d", num_worlds=1, seed=123)
    r2 = env2.reset_with_delta(torch.zeros(1, 7))
    r2["episode_seed"] = torch.tensor([8])
    env2.reset(r2)
    np.testing.assert_array_equal(env2.worlds.get_data(0).qpos, q[2])


def test_freeze_done_stops_simulating_finished_worlds():
    env = MultiBodyEnv("walker2d", num_worlds=2, seed=0, freeze_done=True, max_episode_steps=5)
    td = env.reset()
    td["_reset"] = torch.tensor([[False], [True]])
    for _ in range(5):
        td["action"] = torch.zeros(2, env.nu)
        td = step_mdp(env.step(td))
    assert td["done"].all()
    frozen_q = env.worlds.get_data(0).qpos.copy()
    td["action"] = torch.ones(2, env.nu)
    out = env.step(td)
    np.testing.assert_array_equal(env.worlds.get_data(0).qpos, frozen_q)
    assert out["next", "done"].all() and (out["next", "reward"] == 0).all()
    torch.testing.assert_close(out["next", "observation"], td["observation"])
    td = env.reset(TensorDict({"_reset": torch.tensor([[True], [False]])}, batch_size=[2]))
    td["action"] = torch.ones(2, env.nu)
    out = env.step(td)
    assert not out["next", "done"][0] and out["next", "done"][1]


def test_compiled_bodies_are_cached_and_bounded(monkeypatch):
    import torchrl_abs.envs.batched as batched

    monkeypatch.setattr(batched, "_BODY_CACHE_SIZE", 3)
    env = MultiBodyEnv("walker2d", num_worlds=2, eps=0.1)
    deltas = env.space.sample(5, 0)
    first = env._body(deltas[0])[0]
    assert env._body(deltas[0])[0] is first  # the same delta: the same compiled model
    for d in deltas[1:]:
        env._body(d)
    assert len(env._bodies) == 3
    assert env._body(deltas[0])[0] is not first  # evicted, compiled again


def test_compiled_bodies_are_bounded_in_bytes(monkeypatch):
    """A mesh robot's model is tens of MB (the H1's 57 MB): the cache is bounded in bytes too."""
    import torchrl_abs.envs.batched as batched

    env = MultiBodyEnv("walker2d", num_worlds=2, eps=0.1)
    size = int(env._body(np.zeros(env.space.dim))[0].nbuffer)
    monkeypatch.setattr(batched, "BODY_CACHE_BYTES", int(2.5 * size))
    for d in env.space.sample(5, 0):
        env._body(d)
    assert len(env._bodies) == 2
