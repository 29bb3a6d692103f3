"""RL Zoo agents: SB3 1.x files on ``gym`` spaces read safely, their wrappers from ``config.yml``, the
v3 robots against Gymnasium's v4 envs, and a refused unsafe policy file in one line.

The zoo-format agent is built here (the format, not a real agent): a zip whose ``data`` describes
its spaces as ``gym.spaces.box.Box`` (their ``:serialized:`` blobs are pickles that need ``gym``,
written with a stand-in ``gym`` module that exists only while writing), SB3's ``policy.pth``,
``_stable_baselines3_version`` 1.x, and beside it the zoo's ``<env>/`` folder with ``config.yml``
(``TimeFeatureWrapper``, ``normalize``), ``args.yml`` and a ``vecnormalize.pkl`` that names gym's
Box too.
"""

from __future__ import annotations

import base64
import importlib.abc
import io
import json
import pickle
import sys
import types
import zipfile

import mujoco
import numpy as np
import pytest
import torch
from test_envs import ATOL
from torchrl.envs import step_mdp

from torchrl_abs.envs import MultiBodyEnv
from torchrl_abs.evaluation import Evaluator
from torchrl_abs.policies import load_policy

gymnasium = pytest.importorskip("gymnasium")
pytestmark = pytest.mark.filterwarnings("ignore:.*is out of date.*:DeprecationWarning")  # Gymnasium's v4 envs
sb3 = pytest.importorskip("stable_baselines3", reason="Stable-Baselines3 is an optional extra ([sb3])")

OBS_DIM, ACT_DIM, ARCH = 17, 6, [32, 32]

CONFIG_YML = """!!python/object/apply:collections.OrderedDict
- - - env_wrapper
    - {wrapper}
  - - n_timesteps
    - 1000000.0
  - - normalize
    - true
  - - policy
    - MlpPolicy
  - - policy_kwargs
    - dict(log_std_init=-2, ortho_init=False, activation_fn=nn.ReLU, net_arch=[dict(pi=[32,
      32], vf=[32, 32])])
"""
ARGS_YML = """!!python/object/apply:collections.OrderedDict
- - - algo
    - ppo
  - - env
    - Walker2d-v3
  - - seed
    - 594371
"""


class _NoGym(importlib.abc.MetaPathFinder):
    """Makes ``import gym`` fail, and records every attempt."""

    def __init__(self):
        self.attempts = []

    def find_spec(self, name, path=None, target=None):
        if name == "gym" or name.startswith("gym."):
            self.attempts.append(name)
            raise ImportError(f"{name} is not installed (blocked by the test)")
        return None


@pytest.fixture
def no_gym(monkeypatch):
    for name in [m for m in sys.modules if m == "gym" or m.startswith("gym.")]:
        monkeypatch.delitem(sys.modules, name)
    blocker = _NoGym()
    monkeypatch.setattr(sys, "meta_path", [blocker, *sys.meta_path])
    return blocker


def _fake_gym(monkeypatch):
    """A stand-in ``gym`` package with ``gym.spaces.box.Box``, in sys.modules only inside the caller's
    ``monkeypatch.context()``: what pickles of SB3 1.x name."""
    gym, spaces, box = (types.ModuleType(n) for n in ("gym", "gym.spaces", "gym.spaces.box"))

    class Box:
        def __init__(self, low, high):  # gym 0.21's attributes (the pickle keeps __dict__)
            self.dtype = np.dtype("float32")
            self._shape = low.shape
            self.low, self.high = low.astype(np.float32), high.astype(np.float32)
            self.bounded_below, self.bounded_above = np.isfinite(low), np.isfinite(high)
            self._np_random = None

    Box.__module__, Box.__qualname__ = "gym.spaces.box", "Box"
    box.Box, spaces.box, gym.spaces = Box, box, spaces
    for name, module in (("gym", gym), ("gym.spaces", spaces), ("gym.spaces.box", box)):
        monkeypatch.setitem(sys.modules, name, module)
    return Box


def _space_entry(box, shape_key: str) -> dict:
    """SB3's data_to_json of a gym Box: the cloudpickle blob and the readable fields beside it."""
    fields = {k: (v if isinstance(v, int | float | str | type(None)) else str(v)) for k, v in vars(box).items()}
    fields["_shape"] = list(box._shape)
    if shape_key == "shape":  # gym 0.19 kept the shape as "shape"
        fields["shape"] = fields.pop("_shape")
    blob = base64.b64encode(pickle.dumps(box)).decode()
    return {":type:": "<class 'gym.spaces.box.Box'>", ":serialized:": blob, **fields}


def _walker_spaces():
    low, high = np.append(np.full(OBS_DIM, -np.inf), 0.0), np.append(np.full(OBS_DIM, np.inf), 1.0)
    obs = gymnasium.spaces.Box(low.astype(np.float32), high.astype(np.float32), dtype=np.float32)
    return obs, gymnasium.spaces.Box(-1.0, 1.0, (ACT_DIM,), dtype=np.float32)


def _sb3_policy(seed: int = 0):
    """SB3's own PPO MlpPolicy of the zoo agent (18 observations: 17 and the time feature)."""
    from stable_baselines3.common.policies import ActorCriticPolicy

    torch.manual_seed(seed)
    obs_space, act_space = _walker_spaces()
    policy = ActorCriticPolicy(
        obs_space,
        act_space,
        lambda _: 3e-4,
        net_arch=dict(pi=ARCH, vf=ARCH),
        activation_fn=torch.nn.ReLU,
        log_std_init=-2,
        ortho_init=False,
    )
    with torch.no_grad():
        for p in policy.parameters():
            p.add_(0.3 * torch.randn_like(p))
    return policy.eval()


def _vecnormalize(obs_space, act_space, seed: int = 0):
    """A VecNormalize (SB3's own class) with observation statistics of 18 entries."""
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    class Env(gymnasium.Env):
        observation_space, action_space = obs_space, act_space

    vn = VecNormalize(DummyVecEnv([Env]), norm_reward=False, clip_obs=5.0)
    rng = np.random.default_rng(seed)
    vn.obs_rms.mean = rng.normal(0.0, 0.5, OBS_DIM + 1)
    vn.obs_rms.var = rng.uniform(0.2, 2.0, OBS_DIM + 1)
    vn.obs_rms.mean[-1], vn.obs_rms.var[-1] = 0.5, 0.08  # the time feature's
    vn.training = False
    return vn


def _zoo_agent(tmp_path, monkeypatch, *, wrapper="sb3_contrib.common.wrappers.TimeFeatureWrapper"):
    """The zoo's layout of a PPO Walker2d-v3 run, SB3 1.x format: returns (run folder, policy, vn)."""
    policy = _sb3_policy()
    obs_space, act_space = _walker_spaces()
    vn = _vecnormalize(obs_space, act_space)
    with monkeypatch.context() as m:  # gym exists only while writing
        Box = _fake_gym(m)
        gym_obs = Box(obs_space.low, obs_space.high)
        gym_act = Box(act_space.low, act_space.high)
        vn.observation_space, vn.action_space = gym_obs, gym_act  # as SB3 1.x pickles them
        stats = pickle.dumps(vn)
        data = {
            "policy_class": {
                ":type:": "<class 'abc.ABCMeta'>",
                ":serialized:": base64.b64encode(pickle.dumps(type(policy))).decode(),
                "__module__": "stable_baselines3.common.policies",
                "__init__": "<function ActorCriticPolicy.__init__ at 0x7f2893436560>",
            },
            "verbose": 1,
            "policy_kwargs": {
                ":type:": "<class 'dict'>",
                ":serialized:": base64.b64encode(b"\x80\x04cgym.spaces.box\nBox\n)\x81.").decode(),
                "log_std_init": -2,
                "ortho_init": False,
                "activation_fn": "<class 'torch.nn.modules.activation.ReLU'>",
                "net_arch": [{"pi": ARCH, "vf": ARCH}],  # SB3 1.x's list of one dict
            },
            "observation_space": _space_entry(gym_obs, "shape"),  # gym 0.19's field name
            "action_space": _space_entry(gym_act, "_shape"),  # gym 0.21's
            "use_sde": False,
            "clip_range": {":type:": "<class 'function'>", ":serialized:": "gAWVAAAA"},
            "n_steps": 2048,
        }
    assert "gym" not in sys.modules
    run = tmp_path / "ppo" / "Walker2d-v3_1"
    (run / "Walker2d-v3").mkdir(parents=True)
    weights = io.BytesIO()
    torch.save(policy.state_dict(), weights)
    with zipfile.ZipFile(run / "Walker2d-v3.zip", "w") as z:
        z.writestr("data", json.dumps(data, indent=4))
        z.writestr("pytorch_variables.pth", _torch_bytes({}))
        z.writestr("policy.pth", weights.getvalue())
        z.writestr("_stable_baselines3_version", "1.3.1a0")
        z.writestr("system_info.txt", "Stable-Baselines3: 1.3.1a0\nGym: 0.19.0\n")
    (run / "Walker2d-v3" / "vecnormalize.pkl").write_bytes(stats)
    (run / "Walker2d-v3" / "config.yml").write_text(CONFIG_YML.format(wrapper=wrapper))
    (run / "Walker2d-v3" / "args.yml").write_text(ARGS_YML)
    return run, policy, vn


def _torch_bytes(obj) -> bytes:
    buffer = io.BytesIO()
    torch.save(obj, buffer)
    return buffer.getvalue()


def _expected(policy, vn, obs: np.ndarray, t: int) -> np.ndarray:
    """What the zoo runs: TimeFeatureWrapper's obs (float32 as the obs space), VecNormalize, predict."""
    feature = np.array(1 - t / 1000, dtype=np.float32)
    x = np.stack([np.append(o, feature) for o in obs]).astype(np.float32)  # DummyVecEnv's float32 buffer
    actions, _ = policy.predict(vn.normalize_obs(x), deterministic=True)
    return actions


def test_a_zoo_sb3_1x_agent_loads_without_pickle_or_gym_and_acts_as_sb3(tmp_path, monkeypatch, no_gym):
    run, policy, vn = _zoo_agent(tmp_path, monkeypatch)
    for name in (str(run / "Walker2d-v3.zip"), str(run), str(run / "Walker2d-v3"), f"sb3:{run}"):
        adapter = load_policy(name, robot="walker2d-v3", deterministic=True)
        assert adapter.kind == "sb3" and (adapter.obs_dim, adapter.act_dim) == (OBS_DIM, ACT_DIM)
        assert adapter.describe()["wrappers"] == [{"TimeFeatureWrapper": {"max_steps": 1000, "test_mode": False}}]
        assert adapter.describe()["zoo_env"] == "Walker2d-v3" and adapter.normalize is not None
    assert no_gym.attempts == [] and "gym" not in sys.modules  # no blob of a gym space was unpickled
    gen = torch.Generator().manual_seed(0)
    adapter.reset(torch.arange(8), 8)
    for t in range(4):  # the time feature counts each world's steps: 1, 0.999, 0.998, ...
        obs = torch.randn(8, OBS_DIM, generator=gen)
        got = adapter.actions(obs, torch.zeros(8, ACT_DIM)).numpy()
        np.testing.assert_allclose(got, _expected(policy, vn, obs.numpy(), t), rtol=0, atol=1e-5)
    adapter.reset(torch.tensor([2]), 8)  # a new episode in world 2 only
    obs = torch.randn(8, OBS_DIM, generator=gen)
    got = adapter.actions(obs, torch.zeros(8, ACT_DIM)).numpy()
    np.testing.assert_allclose(got[2:3], _expected(policy, vn, obs[2:3].numpy(), 0), rtol=0, atol=1e-5)
    np.testing.assert_allclose(got[3:], _expected(policy, vn, obs[3:].numpy(), 4), rtol=0, atol=1e-5)
    assert not np.allclose(_expected(policy, vn, obs.numpy(), 0), _expected(policy, vn, obs.numpy(), 400))


def test_a_zoo_agent_on_walker2d_v3_returns_what_it_returns_on_gymnasiums_walker2d_v4(tmp_path, monkeypatch):
    """The zoo's own loop (Walker2d-v4, TimeFeatureWrapper, VecNormalize, predict) against the Evaluator
    running the loaded agent on the walker2d-v3 robot: the same return, episode by episode."""
    run, policy, vn = _zoo_agent(tmp_path, monkeypatch)
    adapter = load_policy(str(run), robot="walker2d-v3", deterministic=True)
    steps, seeds = 60, [3, 11]
    result = Evaluator("walker2d-v3", adapter, num_worlds=2, max_episode_steps=steps).evaluate(
        torch.zeros(1, 7, dtype=torch.float64), 2, seeds=torch.tensor([seeds])
    )
    for m, seed in enumerate(seeds):
        env = gymnasium.make("Walker2d-v4", max_episode_steps=steps)
        obs, _ = env.reset(seed=seed)
        ret, t, done = 0.0, 0, False
        while not done:
            action = _expected(policy, vn, obs[None], t)[0]
            obs, reward, terminated, truncated, _ = env.step(action)
            ret, t, done = ret + reward, t + 1, terminated or truncated
        assert int(result["length"][0, m]) == t
        np.testing.assert_allclose(float(result["return"][0, m]), ret, rtol=1e-6)


def test_zoo_wrappers_that_are_not_supported_are_refused_by_name(tmp_path, monkeypatch):
    run, _, _ = _zoo_agent(tmp_path, monkeypatch, wrapper="rl_zoo3.wrappers.HistoryWrapper")
    with pytest.raises(
        ValueError,
        match=r"env_wrapper 'rl_zoo3\.wrappers\.HistoryWrapper' is not supported; "
        r"supported: \[.*sb3_contrib\.common\.wrappers\.TimeFeatureWrapper",
    ):
        load_policy(str(run), robot="walker2d-v3")
    config = run / "Walker2d-v3" / "config.yml"
    config.write_text("!!python/object/apply:os.system\n- echo unsafe\n")
    with pytest.raises(ValueError, match=r"config\.yml is not a zoo config this loader reads safely"):
        load_policy(str(run), robot="walker2d-v3")
    config.write_text(
        CONFIG_YML.format(wrapper="sb3_contrib.common.wrappers.TimeFeatureWrapper") + "  - - frame_stack\n    - 4\n"
    )
    with pytest.raises(ValueError, match=r"frame_stack=4 is not supported"):
        load_policy(str(run), robot="walker2d-v3")
    (run / "Walker2d-v3" / "vecnormalize.pkl").unlink()
    config.write_text(CONFIG_YML.format(wrapper="sb3_contrib.common.wrappers.TimeFeatureWrapper"))
    with pytest.raises(ValueError, match=r"sets normalize, but .*vecnormalize\.pkl is not there"):
        load_policy(str(run), robot="walker2d-v3")


def test_a_policy_file_with_pickled_code_is_refused_in_one_line(tmp_path):
    class Payload:
        def __reduce__(self):
            return (print, ("ran",))

    path = tmp_path / "evil.pt"
    torch.save({"format": "torchrl-abs-policy", "actor_state": Payload()}, path)
    with pytest.raises(ValueError) as info:
        load_policy(str(path))
    message = str(info.value)
    assert "\n" not in message and str(path) in message and "pickled code or objects" in message
    assert "weights_only=True" in message and "weights_only=False" not in message and "succeed" not in message


def _v4_twins(env: MultiBodyEnv, gym_id: str, deltas: np.ndarray, tmp_path):
    """test_envs' twins for a v4 env, which takes no xml_file: Gymnasium's own env, its model and data
    replaced by the world's exported MJCF, set to the world's state."""
    twins = []
    for i, d in enumerate(deltas):
        path = env.space.write_xml(d, tmp_path / f"{gym_id}_{i}.xml")
        g = gymnasium.make(gym_id)
        u = g.unwrapped
        u.model = mujoco.MjModel.from_xml_path(str(path))
        u.data = mujoco.MjData(u.model)
        g.reset(seed=0)
        u.set_state(env.worlds.get_data(i).qpos.copy(), env.worlds.get_data(i).qvel.copy())
        twins.append(g)
    return twins


@pytest.mark.parametrize(("robot", "gym_id"), [("walker2d-v3", "Walker2d-v4"), ("hopper-v3", "Hopper-v4")])
def test_v3_robots_match_gymnasiums_v4_envs(robot, gym_id, tmp_path):
    """As test_envs' oracle tests: observations bit for bit, rewards to a few ulps (the falling step's
    healthy reward included), terminations, on the clean body and two attacked ones."""
    env = MultiBodyEnv(robot, num_worlds=3, eps=0.1, seed=0, dtype=torch.float64)
    deltas = env.space.sample(3, 1)
    deltas[0] = 0.0
    td = env.reset(env.reset_with_delta(torch.as_tensor(deltas)))
    twins = _v4_twins(env, gym_id, deltas, tmp_path)
    clean = gymnasium.make(gym_id).unwrapped.model  # world 0 runs Gymnasium's own XML
    np.testing.assert_array_equal(twins[0].unwrapped.model.geom_friction, clean.geom_friction)
    for i, g in enumerate(twins):
        np.testing.assert_allclose(td["observation"][i].numpy(), g.unwrapped._get_obs(), atol=0, rtol=0)
    rng = np.random.default_rng(0)
    terminated_seen = 0
    for t in range(300):
        action = rng.uniform(-1, 1, size=(3, env.nu))
        td["action"] = torch.as_tensor(action)
        td = env.step(td)
        for i, g in enumerate(twins):
            obs, reward, terminated, _, info = g.step(action[i])
            np.testing.assert_allclose(td["next", "observation"][i].numpy(), obs, atol=0, rtol=0, err_msg=f"t={t}")
            np.testing.assert_allclose(td["next", "reward"][i, 0].item(), reward, atol=ATOL, rtol=0)
            assert bool(td["next", "terminated"][i]) == terminated, f"world {i} step {t}"
            np.testing.assert_allclose(td["next", "info", "x_velocity"][i].item(), info["x_velocity"], atol=ATOL)
            terminated_seen += terminated
        td = step_mdp(td)
    assert terminated_seen > 0  # the falling step's reward was compared too


def test_a_plain_zip_takes_no_statistics_from_a_folder_beside_it(tmp_path):
    """A user's own SB3 zip beside an unrelated run's folder of statistics (no config.yml, other name)
    is a plain model: nothing of that folder is applied to it."""
    from torchrl_abs.policies.zoo import find_zoo_agent, read_zoo_yaml

    (tmp_path / "my_model.zip").write_bytes(b"PK\x05\x06" + b"\x00" * 18)  # an empty zip
    (tmp_path / "other_run").mkdir()
    (tmp_path / "other_run" / "vecnormalize.pkl").write_bytes(b"not ours")
    assert find_zoo_agent(str(tmp_path / "my_model.zip")) is None
    (tmp_path / "bad.yml").write_text("!!python/object/apply:collections.OrderedDict\n- [[[1, 2], 3]]\n")
    with pytest.raises(ValueError, match="is not a zoo config this loader reads safely"):
        read_zoo_yaml(str(tmp_path / "bad.yml"))
