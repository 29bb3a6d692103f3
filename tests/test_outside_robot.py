"""A robot from outside the package: refused at registration (and before the first episode) when
the untouched robot would fall at reset, with what to set; its control step and parts shown; its
render-only assets kept out of the bodies the worlds simulate."""

from __future__ import annotations

import functools

import numpy as np
import pytest
import torch

from torchrl_abs.robots import Robot, register_robot, registry

# dm_control's suite/hopper.xml, reduced: the torso sits at z = 1 and its root slide has no ``ref``,
# so the standing robot's qpos[1] is 0, not its height; a 64 x 64 skybox stands for the suite's
HOPPER = """
<mujoco model="planar hopper">
  <asset>
    <texture name="skybox" type="skybox" builtin="gradient" rgb1=".4 .6 .8" rgb2="0 0 0" width="64" height="64"/>
    <texture name="grid" type="2d" builtin="checker" rgb1=".1 .2 .3" rgb2=".2 .3 .4" width="32" height="32"/>
    <material name="grid" texture="grid" texrepeat="1 1"/>
  </asset>
  <option timestep="0.005"/>
  <default>
    <joint type="hinge" axis="0 1 0" limited="true" damping=".05" armature=".2"/>
    <geom type="capsule"/>
    <motor ctrlrange="-1 1" ctrllimited="true"/>
  </default>
  <worldbody>
    <geom name="floor" type="plane" size="50 1 .2" material="grid"/>
    <body name="torso" pos="0 0 1">
      <joint name="rootx" type="slide" axis="1 0 0" limited="false" damping="0" armature="0"/>
      <joint name="rootz" type="slide" axis="0 0 1" limited="false" damping="0" armature="0"/>
      <joint name="rooty" type="hinge" axis="0 1 0" limited="false" damping="0" armature="0"/>
      <geom name="torso" fromto="0 0 -.05 0 0 .2" size="0.0653"/>
      <geom name="nose" fromto=".08 0 .13 .15 0 .14" size="0.03"/>
      <body name="thigh" pos="0 0 -.2">
        <joint name="hip" range="-170 10"/>
        <geom name="thigh" fromto="0 0 0 0 0 -.33" size="0.04"/>
        <body name="calf" pos="0 0 -.33">
          <joint name="knee" range="5 150"/>
          <geom name="calf" fromto="0 0 0 0 0 -.32" size="0.03"/>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="hip" joint="hip" gear="40"/>
    <motor name="knee" joint="knee" gear="30"/>
  </actuator>
</mujoco>
"""


def _task(**overrides):
    from torchrl_abs.envs import LocomotionTask

    settings = dict(
        frame_skip=4,
        skip_qpos=1,
        qvel_clip=10.0,
        healthy_reward=1.0,
        healthy_z_range=(0.7, float("inf")),  # robots.md's Hopper settings, for a root at qpos[1] = 0
        z_index=1,
        angle_index=2,
        healthy_angle_range=(-0.2, 0.2),
    )
    return functools.partial(LocomotionTask, **{**settings, **overrides})


def _register_fixed_hopper(xml: str):
    """The hopper with the window its refusal suggests and its nose left out of the parts."""
    register_robot(
        Robot(
            name="outside-hopper",
            xml_path=xml,
            exclude_geoms=("nose",),
            task=_task(healthy_z_range=(-0.3, float("inf"))),
        )
    )


@pytest.fixture
def hopper_xml(tmp_path):
    path = tmp_path / "hopper.xml"
    path.write_text(HOPPER)
    yield str(path)
    for name in ("outside-hopper", "outside-pd"):
        registry._REGISTRY.pop(name, None)


def test_a_robot_whose_root_slide_has_no_ref_is_refused_with_what_to_set(hopper_xml):
    with pytest.raises(ValueError) as e:
        register_robot(Robot(name="outside-hopper", xml_path=hopper_xml, task=_task()))
    text = str(e.value)
    assert "unhealthy at reset" in text and "every episode would end at its first step" in text
    assert "qpos[1] = " in text and "outside healthy_z_range (0.7, inf)" in text  # the rule and the value
    assert "slide joint 'rootz'" in text and 'ref="1"' in text  # why, and the two ways out
    assert "healthy_z_range to (-0.3, inf)" in text
    assert "outside-hopper" not in registry.robot_names()  # nothing registered


def test_the_suggested_window_registers_and_episodes_run_past_their_first_step(hopper_xml):
    from torchrl_abs.envs import MultiBodyEnv

    _register_fixed_hopper(hopper_xml)
    env = MultiBodyEnv("outside-hopper", num_worlds=2, seed=0)
    td = env.reset()
    for _ in range(5):
        td = env.rand_step(td)
        assert not td["next", "done"].any()
        td = td["next"]


def test_an_unhealthy_override_is_refused_before_the_first_episode():
    from torchrl_abs.envs import MultiBodyEnv

    with pytest.raises(ValueError, match=r"robot 'walker2d'.*qpos\[1\] = 1\.2.* outside healthy_z_range \(1\.5, 2\)"):
        MultiBodyEnv("walker2d", num_worlds=1, healthy_z_range=(1.5, 2.0))
    with pytest.raises(ValueError, match=r"root angle qpos\[2\] = .* outside healthy_angle_range \(0\.5, 1\)"):
        MultiBodyEnv("walker2d", num_worlds=1, healthy_angle_range=(0.5, 1.0))
    # a task that does not end episodes on a fall is not checked (the videos run past the fall)
    MultiBodyEnv("walker2d", num_worlds=1, healthy_z_range=(1.5, 2.0), terminate_when_unhealthy=False).close()


PD_ROBOT = """
<mujoco model="pd">
  <option timestep="0.002"/>
  <worldbody>
    <geom name="floor" type="plane" size="10 10 .1"/>
    <body name="base" pos="0 0 0.5">
      <freejoint/>
      <geom type="box" size=".1 .1 .05" mass="5"/>
      <body name="left" pos="0 .08 -.05">
        <joint name="left_hip" type="hinge" axis="0 1 0" range="-1 1"/>
        <geom name="left_leg" type="capsule" fromto="0 0 0 0 0 -.4" size=".03"/>
      </body>
      <body name="right" pos="0 -.08 -.05">
        <joint name="right_hip" type="hinge" axis="0 1 0" range="-1 1"/>
        <geom name="right_leg" type="capsule" fromto="0 0 0 0 0 -.4" size=".03"/>
      </body>
    </body>
  </worldbody>
  <actuator><motor joint="left_hip"/><motor joint="right_hip"/></actuator>
</mujoco>
"""


def _pd_task(**overrides):
    from torchrl_abs.robots.tasks import PDTask

    settings = dict(kp=(20.0, 20.0), kd=(1.0, 1.0), default_angles=(0.0, 0.0), physics_dt=0.002, decimation=10)
    return functools.partial(PDTask, **{**settings, **overrides})


def test_a_pd_robot_falls_below_a_share_of_its_standing_height_unless_told(tmp_path, hopper_xml):
    from torchrl_abs.envs import MultiBodyEnv
    from torchrl_abs.robots.tasks import STANDING_FRACTION

    path = tmp_path / "pd.xml"
    path.write_text(PD_ROBOT)
    register_robot(Robot(name="outside-pd", xml_path=str(path), task=_pd_task()))
    env = MultiBodyEnv("outside-pd", num_worlds=1)
    assert env.task.min_base_height == pytest.approx(STANDING_FRACTION * 0.5)  # the base starts at 0.5 m
    assert env.task.healthy_z_range[0] == env.task.min_base_height
    # the old fixed default (0.6 m) is above this robot's base: every episode would end at once
    with pytest.raises(ValueError, match=r"base height qpos\[2\] = 0\.5 m is not above min_base_height = 0\.6 m"):
        register_robot(Robot(name="outside-pd", xml_path=str(path), task=_pd_task(min_base_height=0.6)), overwrite=True)


def test_registration_logs_the_control_step_and_the_parts(hopper_xml, caplog):
    with caplog.at_level("INFO", logger="torchrl_abs.robots.registry"):
        register_robot(
            Robot(name="outside-hopper", xml_path=hopper_xml, task=_task(healthy_z_range=(-0.3, float("inf"))))
        )
    text = caplog.text
    assert "control step 0.02 s: frame_skip 4 x the MJCF's timestep 0.005 s" in text
    assert "length (4 parts): torso, nose, thigh, calf" in text  # the nose is a part unless excluded


def test_robots_command_shows_one_robot_in_detail(hopper_xml, capsys):
    from torchrl_abs.cli.main import main

    _register_fixed_hopper(hopper_xml)
    assert main(["robots", "--robot", "outside-hopper"]) == 0
    out = capsys.readouterr().out
    assert "control step 0.02 s (frame_skip 4 x timestep 0.005 s), 1000 steps an episode" in out
    assert "qpos[1] outside healthy_z_range (-0.3, inf)" in out
    assert "length (3 parts): torso, thigh, calf" in out and "excluded (Robot.exclude_geoms): nose" in out


def test_simulated_bodies_leave_the_textures_out_with_the_same_physics(hopper_xml):
    from torchrl_abs.envs import MultiBodyEnv
    from torchrl_abs.evaluation import Evaluator

    def rollout(render_assets: bool):
        env = MultiBodyEnv("dmc-walker", num_worlds=2, attack="length", eps=0.05, seed=0, render_assets=render_assets)
        delta = torch.as_tensor(np.random.default_rng(0).uniform(-0.05, 0.05, (2, env.space.dim)))
        td = env.reset(env.reset_with_delta(delta))
        rewards = []
        for t in range(30):
            td["action"] = torch.full((2, env.nu), 0.5 * np.sin(t / 4), dtype=torch.float32)
            td = env.step(td)
            rewards.append(td["next", "reward"].clone())
            td = td["next"]
        models = [env.worlds.models[w] for w in range(2)] if hasattr(env.worlds, "models") else []
        return torch.cat(rewards), env.worlds.state["qpos"].copy(), env._nominal_model, models

    r_full, q_full, full, _ = rollout(True)
    r_sim, q_sim, sim, bodies = rollout(False)
    assert torch.equal(r_full, r_sim) and np.array_equal(q_full, q_sim)  # bit for bit
    assert full.ntex == 2 and sim.ntex == 0  # dm_control's skybox and grid
    assert full.nbuffer > 10e6 > 100e3 > sim.nbuffer  # 11.8 MB -> 25 KB a body
    assert all(m.ntex == 0 for m in bodies)
    # the evaluator holds its bodies without them, and so fits more of them in the same memory
    ev = Evaluator("dmc-walker", lambda obs: np.zeros((len(obs), 6)), num_worlds=2, max_episode_steps=10)
    ev_render = Evaluator(
        "dmc-walker", lambda obs: np.zeros((len(obs), 6)), num_worlds=2, max_episode_steps=10, render_assets=True
    )
    assert ev.env._nominal_model.ntex == 0 and ev_render.env._nominal_model.ntex == 2
    assert ev.max_bodies >= ev_render.max_bodies


@pytest.mark.parametrize(
    ("source", "expected"),
    [
        ("import os\nos.environ['NO_SUCH_VARIABLE_HERE']\n", r"raised KeyError: 'NO_SUCH_VARIABLE_HERE' \(.*:2\)"),
        ("def broken(:\n", r"raised SyntaxError: .*\(.*badrobots_\w+\.py:1\)"),
        ("import sys\nsys.exit(0)\n", r"called sys\.exit\(0\) while it was imported"),
    ],
    ids=["keyerror", "syntaxerror", "sys-exit"],
)
def test_a_register_module_that_fails_is_one_message_and_rc_2(tmp_path, monkeypatch, capsys, source, expected):
    import re

    from torchrl_abs.cli import evaluate

    name = f"badrobots_{abs(hash(source)) % 10**6}"
    (tmp_path / f"{name}.py").write_text(source)
    monkeypatch.syspath_prepend(str(tmp_path))
    with pytest.raises(ValueError, match=rf"register: .*module '{name}'.*"):
        registry.load_robot_modules([name])
    out = tmp_path / "eval.json"
    assert evaluate.main(["--register", name, "--policy", "walker2d", "--episodes", "1", "--json", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and re.search(expected, err), err  # one line, no traceback
    assert "Traceback" not in err and not out.exists()


def test_register_must_be_a_list_of_module_names():
    from torchrl_abs.attack import AttackConfig

    with pytest.raises(ValueError, match="register must be a list of module names, got 'json'"):
        registry.load_robot_modules("json")
    with pytest.raises(ValueError, match="register must be a list of strings, got str 'json'"):
        AttackConfig(register="json").resolved()


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("eps", "0.05", "eps must be a number, got str '0.05'"),
        ("render", "yes", "render must be True or False, got str 'yes'"),
        ("worlds", 2.0, "worlds must be an integer, got float 2.0"),
        ("seed", True, "seed must be an integer, got bool True"),
        ("policy", 3, "policy must be a string or None, got int 3"),
        ("init_bodies", [[0.1, "a"]], "init-bodies must be a list of lists of numbers"),
    ],
)
def test_attack_config_fields_are_type_checked(field, value, message):
    from torchrl_abs.attack import AttackConfig

    with pytest.raises(ValueError, match=re_escape(message)):
        AttackConfig(**{field: value}).resolved()


def re_escape(text: str) -> str:
    import re

    return re.escape(text)


def test_a_delta_of_the_wrong_width_names_the_shape_expected():
    from tensordict import TensorDict

    from torchrl_abs.envs import MultiBodyEnv

    env = MultiBodyEnv("walker2d", num_worlds=2)
    want = r"delta must have shape \(2, 7\): one row per world \(2 worlds\) of the length space of walker2d"
    with pytest.raises(ValueError, match=want + r".*torso, right thigh.*got shape \(2, 5\)"):
        env.reset_with_delta(torch.zeros(2, 5))
    with pytest.raises(ValueError, match=want + r".*got shape \(5,\)"):
        env.reset_with_delta(torch.zeros(5))
    with pytest.raises(ValueError, match=want + r".*got shape \(2, 3\)"):
        env.reset(TensorDict({("morph", "delta"): torch.zeros(2, 3, dtype=torch.float64)}, batch_size=[2]))
    env.reset(env.reset_with_delta(torch.zeros(2, 7)))


_WORKER = """
import multiprocessing, signal
from torchrl_abs.evaluation.gym import _make_worker

def child(queue):
    _make_worker("Walker2d-v5", "walker2d", "length", 0.05, 10)
    queue.put(signal.getsignal(signal.SIGINT) == signal.SIG_IGN)

if __name__ == "__main__":
    queue = multiprocessing.get_context("spawn").Queue()
    p = multiprocessing.get_context("spawn").Process(target=child, args=(queue,))
    p.start()
    print("ignores SIGINT:", queue.get(timeout=120))
    p.join()
    _make_worker("Walker2d-v5", "walker2d", "length", 0.05, 10)  # the main process keeps its Ctrl-C
    print("main ignores SIGINT:", signal.getsignal(signal.SIGINT) == signal.SIG_IGN)
"""


@pytest.mark.slow
def test_the_attacks_gym_workers_ignore_ctrl_c_like_the_trainings(tmp_path):
    import subprocess
    import sys

    script = tmp_path / "worker.py"
    script.write_text(_WORKER)
    out = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert "ignores SIGINT: True" in out.stdout and "main ignores SIGINT: False" in out.stdout


def test_attack_config_takes_a_path_as_a_path(tmp_path):
    import pathlib

    from torchrl_abs.attack import AttackConfig

    cfg = AttackConfig(policy=pathlib.Path(tmp_path) / "p.pt", asset_root=pathlib.Path(tmp_path))
    assert cfg.policy == str(tmp_path / "p.pt") and cfg.asset_root == str(tmp_path)
    cfg.check_settings()


def test_registration_checks_the_body_model_whatever_was_imported_first(tmp_path):
    """The package loads its modules lazily: a module that registers a robot after importing only the
    registry still gets the body-shape model's check and its part lines (a fresh interpreter)."""
    import subprocess
    import sys

    (tmp_path / "hopper.xml").write_text(HOPPER)
    script = tmp_path / "register.py"
    script.write_text(
        "import functools, logging, sys\n"
        "logging.basicConfig(level=logging.INFO, stream=sys.stdout, format='%(message)s')\n"
        "from torchrl_abs.robots import Robot, register_robot\n"
        "from torchrl_abs.robots.tasks import LocomotionTask\n"
        "print('morphology imported:', 'torchrl_abs.morphology' in sys.modules)\n"
        f"register_robot(Robot(name='h', xml_path={str(tmp_path / 'hopper.xml')!r}, task=functools.partial(\n"
        "    LocomotionTask, frame_skip=4, healthy_z_range=(-0.3, float('inf')), z_index=1)))\n"
    )
    done = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert "morphology imported: False" in done.stdout
    assert "length (4 parts): torso, nose, thigh, calf" in done.stdout


def test_a_register_module_that_fails_registers_nothing(tmp_path, monkeypatch, hopper_xml):
    """A module that registers a robot and then raises leaves the registry as it was: a retry after
    the fix is not refused as 'already registered'."""
    source = (
        "import functools\n"
        "from torchrl_abs.robots import Robot, register_robot\n"
        "from torchrl_abs.robots.tasks import LocomotionTask\n"
        f"register_robot(Robot(name='outside-hopper', xml_path={hopper_xml!r}, task=functools.partial(\n"
        "    LocomotionTask, frame_skip=4, healthy_z_range=(-0.3, float('inf')), z_index=1)))\n"
        "raise RuntimeError('the second robot is not ready')\n"
    )
    (tmp_path / "halfrobots.py").write_text(source)
    monkeypatch.syspath_prepend(str(tmp_path))
    with pytest.raises(ValueError, match="raised RuntimeError: the second robot is not ready"):
        registry.load_robot_modules(["halfrobots"])
    assert "outside-hopper" not in registry.robot_names()
    (tmp_path / "halfrobots.py").write_text(source.replace("raise RuntimeError('the second robot is not ready')\n", ""))
    assert registry.load_robot_modules(["halfrobots"]) == ["halfrobots"]
    assert "outside-hopper" in registry.robot_names()
    registry._LOADED_MODULES.discard("halfrobots")
