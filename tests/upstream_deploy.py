"""unitreerobotics/unitree_rl_gym's deploy/deploy_mujoco/deploy_mujoco.py, written as its script
runs the policy (viewer and sleeps left out): the oracle of the Unitree tests. Nothing of this
package is used here."""

from __future__ import annotations

import mujoco
import numpy as np
import torch


def upstream_loop(paths, control_steps, qpos=None, qvel=None, xml=None):
    """upstream's loop on the robot of ``paths`` (``xml``, ``config``, ``policy``): (obs, qpos) at
    every control step. ``qpos``/``qvel``: a start other than the MJCF's (reset noise); ``xml``:
    another scene than upstream's (an exported body)."""
    import yaml

    with open(paths["config"]) as f:
        config = yaml.load(f, Loader=yaml.FullLoader)
    kps = np.array(config["kps"], dtype=np.float32)
    kds = np.array(config["kds"], dtype=np.float32)
    default_angles = np.array(config["default_angles"], dtype=np.float32)
    cmd_scale = np.array(config["cmd_scale"], dtype=np.float32)
    cmd = np.array(config["cmd_init"], dtype=np.float32)
    num_actions, num_obs = config["num_actions"], config["num_obs"]
    action = np.zeros(num_actions, dtype=np.float32)
    target_dof_pos = default_angles.copy()
    obs = np.zeros(num_obs, dtype=np.float32)
    counter = 0
    m = mujoco.MjModel.from_xml_path(xml or paths["xml"])
    d = mujoco.MjData(m)
    m.opt.timestep = config["simulation_dt"]
    if qpos is not None:
        d.qpos[:], d.qvel[:] = qpos, qvel
    policy = torch.jit.load(paths["policy"])
    out = []
    while len(out) < control_steps:
        tau = (target_dof_pos - d.qpos[7:]) * kps + (np.zeros_like(kds) - d.qvel[6:]) * kds
        d.ctrl[:] = tau
        mujoco.mj_step(m, d)
        counter += 1
        if counter % config["control_decimation"] == 0:
            qj = (d.qpos[7:] - default_angles) * config["dof_pos_scale"]
            dqj = d.qvel[6:] * config["dof_vel_scale"]
            qw, qx, qy, qz = d.qpos[3:7]
            gravity = np.zeros(3)
            gravity[0] = 2 * (-qz * qx + qw * qy)
            gravity[1] = -2 * (qz * qy + qw * qx)
            gravity[2] = 1 - 2 * (qw * qw + qz * qz)
            omega = d.qvel[3:6] * config["ang_vel_scale"]
            period = 0.8
            count = counter * config["simulation_dt"]
            phase = count % period / period
            obs[:3] = omega
            obs[3:6] = gravity
            obs[6:9] = cmd * cmd_scale
            obs[9 : 9 + num_actions] = qj
            obs[9 + num_actions : 9 + 2 * num_actions] = dqj
            obs[9 + 2 * num_actions : 9 + 3 * num_actions] = action
            obs[9 + 3 * num_actions : 9 + 3 * num_actions + 2] = np.array(
                [np.sin(2 * np.pi * phase), np.cos(2 * np.pi * phase)]
            )
            out.append((obs.copy(), d.qpos.copy()))
            action = policy(torch.from_numpy(obs).unsqueeze(0)).detach().numpy().squeeze()
            target_dof_pos = action * config["action_scale"] + default_angles
    return out
