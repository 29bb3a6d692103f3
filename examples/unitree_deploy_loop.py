"""An attack's Unitree body in a plain MuJoCo loop, written as upstream's deploy script runs the policy.

unitreerobotics/unitree_rl_gym's ``deploy/deploy_mujoco/deploy_mujoco.py``, the viewer and the
sleeps left out, on the scene an attack exported (or re-exported from its ``result.json``): how
far does Unitree's pretrained policy walk in 20 s on that body, and when does it fall (the base
below the robot's fall height, 0.6 m for the H1 and H1-2, 0.45 m for the G1, or tilted more than
1 rad: the fall rule of this project's Unitree tasks)? No reset noise: one deterministic walk, as
upstream's script does it.

    python examples/unitree_deploy_loop.py --asset-root ~/unitree_rl_gym \\
        --result results/h1/length-eps0.05-corners/result.json
    python examples/unitree_deploy_loop.py --asset-root ~/unitree_rl_gym --robot h1-2   # the nominal scene
    python examples/unitree_deploy_loop.py --asset-root ~/unitree_rl_gym \\
        --result results/unitree-cards/h1-2-length/h1-2/card-length-eps0.05.json      # a card's strongest body

A G1 clone without its torso mesh runs with ``--missing-meshes drop`` (the two torso geoms that
use it removed, in a copy of the scene written to a temporary folder).
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile

import mujoco
import numpy as np
import torch
import yaml

from torchrl_abs.mjcf import missing_meshes, missing_meshes_error
from torchrl_abs.morphology import BodyShapeSpace
from torchrl_abs.robots import get_robot
from torchrl_abs.robots.unitree import GET_IT, UNITREE_ROBOTS, register_unitree, unitree_paths


def deploy_loop(xml: str, config_path: str, policy_path: str, seconds: float = 20.0, min_height: float = 0.6) -> dict:
    """upstream's loop on ``xml`` for ``seconds``: distance walked by the base (m) until it fell or
    the time ran out, and when it fell (s; None if it did not)."""
    with open(config_path) as f:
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
    m = mujoco.MjModel.from_xml_path(xml)
    d = mujoco.MjData(m)
    m.opt.timestep = config["simulation_dt"]
    policy = torch.jit.load(policy_path)
    start_x, counter, fell_at = float(d.qpos[0]), 0, None
    while counter * m.opt.timestep < seconds:
        tau = (target_dof_pos - d.qpos[7:]) * kps + (np.zeros_like(kds) - d.qvel[6:]) * kds
        d.ctrl[:] = tau
        mujoco.mj_step(m, d)
        counter += 1
        if counter % config["control_decimation"] == 0:
            qw, qx, qy, qz = d.qpos[3:7]
            tilt = np.arccos(np.clip(1 - 2 * (qx * qx + qy * qy), -1, 1))  # the base's z axis from vertical
            if d.qpos[2] < min_height or tilt > 1.0:
                fell_at = counter * m.opt.timestep
                break
            qj = (d.qpos[7:] - default_angles) * config["dof_pos_scale"]
            dqj = d.qvel[6:] * config["dof_vel_scale"]
            gravity = np.zeros(3)
            gravity[0] = 2 * (-qz * qx + qw * qy)
            gravity[1] = -2 * (qz * qy + qw * qx)
            gravity[2] = 1 - 2 * (qw * qw + qz * qz)
            omega = d.qvel[3:6] * config["ang_vel_scale"]
            period = 0.8
            phase = counter * config["simulation_dt"] % period / period
            obs[:3] = omega
            obs[3:6] = gravity
            obs[6:9] = cmd * cmd_scale
            obs[9 : 9 + num_actions] = qj
            obs[9 + num_actions : 9 + 2 * num_actions] = dqj
            obs[9 + 2 * num_actions : 9 + 3 * num_actions] = action
            obs[9 + 3 * num_actions : 9 + 3 * num_actions + 2] = [np.sin(2 * np.pi * phase), np.cos(2 * np.pi * phase)]
            action = policy(torch.from_numpy(obs).unsqueeze(0)).detach().numpy().squeeze()
            target_dof_pos = action * config["action_scale"] + default_angles
    return {"distance_m": float(d.qpos[0]) - start_x, "fell_at_s": fell_at, "seconds": seconds}


def main(argv: list[str] | None = None) -> dict:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--asset-root", default=os.environ.get("UNITREE_RL_GYM"), help="a unitree_rl_gym clone")
    p.add_argument("--robot", default=None, help="h1 (default), h1-2 or g1; with --result: the result's robot")
    p.add_argument(
        "--result",
        default=None,
        help="an attack's result.json, or a robustness card's JSON (its strongest body): the body is exported to a "
        "temp folder",
    )
    p.add_argument("--xml", default=None, help="a scene to run instead (e.g. an attack's adversarial_body.xml)")
    p.add_argument("--missing-meshes", default="error", choices=("error", "drop"), help="see de_attack.py")
    p.add_argument("--seconds", type=float, default=20.0, help="walk length (default: 20)")
    args = p.parse_args(argv)

    result = None
    if args.result:
        with open(args.result) as f:
            result = json.load(f)
        if "strongest" in result:  # a robustness card: its strongest body
            result = {**result, "delta_best": result["strongest"]["delta"]}
    robot = args.robot or (result["robot"] if result else "h1")
    if result and result["robot"] != robot:
        raise SystemExit(f"--robot {robot}: the result is {result['robot']}'s")
    stand_in = args.missing_meshes if not (result and result.get("robot_stand_ins")) else "drop"
    paths = unitree_paths(args.asset_root or "", robot)
    missing = missing_meshes(mujoco.MjSpec.from_file(args.xml or paths["xml"]))
    if missing and stand_in != "drop":
        raise SystemExit(str(missing_meshes_error(f"robot {robot!r}", missing, GET_IT)))
    with tempfile.TemporaryDirectory() as tmp:
        xml = args.xml or paths["xml"]
        if result or (stand_in == "drop" and not args.xml):
            register_unitree(args.asset_root, robot, missing_meshes=stand_in)
            if result or get_robot(robot).stand_ins():  # else the complete robot: upstream's own scene
                attack, eps = (result["attack"], result["eps"]) if result else ("length", 0.05)
                space = BodyShapeSpace(robot, attack, eps)
                delta = result["delta_best"] if result else [0.0] * space.dim
                xml = space.write_xml(delta, os.path.join(tmp, "body.xml"))
        out = deploy_loop(xml, paths["config"], paths["policy"], args.seconds, UNITREE_ROBOTS[robot].min_base_height)
    fell = f"fell at {out['fell_at_s']:.2f} s" if out["fell_at_s"] is not None else "did not fall"
    print(f"{robot}: walked {out['distance_m']:.2f} m in {args.seconds:g} s, {fell}")
    return out


if __name__ == "__main__":
    main()
