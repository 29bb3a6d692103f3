"""Oracle loops for the six third-party ONNX walking policies of ``/work/shared/third_party``
(issue #49 item 6): plain MuJoCo + numpy + onnxruntime, one loop per policy, each transcribed from
upstream's own deploy/sim2sim script or deploy config, so that the project's environment can be
compared against them bit for bit (or to 1e-6). Nothing of ``torchrl_abs`` is imported here.

Every choice cites the upstream line it comes from. ``<folder>/upstream_config/<file>:<line>`` is
the verbatim copy in the third-party folder; ``unitree_rl_lab@e72a072:<path>:<line>`` and
``unitree_mujoco@c598f10:<path>:<line>`` are files of those repositories at the pinned commits of
``SOURCE.txt`` that are not in the folder (the C++ deploy runtime and the simulator bridge).

Conventions shared by all loops (the contract the project's env must reproduce):

- ``run_<name>(folder, seconds=20.0, command=(0.5, 0.0, 0.0))`` returns a dict with
  ``obs`` (T, obs_dim) float32 exactly as fed to the policy, ``actions`` (T, n) float32 exactly as
  the policy returned them, ``qpos`` (T, nq) float64 after each control step (i.e. after the
  physics steps that follow the policy call, right before the next one), ``qpos0`` (the initial
  state), ``distance`` (base x displacement qpos[-1, 0] - qpos0[0], m), ``min_base_z`` (over
  ``qpos0`` and every recorded qpos), ``physics_dt``, ``decimation``, ``default_angles`` and the
  other constants used.
- ``T = round(seconds / control_dt)``: the command is held from the first control step.
"""

from __future__ import annotations

import os
from pathlib import Path

import mujoco
import numpy as np
import onnxruntime as rt
import yaml

THIRD_PARTY_ENV = "TORCHRL_ABS_THIRD_PARTY"
DEFAULT_THIRD_PARTY = "/work/shared/third_party"

# The distances of /work/shared/third_party/README.md ("walks in 20 s", command 0.5 m/s forward).
README_DISTANCES = {
    "unitree_rl_lab_g1": 9.45,
    "unitree_rl_mjlab_g1": 8.37,
    "mujoco_playground_g1": 11.71,
    "mujoco_playground_go1": 9.86,
    "mujoco_playground_t1": 7.88,
    "mujoco_playground_berkeley_humanoid": 8.44,
}

# Each loop's folder relative to the third-party root.
FOLDERS = {
    "unitree_rl_lab_g1": "unitree_rl_lab_g1",
    "unitree_rl_mjlab_g1": "unitree_rl_mjlab_g1",
    "mujoco_playground_g1": "mujoco_playground/g1",
    "mujoco_playground_go1": "mujoco_playground/go1",
    "mujoco_playground_t1": "mujoco_playground/t1",
    "mujoco_playground_berkeley_humanoid": "mujoco_playground/berkeley_humanoid",
}


# What each loop reads from its folder (a folder lacking one of them is "absent").
REQUIRED_FILES = {
    "unitree_rl_lab_g1": ("scene_29dof.xml", "g1_29dof.xml", "policy.onnx", "upstream_config/deploy.yaml"),
    "unitree_rl_mjlab_g1": (
        "g1_mjlab_scene.xml",
        "policy.onnx",
        "policy.onnx.data",
        "upstream_config/deploy.yaml",
    ),
    "mujoco_playground_g1": ("scene_flat.xml", "g1_policy.onnx"),
    "mujoco_playground_go1": ("scene_flat.xml", "go1_policy.onnx"),
    "mujoco_playground_t1": ("scene_flat.xml", "t1_policy.onnx"),
    "mujoco_playground_berkeley_humanoid": ("scene_flat.xml", "bh_policy.onnx"),
}


def third_party_root() -> Path:
    """``$TORCHRL_ABS_THIRD_PARTY`` when set, else the workplace's ``shared/third_party`` beside the
    checkout (the pattern of tests/conftest.py's ``unitree_root``), which is
    ``/work/shared/third_party`` for the checkout /work/main. The folder may not exist."""
    env = os.environ.get(THIRD_PARTY_ENV)
    if env:
        return Path(env)
    beside = Path(__file__).resolve().parents[1].parent / "shared" / "third_party"
    return beside if beside.is_dir() else Path(DEFAULT_THIRD_PARTY)


def missing_files(name, root=None) -> list[str]:
    """The files loop ``name`` needs that its folder under ``root`` lacks (empty: it can run)."""
    folder = Path(root or third_party_root()) / FOLDERS[name]
    return [f for f in REQUIRED_FILES[name] if not (folder / f).is_file()]


def _session(path) -> rt.InferenceSession:
    # Upstream: rt.InferenceSession(policy_path, providers=["CPUExecutionProvider"])
    # (play_*_joystick.py:46-48) / Ort::Session with ORT_ENABLE_EXTENDED
    # (unitree_rl_lab@e72a072:deploy/include/isaaclab/algorithms/algorithms.h:33-36). One intra-op
    # thread here so that a run does not depend on the machine's core count.
    opts = rt.SessionOptions()
    opts.intra_op_num_threads = 1
    opts.inter_op_num_threads = 1
    return rt.InferenceSession(str(path), sess_options=opts, providers=["CPUExecutionProvider"])


def _projected_gravity(quat_wxyz) -> np.ndarray:
    """``quat.conjugate() * (0, 0, -1)``: the gravity direction in the base frame
    (unitree_rl_lab@e72a072:deploy/include/unitree_articulation.h:26-33, GRAVITY_VEC_W of
    articulation.h:14; mjlab's projected_gravity = quat_apply_inverse(root_quat_w, (0, 0, -1)))."""
    mat = np.zeros(9)
    mujoco.mju_quat2Mat(mat, np.asarray(quat_wxyz, dtype=np.float64))
    return mat.reshape(3, 3).T @ np.array([0.0, 0.0, -1.0])


def _summary(obs, actions, qpos, qpos0, **constants) -> dict:
    qpos = np.asarray(qpos)
    return {
        "obs": np.asarray(obs, dtype=np.float32),
        "actions": np.asarray(actions, dtype=np.float32),
        "qpos": qpos,
        "qpos0": qpos0,
        "distance": float(qpos[-1, 0] - qpos0[0]),
        "min_base_z": float(min(qpos0[2], qpos[:, 2].min())),
        **constants,
    }


# ------------------------------------------------------------------------------------------------
# unitree_rl_lab / unitree_rl_mjlab: deploy.yaml read by the C++ runtime of unitree_rl_lab/deploy
# ------------------------------------------------------------------------------------------------


class DeployYamlLoader(yaml.SafeLoader):
    """``yaml.SafeLoader`` that also knows the one Python tag of unitree_rl_lab's deploy.yaml
    (``joint_ids: !!python/object/apply:builtins.slice [null, null, null]``), built as a ``slice``.
    Nothing else beyond the safe schema is constructed."""


DeployYamlLoader.add_constructor(
    "tag:yaml.org,2002:python/object/apply:builtins.slice",
    lambda loader, node: slice(*loader.construct_sequence(node)),
)


def load_deploy_yaml(path) -> dict:
    with open(path) as f:
        return yaml.load(f, Loader=DeployYamlLoader)  # a SafeLoader subclass: safe


class _ObservationTerm:
    """``isaaclab::ObservationTermCfg`` (unitree_rl_lab@e72a072:deploy/include/isaaclab/manager/
    manager_term_cfg.h:15-62): a deque of the last ``history_length`` values; ``reset`` fills it with
    copies of one value (:21-27); ``get`` returns oldest first, each element clipped to
    ``clip = [lo, hi]`` then multiplied by ``scale[j]`` (:40-58)."""

    def __init__(self, func, cfg):
        self.func = func
        self.history_length = int(cfg.get("history_length", 1))  # observation_manager.h:66
        self.scale = None if cfg.get("scale") is None else np.asarray(cfg["scale"], dtype=np.float32)
        self.clip = None if cfg.get("clip") is None else np.asarray(cfg["clip"], dtype=np.float32)
        self.buff = []

    def reset(self, obs):
        for _ in range(self.history_length):
            self.add(obs)

    def add(self, obs):
        self.buff.append(np.asarray(obs, dtype=np.float32))
        if len(self.buff) > self.history_length:
            self.buff.pop(0)

    def get(self) -> np.ndarray:
        out = []
        for obs_i in self.buff:
            obs_i = obs_i.copy()
            if self.clip is not None:
                obs_i = np.clip(obs_i, self.clip[0], self.clip[1])
            if self.scale is not None:
                obs_i = obs_i * self.scale
            out.append(obs_i)
        return np.concatenate(out).astype(np.float32)


class _IsaacLabDeployEnv:
    """``isaaclab::ManagerBasedRLEnv`` of unitree_rl_lab's deploy (manager_based_rl_env.h) driven
    synchronously: ``step()`` = robot->update(); obs = observation_manager->compute();
    action = alg->act(obs); action_manager->process_action(action) (:57-63).

    ``state()`` plays ``unitree::BaseArticulation::update`` (unitree_articulation.h:20-40): IMU
    gyroscope and quaternion, joint q/dq read as ``motor_state[joint_ids_map[i]]`` (policy order).
    Here the IMU is the pelvis (its site sits at the pelvis origin without rotation), read from the
    current qpos/qvel: the gyroscope is qvel[3:6] (free-joint angular velocity, base frame), the
    quaternion qpos[3:7]; q/dq are the current qpos/qvel of the motor joints."""

    def __init__(self, cfg, model, data, command):
        self.cfg = cfg
        self.model, self.data = model, data
        self.step_dt = float(cfg["step_dt"])  # manager_based_rl_env.h:25
        self.joint_ids_map = np.asarray(cfg["joint_ids_map"], dtype=np.int64)  # :26
        self.default_joint_pos = np.asarray(cfg["default_joint_pos"], dtype=np.float32)  # :31-33
        self.stiffness = np.asarray(cfg["stiffness"], dtype=np.float32)  # :35-36, SDK order
        self.damping = np.asarray(cfg["damping"], dtype=np.float32)
        # Motor i (SDK order) = actuator i of the MJCF: unitree_mujoco's bridge writes ctrl[i] from
        # motor_cmd[i] and reads motor_state[i] from sensordata[i] (jointpos sensor of actuator i),
        # unitree_mujoco@c598f10:simulate/src/unitree_sdk2_bridge.h:181-194.
        jnt = model.actuator_trnid[:, 0]
        self.motor_qadr = model.jnt_qposadr[jnt]
        self.motor_vadr = model.jnt_dofadr[jnt]
        self.command = np.asarray(command, dtype=np.float32)
        act = cfg["actions"]["JointPositionAction"]  # the only action term (deploy.yaml)
        self.action_scale = np.asarray(act["scale"], dtype=np.float32)  # joint_actions.h:27
        self.action_offset = np.asarray(act["offset"], dtype=np.float32)  # :28
        self.action_clip = None if act.get("clip") is None else np.asarray(act["clip"], np.float32)
        n = len(self.joint_ids_map)
        self.action = np.zeros(n, dtype=np.float32)  # action_manager.h:49
        self.processed_actions = np.zeros(n, dtype=np.float32)  # joint_actions.h:25
        funcs = {
            "base_ang_vel": self._base_ang_vel,
            "projected_gravity": self._projected_gravity,
            "velocity_commands": self._velocity_commands,
            "joint_pos_rel": self._joint_pos_rel,
            "joint_vel_rel": self._joint_vel_rel,
            "last_action": self._last_action,
        }
        # Terms in file order (observation_manager.h:61-82 iterates the yaml map in order).
        self.terms = [_ObservationTerm(funcs[name], c) for name, c in cfg["observations"].items()]
        self.update()
        for term in self.terms:  # _prapare_terms: term_cfg.reset(term_cfg.func(env)) (:73-74)
            term.reset(term.func())

    # robot->update() (unitree_articulation.h:20-40)
    def update(self):
        d = self.data
        self.root_ang_vel_b = np.asarray(d.qvel[3:6], dtype=np.float32)
        self.projected_gravity_b = _projected_gravity(d.qpos[3:7]).astype(np.float32)
        self.joint_pos = np.asarray(d.qpos[self.motor_qadr[self.joint_ids_map]], dtype=np.float32)
        self.joint_vel = np.asarray(d.qvel[self.motor_vadr[self.joint_ids_map]], dtype=np.float32)

    # observations.h
    def _base_ang_vel(self):  # :13-18 root_ang_vel_b
        return self.root_ang_vel_b.copy()

    def _projected_gravity(self):  # :20-25
        return self.projected_gravity_b.copy()

    def _velocity_commands(self):  # :64-77: joystick (ly, -lx, -rx) clamped to commands ranges
        r = self.cfg["commands"]["base_velocity"]["ranges"]
        c = self.command
        return np.array(
            [
                np.clip(c[0], r["lin_vel_x"][0], r["lin_vel_x"][1]),
                np.clip(c[1], r["lin_vel_y"][0], r["lin_vel_y"][1]),
                np.clip(c[2], r["ang_vel_z"][0], r["ang_vel_z"][1]),
            ],
            dtype=np.float32,
        )

    def _joint_pos_rel(self):  # :27-50 (no asset_cfg.joint_ids in these yamls)
        return self.joint_pos - self.default_joint_pos

    def _joint_vel_rel(self):  # :52-57: joint_vel as is (no default subtracted)
        return self.joint_vel.copy()

    def _last_action(self):  # :59-63: action_manager->action(), the raw policy output
        return self.action.copy()

    def reset(self):  # manager_based_rl_env.h:48-54
        self.action = np.zeros_like(self.action)
        for term in self.terms:  # observation_manager.h:37-43
            term.reset(term.func())

    def compute(self):  # observation_manager.h:45-55
        out = []
        for term in self.terms:
            term.add(term.func())
            out.append(term.get())
        return np.concatenate(out).astype(np.float32)

    def process_action(self, action):  # action_manager.h:75-85 + joint_actions.h:37-51
        self.action = np.asarray(action, dtype=np.float32).copy()
        p = self.action * self.action_scale + self.action_offset
        if self.action_clip is not None:
            p = np.clip(p, self.action_clip[:, 0], self.action_clip[:, 1])
        self.processed_actions = p.astype(np.float32)

    def motor_targets(self) -> np.ndarray:
        """State_RLBase::run (deploy/robots/g1/src/State_RLBase.cpp:20-26):
        motor_cmd[joint_ids_map[i]].q = processed_actions[i] (SDK order out)."""
        q = np.zeros(len(self.joint_ids_map), dtype=np.float32)
        q[self.joint_ids_map] = self.processed_actions
        return q


def run_unitree_rl_lab_g1(folder, seconds=20.0, command=(0.5, 0.0, 0.0), xml=None) -> dict:
    """unitree_rl_lab's G1-29dof velocity policy (Isaac Lab export) on unitree_mujoco's G1.

    - MJCF ``scene_29dof.xml`` (unitree_mujoco, ``<motor>`` actuators in SDK order, no ``<option>``:
      MuJoCo's default timestep 0.002 s, which unitree_mujoco's C++ simulator keeps; the README's
      sim2sim, unitree_rl_lab@e72a072:README.md:85-107).
    - policy every ``step_dt`` = 0.02 s (deploy.yaml:3, State_RLBase.h:27-44): decimation 10.
    - obs (480) = 6 terms in deploy.yaml order, each ``history_length`` 5 oldest-first, term-major:
      base_ang_vel*0.2 (3), projected_gravity (3), velocity_commands (3, clamped to the yaml's
      ranges), joint_pos - default (29), joint_vel*0.05 (29), last raw action (29), all in policy
      (Isaac Lab) order = SDK index ``joint_ids_map[i]``.
    - at entry: kp/kd = stiffness/damping (SDK order, State_RLBase.h:14-22), env->reset() fills
      every history with the current value (manager_based_rl_env.h:48-54).
    - action: q_des[joint_ids_map[i]] = a[i]*0.25 + offset[i] (no clip) held for the 10 physics
      steps; torque PD at every physics step, ctrl[i] = kp[i]*(q_des[i] - q[i]) + kd[i]*(0 - dq[i])
      (unitree_sdk2_bridge.h:181-186), clamped by the motors' ctrlrange (MJCF).
      Upstream's bridge reads q/dq from ``sensordata`` (one physics step old after mj_step) in its
      own thread; here the current qpos/qvel are used, synchronously.
    - start: the MJCF's qpos0 (pelvis at 0.793 m, upright) with the joints at default_joint_pos,
      zero velocity (the pose FixStand ends in, config.yaml FSM.FixStand.qs, without the stand-up
      phase or elastic band).
    """
    folder = Path(folder)
    cfg = load_deploy_yaml(folder / "upstream_config" / "deploy.yaml")
    model = mujoco.MjModel.from_xml_path(str(xml or folder / "scene_29dof.xml"))
    data = mujoco.MjData(model)
    physics_dt = float(model.opt.timestep)
    decimation = round(cfg["step_dt"] / physics_dt)
    env = _IsaacLabDeployEnv(cfg, model, data, command)
    # Initial state: default pose.
    default_sdk = np.zeros(model.nu)
    default_sdk[env.joint_ids_map] = env.default_joint_pos
    data.qpos[env.motor_qadr] = default_sdk
    data.qvel[:] = 0.0
    mujoco.mj_forward(model, data)
    qpos0 = data.qpos.copy()
    env.update()
    env.reset()
    policy = _session(folder / "policy.onnx")
    kp = env.stiffness.astype(np.float64)
    kd = env.damping.astype(np.float64)
    steps = round(seconds / env.step_dt)
    obs_log, act_log, qpos_log = [], [], []
    for _ in range(steps):
        env.update()
        obs = env.compute()
        action = policy.run(["actions"], {"obs": obs.reshape(1, -1)})[0][0]
        env.process_action(action)
        q_des = env.motor_targets().astype(np.float64)
        for _ in range(decimation):
            q = data.qpos[env.motor_qadr]
            dq = data.qvel[env.motor_vadr]
            data.ctrl[:] = kp * (q_des - q) + kd * (0.0 - dq)
            mujoco.mj_step(model, data)
        obs_log.append(obs)
        act_log.append(action)
        qpos_log.append(data.qpos.copy())
    return _summary(
        obs_log,
        act_log,
        qpos_log,
        qpos0,
        physics_dt=physics_dt,
        decimation=decimation,
        control_dt=env.step_dt,
        default_angles=env.default_joint_pos.copy(),
        joint_ids_map=env.joint_ids_map.copy(),
        action_scale=env.action_scale.copy(),
        kp=env.stiffness.copy(),
        kd=env.damping.copy(),
        actuation="torque PD every physics step (motor actuators)",
    )


def run_unitree_rl_mjlab_g1(folder, seconds=20.0, command=(0.5, 0.0, 0.0), xml=None) -> dict:
    """unitree_rl_mjlab's G1 velocity policy (mjlab export) on mjlab's own scene.

    - MJCF ``g1_mjlab_scene.xml`` (built by build_scene.py as mjlab builds it at run time):
      ``<position>``-type actuators (kp = armature*(2*pi*10)^2, kd = 4*armature*(2*pi*10), force
      limited to the motor's effort) in joint order, timestep 0.005 s, implicitfast
      (velocity_env_cfg.py:341-347, g1_constants.py:115-191, build_scene.py).
    - policy every ``step_dt`` = 0.02 s (deploy.yaml:2): decimation 4 (velocity_env_cfg.py:349).
    - obs (96) = base_ang_vel (3), projected_gravity (3), velocity_commands (3, clamped),
      joint_pos - default (29), joint_vel (29), last raw action (29), scales 1, history 1
      (deploy.yaml:24-57, velocity_env_cfg.py:36-62), policy order = joint order (joint_ids_map is
      the identity).
    - action: ctrl[joint_ids_map[i]] = a[i]*scale[i] + offset[i] (deploy.yaml:17-23,
      G1_ACTION_SCALE = 0.25*effort/stiffness, g1_constants.py:288-295), written once per control
      step: the position actuators are the PD. deploy.yaml's stiffness/damping are these kp/kd
      rounded to 0.1 and are not used here.
    - start: the scene's ``home`` keyframe (HOME_KEYFRAME, g1_constants.py:193-205, pelvis 0.78 m),
      which is default_joint_pos.
    """
    folder = Path(folder)
    cfg = load_deploy_yaml(folder / "upstream_config" / "deploy.yaml")
    model = mujoco.MjModel.from_xml_path(str(xml or folder / "g1_mjlab_scene.xml"))
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.keyframe("home").id)
    mujoco.mj_forward(model, data)
    qpos0 = data.qpos.copy()
    physics_dt = float(model.opt.timestep)
    decimation = round(cfg["step_dt"] / physics_dt)
    env = _IsaacLabDeployEnv(cfg, model, data, command)
    env.update()
    env.reset()
    policy = _session(folder / "policy.onnx")
    steps = round(seconds / env.step_dt)
    obs_log, act_log, qpos_log = [], [], []
    for _ in range(steps):
        env.update()
        obs = env.compute()
        action = policy.run(["actions"], {"obs": obs.reshape(1, -1)})[0][0]
        env.process_action(action)
        data.ctrl[:] = env.motor_targets().astype(np.float64)
        for _ in range(decimation):
            mujoco.mj_step(model, data)
        obs_log.append(obs)
        act_log.append(action)
        qpos_log.append(data.qpos.copy())
    return _summary(
        obs_log,
        act_log,
        qpos_log,
        qpos0,
        physics_dt=physics_dt,
        decimation=decimation,
        control_dt=env.step_dt,
        default_angles=env.default_joint_pos.copy(),
        joint_ids_map=env.joint_ids_map.copy(),
        action_scale=env.action_scale.copy(),
        kp=model.actuator_gainprm[:, 0].copy(),
        kd=-model.actuator_biasprm[:, 2].copy(),
        actuation="position actuators (ctrl = target, once per control step)",
    )


# ------------------------------------------------------------------------------------------------
# MuJoCo Playground: mujoco_playground/experimental/sim2sim/play_*_joystick.py
# ------------------------------------------------------------------------------------------------

# Per robot: what its play script sets (line numbers of <folder>/upstream_config/play_*_joystick.py).
PLAYGROUND = {
    "g1": dict(
        script="play_g1_joystick.py",
        policy="g1_policy.onnx",  # :117
        reset_key=1,  # :109 mj_resetDataKeyframe(model, data, 1) = "knees_bent"
        default_key="knees_bent",  # :118
        ctrl_dt=0.02,  # :111
        sim_dt=0.002,  # :112
        action_scale=0.5,  # :121
        linvel="local_linvel_pelvis",  # :68
        gyro="gyro_pelvis",  # :69
        imu_site="imu_in_pelvis",  # :70
        variant="biped",
    ),
    "go1": dict(
        script="play_go1_joystick.py",
        policy="go1_policy.onnx",  # :107
        reset_key=0,  # :99
        default_key="home",  # :108
        ctrl_dt=0.02,  # :101
        sim_dt=0.004,  # :102
        action_scale=0.5,  # :110
        linvel="local_linvel",  # :63
        gyro="gyro",  # :64
        imu_site="imu",  # :65
        variant="go1",
    ),
    "t1": dict(
        script="play_t1_joystick.py",
        policy="t1_policy.onnx",  # :122
        reset_key=0,  # :114
        default_key="home",  # :123
        ctrl_dt=0.02,  # :116
        sim_dt=0.002,  # :117
        action_scale=1.0,  # :126
        linvel="local_linvel",  # :70
        gyro="gyro",  # :71
        imu_site="imu",  # :72
        variant="t1",
    ),
    "berkeley_humanoid": dict(
        script="play_bh_joystick.py",
        policy="bh_policy.onnx",  # :117
        # :109 resets to keyframe 1, which the flat scene does not have (its only key is "home"):
        # key 0 is used (the third-party README says so).
        reset_key=0,
        default_key="home",  # :118
        ctrl_dt=0.02,  # :111
        sim_dt=0.002,  # :112
        action_scale=0.5,  # :121
        linvel="local_linvel",  # :68
        gyro="gyro",  # :69
        imu_site="imu",  # :70
        variant="biped",
    ),
}


class PlaygroundController:
    """``OnnxController`` of play_*_joystick.py, with the Gamepad replaced by a fixed command.

    The Gamepad's ``get_command()`` returns (vx, vy, wz) already in m/s and rad/s (the stick value
    times vel_scale_*, gamepad_reader.py:27-31, 91-98, 100-101): the observation takes the command
    in physical units, so the fixed command goes in unscaled.

    ``get_control`` is the function upstream registers with ``mujoco.set_mjcb_control``: MuJoCo calls
    it once per mj_step, after the position and velocity stages (sensors and site_xmat are those of
    the current state) and before actuation, so the ctrl it writes acts in that same step.
    """

    def __init__(self, model, robot, policy_path, command, qvel_writeback=True):
        spec = PLAYGROUND[robot]
        # T1 only: upstream's in-place zeroing of the head's qvel (True), or the observation's only
        self.qvel_writeback = qvel_writeback
        self.variant = spec["variant"]
        self._output_names = ["continuous_actions"]  # :45
        self._policy = _session(policy_path)
        self._action_scale = spec["action_scale"]
        self._default_angles = np.array(model.keyframe(spec["default_key"]).qpos[7:])
        self._last_action = np.zeros_like(self._default_angles, dtype=np.float32)  # :52
        self._counter = 0  # :54
        self._n_substeps = round(spec["ctrl_dt"] / spec["sim_dt"])  # play script :113 int(round(ctrl_dt / sim_dt))
        # Bipeds only (play_g1_joystick.py:57-59): two-foot phase, 1.5 Hz.
        self._phase = np.array([0.0, np.pi])
        self._gait_freq = 1.5
        self._phase_dt = 2 * np.pi * self._gait_freq * spec["ctrl_dt"]
        self._command = np.array(command, dtype=np.float64)  # Gamepad.get_command() is float64
        self._linvel, self._gyro, self._imu = spec["linvel"], spec["gyro"], spec["imu_site"]
        self.obs_log, self.action_log, self.calls_at = [], [], []

    def get_command(self):
        return self._command.copy()

    def get_obs(self, model, data) -> np.ndarray:
        linvel = data.sensor(self._linvel).data
        gyro = data.sensor(self._gyro).data
        imu_xmat = data.site_xmat[model.site(self._imu).id].reshape(3, 3)
        gravity = imu_xmat.T @ np.array([0, 0, -1])
        joint_angles = data.qpos[7:] - self._default_angles
        joint_velocities = data.qvel[6:]  # a view of data.qvel (see the T1 branch)
        if self.variant == "go1":  # play_go1_joystick.py:62-78: no phase, command last
            obs = np.hstack(
                [
                    linvel,
                    gyro,
                    gravity,
                    joint_angles,
                    joint_velocities,
                    self._last_action,
                    self.get_command(),
                ]
            )
            return obs.astype(np.float32)
        if self.variant == "t1":  # play_t1_joystick.py:69-91
            command = self.get_command()
            ph = self._phase if np.linalg.norm(command) >= 0.01 else np.ones(2) * np.pi
            phase = np.concatenate([np.cos(ph), np.sin(ph)])
            joint_angles[:2] *= 0.0
            # In place on the view: this zeroes the two head joints' velocities in data.qvel itself
            # at every policy call (upstream does exactly this; it changes the simulation).
            if not self.qvel_writeback:  # the observation's entries only, not the simulation's
                joint_velocities = joint_velocities.copy()
            joint_velocities[:2] *= 0.0
        else:  # play_g1_joystick.py / play_bh_joystick.py:67-86
            phase = np.concatenate([np.cos(self._phase), np.sin(self._phase)])
            command = self.get_command()
        obs = np.hstack(
            [
                linvel,
                gyro,
                gravity,
                command,
                joint_angles,
                joint_velocities,
                self._last_action,
                phase,
            ]
        )
        return obs.astype(np.float32)

    def get_control(self, model, data) -> None:  # play_g1_joystick.py:88-97 (go1 :80-87)
        self._counter += 1
        if self._counter % self._n_substeps == 0:
            obs = self.get_obs(model, data)
            onnx_input = {"obs": obs.reshape(1, -1)}
            onnx_pred = self._policy.run(self._output_names, onnx_input)[0][0]
            self._last_action = onnx_pred.copy()
            data.ctrl[:] = onnx_pred * self._action_scale + self._default_angles
            if self.variant != "go1":
                phase_tp1 = self._phase + self._phase_dt
                self._phase = np.fmod(phase_tp1 + np.pi, 2 * np.pi) - np.pi
            self.obs_log.append(obs)
            self.action_log.append(onnx_pred.copy())
            self.calls_at.append(self._counter)


def playground_setup(folder, robot, command=(0.5, 0.0, 0.0), qvel_writeback=True, xml=None):
    """``load_callback`` of the play script (:101-129) on the folder's ``scene_flat.xml``: model,
    data reset to the script's keyframe (its ctrl = the default angles), timestep = sim_dt, and the
    controller (not registered anywhere)."""
    folder = Path(folder)
    spec = PLAYGROUND[robot]
    model = mujoco.MjModel.from_xml_path(str(xml or folder / "scene_flat.xml"))
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, spec["reset_key"])
    model.opt.timestep = spec["sim_dt"]
    controller = PlaygroundController(model, robot, folder / spec["policy"], command, qvel_writeback)
    return model, data, controller


def playground_physics_step(model, data, controller) -> None:
    """One ``mj_step`` with ``controller.get_control`` as the control callback, without the global
    callback: mj_step1 (position, velocity, their sensors), the callback, mj_step2 (actuation,
    acceleration, constraints, integration). Bit for bit what mj_step does with
    ``mujoco.set_mjcb_control(controller.get_control)`` (see the test)."""
    mujoco.mj_step1(model, data)
    controller.get_control(model, data)
    mujoco.mj_step2(model, data)


def _run_playground(folder, robot, seconds, command, qvel_writeback=True, xml=None) -> dict:
    if mujoco.get_mjcb_control() is not None:  # mj_step1 would call it too
        raise RuntimeError("a global mjcb_control is set; clear it with mujoco.set_mjcb_control(None)")
    model, data, controller = playground_setup(folder, robot, command, qvel_writeback, xml)
    spec = PLAYGROUND[robot]
    n = controller._n_substeps
    qpos0 = data.qpos.copy()
    calls = round(seconds / spec["ctrl_dt"])
    # Physics step k (k = 1, 2, ...) calls the policy when k % n == 0: the first n - 1 steps run on
    # the keyframe's ctrl (the default angles); qpos[t] is recorded after the n steps that follow
    # the t-th policy call, i.e. at the state the next call observes.
    qpos_log = []
    for k in range(1, (calls + 1) * n):
        playground_physics_step(model, data, controller)
        if k >= 2 * n - 1 and (k + 1) % n == 0:
            qpos_log.append(data.qpos.copy())
    assert len(qpos_log) == calls == len(controller.obs_log)
    return _summary(
        controller.obs_log,
        controller.action_log,
        qpos_log,
        qpos0,
        physics_dt=spec["sim_dt"],
        decimation=n,
        control_dt=spec["ctrl_dt"],
        pre_roll_steps=n - 1,
        default_angles=controller._default_angles.copy(),
        action_scale=spec["action_scale"],
        reset_key=spec["reset_key"],
        kp=model.actuator_gainprm[:, 0].copy(),
        kd=-model.actuator_biasprm[:, 2].copy(),
        actuation="position actuators; ctrl set inside the control callback",
    )


def run_mujoco_playground_g1(folder, seconds=20.0, command=(0.5, 0.0, 0.0), xml=None) -> dict:
    """Playground G1 (play_g1_joystick.py): sim_dt 0.002, ctrl_dt 0.02 (10 substeps), reset to
    ``knees_bent``; obs (103) = local linvel (pelvis velocimeter), gyro, gravity (imu site), command,
    q - q0, dq, last action, cos/sin of the 2-foot phase (1.5 Hz); ctrl = a*0.5 + q0."""
    return _run_playground(folder, "g1", seconds, command, xml=xml)


def run_mujoco_playground_go1(folder, seconds=20.0, command=(0.5, 0.0, 0.0), xml=None) -> dict:
    """Playground Go1 (play_go1_joystick.py): sim_dt 0.004, ctrl_dt 0.02 (5 substeps), key 0
    (``home``); obs (48) = linvel, gyro, gravity, q - q0, dq, last action, command (last, no
    phase); ctrl = a*0.5 + q0. Upstream plays it on the rough scene; this is the flat one."""
    return _run_playground(folder, "go1", seconds, command, xml=xml)


def run_mujoco_playground_t1(folder, seconds=20.0, command=(0.5, 0.0, 0.0), qvel_writeback=True, xml=None) -> dict:
    """Playground Booster T1 (play_t1_joystick.py): sim_dt 0.002, ctrl_dt 0.02, key 0 (``home``);
    obs (85) as the G1's with the two head joints' q - q0 and dq zeroed (and their qvel zeroed in
    the simulation), phase forced to pi when |command| < 0.01; ctrl = a*1.0 + q0."""
    return _run_playground(folder, "t1", seconds, command, qvel_writeback, xml)


def run_mujoco_playground_berkeley_humanoid(folder, seconds=20.0, command=(0.5, 0.0, 0.0), xml=None) -> dict:
    """Playground Berkeley Humanoid (play_bh_joystick.py): sim_dt 0.002, ctrl_dt 0.02, key 0
    (upstream's key 1 does not exist in the flat scene); obs (52) as the G1's; ctrl = a*0.5 + q0."""
    return _run_playground(folder, "berkeley_humanoid", seconds, command, xml=xml)


LOOPS = {
    "unitree_rl_lab_g1": run_unitree_rl_lab_g1,
    "unitree_rl_mjlab_g1": run_unitree_rl_mjlab_g1,
    "mujoco_playground_g1": run_mujoco_playground_g1,
    "mujoco_playground_go1": run_mujoco_playground_go1,
    "mujoco_playground_t1": run_mujoco_playground_t1,
    "mujoco_playground_berkeley_humanoid": run_mujoco_playground_berkeley_humanoid,
}
