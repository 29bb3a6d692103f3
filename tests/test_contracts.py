"""Deploy contracts on a small inline robot: every field checked before anything runs (the error names
the field and what the files have), the readers, and the env running a contract's policy end to end
with torque PD or position actuators."""

from __future__ import annotations

import copy
import os
import re
import warnings

import mujoco
import numpy as np
import pytest
import torch
import yaml

from torchrl_abs.robots.contract import (
    ContractError,
    contract_from_dict,
    load_contract,
    read_unitree_rl_lab,
)

onnx = pytest.importorskip("onnx", reason="ONNX policies are an optional extra ([onnx])")
pytest.importorskip("onnxruntime", reason="ONNX policies are an optional extra ([onnx])")

# a free-floating two-legged robot: hip and knee hinges per leg, motors or position servos, an IMU site
# with a gyro and a velocimeter, a keyframe
_LEG = """
      <body name="{s}_thigh" pos="0 {y} -0.05">
        <joint name="{s}_hip" type="hinge" axis="0 1 0" range="-1.5 1.5"/>
        <geom type="capsule" fromto="0 0 0 0 0 -0.3" size="0.04" mass="1"/>
        <body name="{s}_shin" pos="0 0 -0.3">
          <joint name="{s}_knee" type="hinge" axis="0 1 0" range="-2 0.2"/>
          <geom type="capsule" fromto="0 0 0 0 0 -0.3" size="0.035" mass="0.8"/>
          <body name="{s}_foot" pos="0 0 -0.3">
            <joint name="{s}_ankle" type="hinge" axis="0 1 0" range="-1 1"/>
            <geom name="{s}_sole" type="box" size="0.08 0.04 0.015" pos="0.03 0 -0.02" mass="0.3"/>
          </body>
        </body>
      </body>"""
_XML = """
<mujoco model="inline-biped">
  <option timestep="0.005"/>
  <worldbody>
    <geom name="floor" type="plane" size="10 10 0.1"/>
    <body name="pelvis" pos="0 0 0.72">
      <freejoint name="root"/>
      <site name="imu" pos="0 0 0"/>
      <geom type="box" size="0.1 0.12 0.06" mass="6"/>
{legs}
    </body>
  </worldbody>
  <actuator>
{actuators}
  </actuator>
  <sensor>
    <gyro site="imu" name="gyro"/>
    <velocimeter site="imu" name="linvel"/>
  </sensor>
  <keyframe>
    <key name="home" qpos="0 0 0.72 1 0 0 0  0.1 -0.2 0.1  0.1 -0.2 0.1" ctrl="0.1 -0.2 0.1 0.1 -0.2 0.1"/>
  </keyframe>
</mujoco>
"""
JOINTS = [f"{s}_{j}" for s in ("left", "right") for j in ("hip", "knee", "ankle")]


def _xml(kind: str) -> str:
    legs = "".join(_LEG.format(s=s, y=y) for s, y in (("left", 0.08), ("right", -0.08)))
    if kind == "motor":
        acts = "".join(f'    <motor name="{j}_motor" joint="{j}" ctrlrange="-40 40"/>\n' for j in JOINTS)
    else:
        acts = "".join(f'    <position name="{j}_servo" joint="{j}" kp="60" kv="2"/>\n' for j in JOINTS)
    return _XML.format(legs=legs, actuators=acts)


def _policy(path, obs: int, act: int = 6, bias=None) -> str:
    """A small ONNX policy (``bias``: a constant action, weights zero: tipping the robot forward)."""
    torch.manual_seed(0)
    net = torch.nn.Sequential(torch.nn.Linear(obs, act), torch.nn.Tanh()).eval()
    for p in net.parameters():
        p.data.mul_(0.01)  # small actions: the robot stays near its default pose
    if bias is not None:
        net[0].weight.data.zero_()
        net[0].bias.data = torch.atanh(torch.tensor(bias, dtype=torch.float32))
    with torch.no_grad(), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        torch.onnx.export(
            net, (torch.zeros(1, obs),), str(path), input_names=["obs"], output_names=["actions"], dynamo=False
        )
    return str(path)


TERMS = [
    {"term": "base_ang_vel", "scale": 0.25},
    "projected_gravity",
    {"term": "velocity_commands", "scale": [2.0, 2.0, 0.25]},
    "joint_pos_rel",
    {"term": "joint_vel_rel", "scale": 0.05},
    "last_action",
]
OBS = 3 + 3 + 3 + 6 + 6 + 6


@pytest.fixture
def robot(tmp_path):
    """(folder, contract mapping) of the inline biped with motors and torque PD."""
    (tmp_path / "biped.xml").write_text(_xml("motor"))
    (tmp_path / "servo.xml").write_text(_xml("position"))
    _policy(tmp_path / "policy.onnx", OBS)
    _policy(tmp_path / "history.onnx", OBS * 3)
    _policy(tmp_path / "sensors.onnx", OBS + 3)
    _policy(tmp_path / "forward.onnx", OBS, bias=[0.0, 0.0, -0.9, 0.0, 0.0, -0.9])  # ankles down: tips forward
    d = {
        "contract": 1,
        "name": "inline-biped",
        "mjcf": "biped.xml",
        "policy": "policy.onnx",
        "actuation": "torque_pd",
        "decimation": 4,
        "joint_defaults": {"kp": 40.0, "kd": 1.0, "action_scale": 0.25},
        "joints": [{"name": j, "default": 0.1 if j.endswith(("hip", "ankle")) else -0.2} for j in JOINTS],
        "observation": copy.deepcopy(TERMS),
    }
    return tmp_path, d


def _write(folder, d, name="robot.yaml"):
    path = folder / name
    path.write_text(yaml.safe_dump(d))
    return path


def _error(folder, d) -> str:
    with pytest.raises(ContractError) as e:
        load_contract(_write(folder, d))
    return str(e.value)


def test_a_contract_file_loads_with_its_paths_relative_to_it(robot):
    folder, d = robot
    c = load_contract(_write(folder, d))
    assert c.mjcf == str(folder / "biped.xml") and c.policy == f"onnx:{folder / 'policy.onnx'}"
    assert c.obs_size == OBS and c.num_joints == 6 and c.physics_dt == 0.005  # the MJCF's step
    assert [j.kp for j in c.joints] == [40.0] * 6 and c.joints[1].default == -0.2
    assert c.start == "default" and c.first_call == "after_decimation"


@pytest.mark.parametrize(
    ("edit", "says"),
    [
        (
            lambda d: d["joints"][2].update(name="left_ankel"),
            r"joints\[2\]\.name: no joint 'left_ankel' in biped\.xml .*left_ankle",
        ),
        (lambda d: d.update(colour="red"), r"unknown field\(s\) \['colour'\]"),
        (lambda d: d["joints"][0].update(kp="high"), r"joints\[0\]\.kp: must be a finite number, got 'high'"),
        (lambda d: d.update(actuation="torque"), r"actuation: must be one of \['torque_pd', 'position'\]"),
        (lambda d: d.update(decimation=0), r"decimation: must be an int >= 1"),
        (lambda d: d.update(mjcf="nowhere.xml"), r"mjcf: no MJCF file .*nowhere\.xml"),
        (lambda d: d.update(policy="nowhere.onnx"), r"policy: no policy file"),
        (
            lambda d: d["observation"].pop(0),
            r"observation: the terms add up to 24 entries .* the policy's input 'obs' has 27",
        ),
        (lambda d: d["joints"].pop(), r"the model has 6 actuators, the joint table drives 5"),
        (lambda d: d["observation"].append("gyro"), r"observation\[6\]\.term: must be one of"),
        (
            lambda d: d["observation"][0].update(source="sensor:imu_gyro"),
            r"observation\[0\]\.source: no sensor 'imu_gyro'; the model's sensors: gyro, linvel",
        ),
        (
            lambda d: d["observation"].__setitem__(1, {"term": "projected_gravity", "source": "site:head"}),
            r"observation\[1\]\.source: no site 'head'; the model's sites: imu",
        ),
        (lambda d: d.update(keyframe="crouch"), r"keyframe: no keyframe 'crouch'; the model's keyframes: \['home'\]"),
        (
            lambda d: d.update(actuation="position"),
            r"position sets the targets of position actuators, but .* are motors",
        ),
        (lambda d: d.update(mjcf="servo.xml"), r"torque_pd writes torques, but actuator\(s\) .* are position servos"),
        (
            lambda d: d["observation"][2].update(scale=[1.0, 2.0]),
            r"observation\[2\]\.scale: has 2 entries; velocity_commands has 3",
        ),
        (
            lambda d: d["joints"][0].update(kp=None) or d.pop("joint_defaults"),
            r"joints\[0\]\.kp: torque_pd needs kp and kd",
        ),
        (
            lambda d: d.update(joints=[*d["joints"][:5], {"name": "left_hip"}]),
            r"joints: name joint\(s\) \['left_hip'\] more than once",
        ),
    ],
)
def test_each_wrong_field_is_named_before_anything_runs(robot, edit, says):
    folder, d = robot
    edit(d)
    message = _error(folder, d)
    assert re.search(says, message), message


def test_a_history_must_add_up_to_the_policys_input(robot):
    folder, d = robot
    d["policy"] = "history.onnx"
    assert "the policy's input 'obs' has 81" in _error(folder, d)
    d["observation"] = [{"term": t, "history": 3} if isinstance(t, str) else {**t, "history": 3} for t in TERMS]
    assert load_contract(_write(folder, d)).obs_size == 3 * OBS


def _episode(contract, steps: int, **task) -> tuple[np.ndarray, np.ndarray, float]:
    """The env's observations and qpos over ``steps`` steps of the contract's policy, and the return."""
    from torchrl_abs.envs import MultiBodyEnv
    from torchrl_abs.policies import load_policy
    from torchrl_abs.robots.deploy_task import register_contract

    robot = register_contract(contract)
    policy = load_policy(contract.policy)
    env = MultiBodyEnv(robot.name, num_worlds=2, reset_noise_scale=0.0, **task)
    td = env.reset()
    obs, qpos, ret = [], [], 0.0
    for _ in range(steps):
        obs.append(td["observation"].numpy().copy())
        td["action"] = policy.actions(td["observation"], torch.zeros(2, env.nu))
        td = env.step(td)["next"]
        qpos.append(env.worlds.state["qpos"].copy())
        ret += float(td["reward"][0])
    env.close()
    return np.array(obs), np.array(qpos), ret


def _plain_torque_pd_loop(contract, steps: int):
    """The contract's deploy written out by hand: legged_gym's loop (decimation steps towards the
    default angles, then observe, act, ``decimation`` PD steps), float32 constants."""
    import onnxruntime as rt

    m = mujoco.MjModel.from_xml_path(contract.mjcf)
    d = mujoco.MjData(m)
    kp = np.float32(40.0)
    kd = np.float32(1.0)
    default = np.array([j.default for j in contract.joints], dtype=np.float32)
    d.qpos[7:] = default
    mujoco.mj_forward(m, d)
    sess = rt.InferenceSession(contract.policy.split(":", 1)[1], providers=["CPUExecutionProvider"])
    action = np.zeros(6, dtype=np.float32)
    target = default.copy()
    obs_log = []
    for _ in range(steps + 1):
        for _ in range(contract.decimation):
            d.ctrl[:] = (target - d.qpos[7:]) * kp + (0 - d.qvel[6:]) * kd
            mujoco.mj_step(m, d)
        qw, qx, qy, qz = d.qpos[3:7]
        gravity = [2 * (-qz * qx + qw * qy), -2 * (qz * qy + qw * qx), 1 - 2 * (qw * qw + qz * qz)]
        cmd = np.array([0.5, 0, 0], dtype=np.float32) * np.array([2, 2, 0.25], dtype=np.float32)
        obs = np.concatenate([d.qvel[3:6] * 0.25, gravity, cmd, d.qpos[7:] - default, d.qvel[6:] * 0.05, action])
        obs = obs.astype(np.float32)
        obs_log.append(obs)
        action = sess.run(None, {"obs": obs[None]})[0][0]
        target = action * np.float32(0.25) + default
    return np.array(obs_log[:steps])


def test_the_env_runs_a_torque_pd_contract_as_a_plain_loop_does(robot):
    folder, d = robot
    c = load_contract(_write(folder, {**d, "precision": "float32_constants"}))
    obs, qpos, _ = _episode(c, 20)
    np.testing.assert_array_equal(obs[:, 0], _plain_torque_pd_loop(c, 20))
    np.testing.assert_array_equal(obs[:, 0], obs[:, 1])  # two worlds, one body: the same episode
    assert qpos[-1, 0, 2] > 0.5  # still standing after 20 steps


def test_a_position_contract_writes_the_targets_and_starts_at_its_keyframe(robot):
    folder, d = robot
    d.update(mjcf="servo.xml", policy="sensors.onnx", actuation="position", keyframe="home", first_call="mjcb_control")
    d["joint_defaults"] = {"action_scale": 0.5}
    d["observation"] = [
        {"term": "base_lin_vel", "source": "sensor:linvel"},
        {"term": "base_ang_vel", "source": "sensor:gyro"},
        {"term": "projected_gravity", "source": "site:imu"},
        *copy.deepcopy(TERMS[2:]),
    ]
    c = load_contract(_write(folder, d))
    assert c.start == "keyframe"
    obs, _, ret = _episode(c, 10)
    assert np.isfinite(obs).all() and np.isfinite(ret)
    assert obs[0, 0, 9:12].tolist() == [1.0, 0.0, 0.0]  # command x scale
    # the first observation after the keyframe's ctrl held for decimation - 1 steps: joints near home
    assert np.allclose(obs[0, 0, 12:18], [0.0] * 6, atol=0.05)


def test_the_isaac_lab_reader_reads_the_one_slice_tag_and_nothing_else(tmp_path):
    deploy = {
        "joint_ids_map": [1, 0],
        "step_dt": 0.02,
        "stiffness": [10.0, 20.0],
        "damping": [1.0, 2.0],
        "default_joint_pos": [0.1, 0.2],
        "actions": {"JointPositionAction": {"clip": None, "scale": [0.5, 0.25], "offset": [0.1, 0.2]}},
        "observations": {
            "base_ang_vel": {"scale": [0.2, 0.2, 0.2], "clip": None, "history_length": 5},
            "joint_pos_rel": {"scale": None, "clip": [-5, 5], "history_length": 5},
        },
    }
    text = yaml.safe_dump(deploy) + "extra: !!python/object/apply:builtins.slice [null, null, null]\n"
    path = tmp_path / "deploy.yaml"
    path.write_text(text)
    fields = read_unitree_rl_lab(str(path))
    assert [j["kp"] for j in fields["joints"]] == [20.0, 10.0]  # stiffness is in SDK order, the joints in policy order
    assert [j["name"] for j in fields["joints"]] == ["#1", "#0"]
    assert fields["observation"][0] == {"term": "base_ang_vel", "scale": [0.2] * 3, "clip": None, "history": 5}
    assert fields["first_call"] == "immediate" and fields["actuation"] == "torque_pd"
    path.write_text(yaml.safe_dump(deploy) + "evil: !!python/object/apply:os.system [echo hi]\n")
    with pytest.raises(ContractError, match="not YAML"):
        read_unitree_rl_lab(str(path))


def test_a_contract_from_python_needs_no_file(robot):
    folder, d = robot
    c = contract_from_dict({k: v for k, v in d.items()}, folder=str(folder))
    assert c.source is None and c.name == "inline-biped"


def test_every_command_runs_a_contract_file_end_to_end(robot, capsys):
    """``--contract FILE`` on evaluate, attack and robustness (a tiny card), then the strongest body exported:
    the commands register the robot from the file, record it, and a resumed attack finds it again."""
    import json

    from torchrl_abs.cli import attack, evaluate, main, robustness
    from torchrl_abs.robots import registry

    folder, d = robot
    d["policy"] = "forward.onnx"  # a positive distance (it falls forward): the card needs a positive clean return
    path = str(_write(folder, d))
    assert evaluate.main(["--contract", path, "--episodes", "2"]) == 0
    assert "inline-biped" in capsys.readouterr().out
    out = folder / "attack"
    argv = ["--contract", path, "--pop-size", "4", "--generations", "1", "--episodes", "2", "--repeats", "2"]
    argv += ["--worlds", "8", "--no-render", "--out", str(out)]
    assert attack.main(argv) == 0
    config = json.loads((out / "config.json").read_text())
    # the contract file, relative to where the command ran (io.portable)
    assert config["robot"] == "inline-biped" and os.path.abspath(config["asset_root"]) == path
    assert config["policy"].startswith("onnx:")
    registry._REGISTRY.pop("inline-biped", None)  # a new process: the recorded contract registers it again
    assert attack.main(["--resume", str(out)]) == 0
    cards = folder / "cards"
    argv = ["--contract", path, "--out", str(cards), "--eps", "0.05", "--pop-size", "4", "--generations", "1"]
    argv += ["--episodes", "2", "--repeats", "2", "--clean-episodes", "2", "--body-episodes", "2"]
    argv += ["--certify-bodies", "4", "--certify-episodes", "1", "--vertex-episodes", "0", "--no-pictures"]
    assert robustness.main(argv) == 0
    assert (cards / "inline-biped" / "card-length-eps0.05.md").is_file()
    settings = json.loads((cards / "config.json").read_text())  # the folder says which robot and files it measured
    assert settings["robot"] == "inline-biped" and os.path.abspath(settings["asset_root"]) == path
    assert main.main(["export", str(out), str(folder / "body.xml")]) == 0
    mujoco.MjModel.from_xml_path(str(folder / "body.xml"))


def test_a_wrong_contract_stops_the_command_in_one_line(robot, capsys):
    from torchrl_abs.cli import evaluate

    folder, d = robot
    d["joints"][0]["name"] = "left_hips"
    assert evaluate.main(["--contract", str(_write(folder, d)), "--episodes", "2"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "joints[0].name: no joint 'left_hips'" in err and "left_hip" in err
    assert evaluate.main(["--contract", "playground-go1", "--episodes", "2"]) == 2
    assert "is a shipped contract: give --asset-root" in capsys.readouterr().err


def test_the_base_frame_velocity_is_the_velocimeters():
    """``base_lin_vel`` from ``qvel`` (the free joint's world velocity in the base frame) equals a
    velocimeter at the base's origin, and the rotations equal MuJoCo's."""
    from torchrl_abs.robots.deploy_task import ContractTask

    rng = np.random.default_rng(0)
    quat = rng.standard_normal((5, 4))
    quat /= np.linalg.norm(quat, axis=1, keepdims=True)
    ours = ContractTask.rotations(quat)
    for q, r in zip(quat, ours, strict=True):
        ref = np.empty(9)
        mujoco.mju_quat2Mat(ref, q)
        np.testing.assert_allclose(r.ravel(), ref, atol=1e-15)
    m = mujoco.MjModel.from_xml_string(_xml("motor"))
    d = mujoco.MjData(m)
    d.qpos[3:7] = quat[0]
    d.qvel[:6] = rng.standard_normal(6)
    mujoco.mj_forward(m, d)
    world = np.einsum("ji,j->i", ours[0], d.qvel[:3])
    site_vel = np.empty(6)
    mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_SITE, m.site("imu").id, site_vel, 1)
    np.testing.assert_allclose(world, site_vel[3:], atol=1e-12)


def _two_outputs(path, obs: int) -> str:
    """An ONNX model with a value output first and the actions second (as actor-critic exports)."""

    class Net(torch.nn.Module):
        def __init__(self):
            super().__init__()
            self.pi, self.v = torch.nn.Linear(obs, 6), torch.nn.Linear(obs, 1)

        def forward(self, x):
            return self.v(x), torch.tanh(self.pi(x)) * 0.01

    with torch.no_grad(), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        torch.onnx.export(
            Net().eval(),
            (torch.zeros(1, obs),),
            str(path),
            input_names=["obs"],
            output_names=["value", "actions"],
            dynamo=False,
        )
    return str(path)


def test_a_model_with_several_outputs_runs_the_one_the_contract_names(robot):
    from torchrl_abs.policies import load_policy

    folder, d = robot
    _two_outputs(folder / "two.onnx", OBS)
    d["policy"] = "two.onnx"
    assert "output_name: the model has outputs ['value', 'actions']: name the one" in _error(folder, d)
    d["output_name"] = "actions"
    c = load_contract(_write(folder, d))
    assert c.policy.endswith("two.onnx?output=actions")
    assert load_policy(c.policy).describe()["output"]["name"] == "actions"
    d.update(output_name=None, policy="two.onnx?output=actions")
    assert load_contract(_write(folder, d)).output_name == "actions"
    d["output_name"] = "value"
    assert "output_name: 'value' and the policy's ?output=actions disagree" in _error(folder, d)


@pytest.mark.parametrize(
    ("edit", "says"),
    [
        (
            lambda d: d.update(mjcf="servo.xml", actuation="position", joint_defaults={"kp": 40.0}),
            r"joints\[0\]\.kp: 40, but the position actuator 'left_hip_servo' of joint 'left_hip' has kp 60",
        ),
        (
            lambda d: d.update(mjcf="servo.xml", actuation="position", joint_defaults={"effort": 5.0}),
            r"joints\[0\]\.effort: is for torque_pd",
        ),
        (
            lambda d: d["observation"].__setitem__(0, {"term": "base_ang_vel", "source": "sensor:linvel"}),
            r"observation\[0\]\.source: sensor 'linvel' is not a gyro",
        ),
        (lambda d: d.update(gait={"style": "playground"}), r"gait: is the clock of a gait_phase term"),
    ],
)
def test_settings_that_would_not_act_are_refused(robot, edit, says):
    folder, d = robot
    edit(d)
    message = _error(folder, d)
    assert re.search(says, message), message


def test_the_isaac_lab_reader_keeps_its_clip_ranges_and_absolute_terms(tmp_path):
    deploy = {
        "joint_ids_map": [0, 1],
        "step_dt": 0.02,
        "stiffness": [10.0, 20.0],
        "damping": [1.0, 2.0],
        "default_joint_pos": [0.1, 0.2],
        "commands": {"base_velocity": {"ranges": {"lin_vel_x": [-0.5, 0.4], "lin_vel_y": [0, 0], "ang_vel_z": [0, 0]}}},
        "actions": {"JointPositionAction": {"clip": [[-0.3, 0.3], [-1, 1]], "scale": 0.5, "offset": None}},
        "observations": {"joint_pos": {"scale": None, "clip": None, "history_length": 1}},
    }
    path = tmp_path / "deploy.yaml"
    path.write_text(yaml.safe_dump(deploy))
    fields = read_unitree_rl_lab(str(path))
    assert [j["target_clip"] for j in fields["joints"]] == [[-0.3, 0.3], [-1.0, 1.0]]
    assert fields["observation"][0]["term"] == "joint_pos"  # Isaac Lab's absolute joint positions
    assert fields["_command_ranges"][0] == [-0.5, 0.4]
    deploy["observations"]["joint_pos"]["params"] = {"asset_cfg": {"joint_ids": [0]}}
    path.write_text(yaml.safe_dump(deploy))
    with pytest.raises(ContractError, match=r"observations\.joint_pos\.params .* write that term by hand"):
        read_unitree_rl_lab(str(path))


def test_the_targets_are_clipped_after_scale_and_offset(robot):
    """Isaac Lab's clip acts on the processed target: scale 0.25, offset 0.3, clip 0.5, raw 1.0 -> 0.5."""
    from torchrl_abs.robots.deploy_task import contract_task

    folder, d = robot
    d["joints"][0].update(action_offset=0.3, target_clip=[-0.5, 0.5], action_scale=0.25)
    c = load_contract(_write(folder, d))
    task = contract_task(c)
    task.check_model(mujoco.MjModel.from_xml_path(c.mjcf))

    class Worlds:
        num_worlds = 1

        def __init__(self):
            self.target = None

    w = Worlds()
    task._apply = lambda worlds, target, active, nstep: setattr(worlds, "target", target)
    task.advance(w, np.full((1, 6), 1.0), None)
    assert w.target[0, 0] == pytest.approx(0.5) and w.target[0, 1] == pytest.approx(1.0 * 0.25 - 0.2)


def test_a_command_outside_the_deploys_ranges_is_refused(robot, tmp_path):
    folder, _ = robot
    deploy = {
        "joint_ids_map": list(range(6)),
        "step_dt": 0.02,
        "stiffness": [40.0] * 6,
        "damping": [1.0] * 6,
        "default_joint_pos": [0.0] * 6,
        "commands": {"base_velocity": {"ranges": {"lin_vel_x": [-0.5, 0.4], "lin_vel_y": [0, 0], "ang_vel_z": [0, 0]}}},
        "actions": {"JointPositionAction": {"clip": None, "scale": 0.25, "offset": None}},
        "observations": {"base_ang_vel": {"scale": [0.2] * 3, "clip": None, "history_length": 27}},
    }
    (folder / "deploy.yaml").write_text(yaml.safe_dump(deploy))
    c = {
        "name": "lab-biped",
        "mjcf": "biped.xml",
        "policy": "history.onnx",
        "read": {"format": "unitree_rl_lab", "file": "deploy.yaml"},
    }
    assert "command[0]: 0.5 is outside the deploy's lin_vel_x range [-0.5, 0.4]" in _error(folder, c)
    contract = load_contract(_write(folder, {**c, "command": [0.4, 0.0, 0.0]}))
    assert contract.obs_size == 81 and contract.decimation == 4 and contract.first_call == "immediate"


def test_abbreviations_and_other_files_are_refused_on_the_command_line(robot, capsys):
    from torchrl_abs.cli import evaluate

    folder, d = robot
    path = str(_write(folder, d))
    assert evaluate.main(["--contr", path, "--episodes", "2"]) == 2
    assert "write --contract in full" in capsys.readouterr().err
    other = folder / "robot.contract"
    other.write_text(yaml.safe_dump(d))
    assert evaluate.main(["--contract", str(other), "--episodes", "2"]) == 2
    assert "--contract must be a contract file (.yaml or .yml)" in capsys.readouterr().err


def test_a_resumed_attack_refuses_a_robot_whose_files_changed(robot):
    """The run records the digest of the contract, its reader's file and its MJCF: a resume on an edited
    contract (another decimation, other gains) is refused, naming what changed, instead of attacking a
    different robot."""
    import json

    from torchrl_abs.cli import attack

    folder, d = robot
    d["policy"] = "forward.onnx"
    path = _write(folder, d)
    out = folder / "attack"
    argv = ["--contract", str(path), "--pop-size", "4", "--generations", "1", "--episodes", "2", "--repeats", "2"]
    assert attack.main([*argv, "--worlds", "8", "--no-render", "--out", str(out)]) == 0
    assert len(json.loads((out / "config.json").read_text())["robot_sha256"]) == 64
    _write(folder, {**d, "decimation": 8})
    with pytest.raises(ValueError, match=r"resume: robot 'inline-biped' is not the one this run started with"):
        from torchrl_abs.attack import run_attack
        from torchrl_abs.attack.config import AttackConfig

        run_attack(AttackConfig.from_dict(json.loads((out / "config.json").read_text())), out=str(out), resume=True)
