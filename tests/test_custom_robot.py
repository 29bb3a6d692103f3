"""A robot the package does not know, registered from a module of the user's: trained, evaluated, attacked."""

from __future__ import annotations

import json
import sys

import pytest

from torchrl_abs.robots import Robot, register_robot, registry

TINYBOT = """
<mujoco model="tinybot">
  <compiler angle="degree" inertiafromgeom="true"/>
  <option timestep="0.002"/>
  <worldbody>
    <geom name="floor" type="plane" size="20 20 .1"/>
    <body name="torso" pos="0 0 1.0">
      <joint name="rootx" type="slide" axis="1 0 0" limited="false"/>
      <joint name="rootz" type="slide" axis="0 0 1" limited="false" ref="1.0"/>
      <joint name="rooty" type="hinge" axis="0 1 0" limited="false"/>
      <geom name="torso_geom" type="capsule" fromto="0 0 0 0 0 0.3" size="0.05"/>
      <body name="leg" pos="0 0 0">
        <joint name="hip" type="hinge" axis="0 -1 0" range="-60 60"/>
        <geom name="leg_geom" type="capsule" fromto="0 0 0 0 0 -0.9" size="0.04"/>
      </body>
    </body>
  </worldbody>
  <actuator><motor joint="hip" gear="50" ctrlrange="-1 1" ctrllimited="true"/></actuator>
</mujoco>
"""

MODULE = """
import functools, os
from torchrl_abs.envs import LocomotionTask
from torchrl_abs.robots import Robot, register_robot

register_robot(Robot(
    name="tinybot",
    xml_path=os.path.join(os.path.dirname(__file__), "tinybot.xml"),
    part_names={"torso_geom": "torso", "leg_geom": "leg"},
    task=functools.partial(
        LocomotionTask, frame_skip=4, skip_qpos=1, qvel_clip=10.0, ctrl_cost_weight=1e-3, healthy_reward=1.0,
        healthy_z_range=(0.5, 10.0), z_index=1, angle_index=2, healthy_angle_range=(-1.0, 1.0),
        reset_noise_scale=5e-3,
    ),
))
"""


@pytest.fixture
def tinybots(tmp_path, monkeypatch):
    (tmp_path / "tinybot.xml").write_text(TINYBOT)
    (tmp_path / "tinybots.py").write_text(MODULE)
    monkeypatch.syspath_prepend(str(tmp_path))
    yield tmp_path
    registry._REGISTRY.pop("tinybot", None)
    registry._LOADED_MODULES.discard("tinybots")
    sys.modules.pop("tinybots", None)


@pytest.mark.slow  # minutes of the fast tier (#48): CI runs it in the slow tier
def test_a_registered_robot_trains_evaluates_and_is_attacked_through_the_recipes(tinybots, capsys):
    from torchrl_abs.cli import attack, evaluate
    from torchrl_abs.cli import train as training

    ppo = tinybots / "ppo"
    argv = ["--register", "tinybots", "--robot", "tinybot", "--total-frames", "256", "--num-worlds", "4"]
    argv += ["--rollout-steps", "64", "--minibatch-size", "128", "--epochs", "1", "--eval-every", "1"]
    argv += ["--eval-episodes", "2", "--final-eval-episodes", "2", "--max-episode-steps", "40", "--out", str(ppo)]
    assert training.main(argv) == 0
    policy = ppo / "policy.pt"
    assert json.loads((ppo / "config.json").read_text())["register"] == ["tinybots"]
    assert evaluate.main(["--register", "tinybots", "--policy", str(policy), "--episodes", "2"]) == 0
    assert "tinybot" in capsys.readouterr().out
    # in a new process (the robot not registered): the messages name the module the run recorded,
    # and --resume loads it itself
    registry._REGISTRY.pop("tinybot", None)
    registry._LOADED_MODULES.discard("tinybots")
    sys.modules.pop("tinybots", None)
    assert evaluate.main(["--policy", str(policy), "--episodes", "2"]) == 2
    assert "pass --register tinybots (the modules its training run registered robots with)" in capsys.readouterr().err
    assert training.main(["--out", str(ppo), "--resume", "--total-frames", "512"]) == 0
    assert "tinybot" in registry.simulated_robots()
    out = tinybots / "attack"
    argv = ["--register", "tinybots", "--robot", "tinybot", "--policy", str(policy), "--pop-size", "4"]
    argv += ["--generations", "1", "--episodes", "2", "--repeats", "2", "--max-episode-steps", "40"]
    argv += ["--worlds", "8", "--no-render", "--out", str(out)]
    assert attack.main(argv) == 0
    result = json.loads((out / "result.json").read_text())
    assert result["robot"] == "tinybot" and result["parts"] == ["torso", "leg"]
    assert json.loads((out / "config.json").read_text())["register"] == ["tinybots"]
    # the robustness card of the user's robot (no Gymnasium twin: no transfer)
    from torchrl_abs.cli import robustness

    cards = tinybots / "cards"
    argv = ["--register", "tinybots", "--policy", f"mine={policy}", "--out", str(cards), "--eps", "0.05"]
    argv += ["--pop-size", "4", "--generations", "1", "--episodes", "2", "--repeats", "2", "--clean-episodes", "2"]
    argv += ["--body-episodes", "2", "--max-episode-steps", "40", "--certify-bodies", "4", "--certify-episodes", "1"]
    argv += ["--no-pictures"]
    assert robustness.main(argv) == 0
    card = json.loads((cards / "mine" / "card-length-eps0.05.json").read_text())
    assert card["robot"] == "tinybot" and card["transfer"] is None and card["certificate"]["bodies"] == 4
    assert json.loads((cards / "mine" / "length-eps0.05" / "config.json").read_text())["register"] == ["tinybots"]


def test_registration_errors_name_the_robot_and_the_file(tmp_path):
    good = tmp_path / "tinybot.xml"
    good.write_text(TINYBOT)
    bad = tmp_path / "bad.xml"
    bad.write_text("<mujoco><worldbody><geom type='nonsense'/></worldbody></mujoco>")

    def task():
        from torchrl_abs.envs import LocomotionTask

        return LocomotionTask(z_index=9)

    cases = [
        (Robot(name="x1", xml_path=str(tmp_path / "missing.xml")), "MJCF file of robot 'x1' not found"),
        (Robot(name="x2", xml_path=str(bad)), "robot 'x2' (" + str(bad) + "): the MJCF does not load"),
        (
            Robot(name="x3", xml_path=str(good), part_names={"arm": "arm"}),
            "part_names names geoms the MJCF does not have",
        ),
        (Robot(name="x4", xml_path=str(good), task=task), "task z_index = 9 is outside qpos (nq = 4)"),
        (Robot(name="x5", xml_path=str(good), arena_bytes=100), "arena_bytes must be an integer in [16 KiB, 64 GiB]"),
    ]
    for robot, message in cases:
        with pytest.raises(ValueError, match=pytest.importorskip("re").escape(message)):
            register_robot(robot)
        assert robot.name not in registry.robot_names()
    with pytest.raises(ValueError, match="already registered"):
        register_robot(registry.get_robot("walker2d"))
    # a robot's own arena size reaches every world's model
    from torchrl_abs.morphology.body import BodyModel

    sized = Robot(name="x6", xml_path=str(good), arena_bytes=1 << 16)
    assert BodyModel(sized).build().model.narena == 1 << 16


def test_register_names_a_module_that_is_missing(capsys):
    from torchrl_abs.cli import attack

    assert attack.main(["--register", "no_such_robots_module", "--no-render", "--out", "x"]) == 2
    assert "cannot import module 'no_such_robots_module'" in capsys.readouterr().err
