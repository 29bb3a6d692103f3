"""Env steps per second of the ways to run many closed-loop episodes, side by side, in one run.

    python benchmarks/throughput.py --robots walker2d ant humanoid --seconds 5 --json throughput.json

Per robot, each path runs for ``--seconds`` with an MLP policy (obs -> 64 -> 64 -> act, tanh)
evaluated on the whole batch every step (except the physics limit), on distinct bodies
(random length perturbations at eps = 0.05), resetting finished episodes:

  physics_limit     mujoco.batch.Batch, mj_step only (no policy, no observation), all cores
  batched           torchrl_abs MultiBodyEnv, B = 256 and B = 700 worlds
  gym_single        one Gymnasium env, the policy called per step (the paper's method)
  gym_sync/async    Gymnasium SyncVectorEnv / AsyncVectorEnv, 2 and 8 envs (best reported)
  torchrl_parallel  TorchRL ParallelEnv of GymEnv, 2 and 8 workers (best reported)
  envpool           EnvPool, if it is installed here or in --envpool-python's venv (optional)

An env step is frame_skip physics steps. The machine is shared and noisy: read the ratios.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

import numpy as np
import torch
from torch import nn

GYM_IDS = {"walker2d": "Walker2d-v5", "ant": "Ant-v5", "humanoid": "Humanoid-v5"}
ENVPOOL_IDS = {"walker2d": "Walker2d-v4", "ant": "Ant-v4", "humanoid": "Humanoid-v4"}


def mlp(obs_dim: int, act_dim: int) -> nn.Module:
    torch.manual_seed(0)
    return nn.Sequential(nn.Linear(obs_dim, 64), nn.Tanh(), nn.Linear(64, 64), nn.Tanh(), nn.Linear(64, act_dim))


def _timed(step, seconds: float, steps_per_call: int, warmup: int = 3) -> float:
    for _ in range(warmup):
        step()
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        step()
        n += steps_per_call
    return n / (time.perf_counter() - t0)


def physics_limit(robot: str, models, seconds: float) -> float:
    import mujoco.batch

    from torchrl_abs.envs import get_task

    task = get_task(robot)
    B = len(models)
    batch = mujoco.batch.Batch(models[0], B, nthread=0, persistent=True)
    batch.set_models(models)
    state = {"qpos": batch.bind("qpos"), "qvel": batch.bind("qvel")}
    ctrl = batch.bind("ctrl")
    rng = np.random.default_rng(0)
    z_range = np.tile(task.healthy_z_range, (B, 1))

    def step():
        ctrl[:] = rng.uniform(-0.4, 0.4, size=ctrl.shape)
        batch.step(nstep=task.frame_skip)
        fallen = np.flatnonzero(~task.healthy(state, z_range))  # Gymnasium's termination rule
        if len(fallen):
            batch.reset(fallen)

    return _timed(step, seconds, B)


def batched(robot: str, deltas: np.ndarray, seconds: float, threads: int | None) -> float:
    from torchrl_abs.envs import MultiBodyEnv

    B = len(deltas)
    env = MultiBodyEnv(robot, num_worlds=B, eps=0.05, seed=0, num_threads=threads)
    policy = mlp(env.obs_dim, env.nu)
    td = env.reset(env.reset_with_delta(torch.as_tensor(deltas)))
    state = {"td": td}

    @torch.no_grad()
    def step():
        td = state["td"]
        td["action"] = torch.tanh(policy(td["observation"])) * 0.4
        _, state["td"] = env.step_and_maybe_reset(td)

    try:
        return _timed(step, seconds, B)
    finally:
        env.close()


def gym_single(robot: str, seconds: float) -> float:
    import gymnasium

    env = gymnasium.make(GYM_IDS[robot])
    policy = mlp(env.observation_space.shape[0], env.action_space.shape[0])
    obs, _ = env.reset(seed=0)
    state = {"obs": obs}

    @torch.no_grad()
    def step():
        a = (torch.tanh(policy(torch.as_tensor(state["obs"], dtype=torch.float32))) * 0.4).numpy()
        obs, _, term, trunc, _ = env.step(a)
        state["obs"] = env.reset()[0] if term or trunc else obs

    return _timed(step, seconds, 1)


def gym_vector(robot: str, seconds: float, n: int, asynchronous: bool) -> float:
    import gymnasium

    cls = gymnasium.vector.AsyncVectorEnv if asynchronous else gymnasium.vector.SyncVectorEnv
    env = cls([lambda: gymnasium.make(GYM_IDS[robot]) for _ in range(n)])
    policy = mlp(env.single_observation_space.shape[0], env.single_action_space.shape[0])
    obs, _ = env.reset(seed=0)
    state = {"obs": obs}

    @torch.no_grad()
    def step():
        a = (torch.tanh(policy(torch.as_tensor(state["obs"], dtype=torch.float32))) * 0.4).numpy()
        state["obs"] = env.step(a)[0]  # vector envs reset finished episodes themselves

    try:
        return _timed(step, seconds, n)
    finally:
        env.close()


def torchrl_parallel(robot: str, seconds: float, n: int) -> float:
    from torchrl.envs import GymEnv, ParallelEnv

    gym_id = GYM_IDS[robot]
    env = ParallelEnv(n, lambda: GymEnv(gym_id), mp_start_method="fork")
    obs_dim = env.observation_spec["observation"].shape[-1]
    policy = mlp(obs_dim, env.action_spec.shape[-1])
    state = {"td": env.reset()}

    @torch.no_grad()
    def step():
        td = state["td"]
        td["action"] = (torch.tanh(policy(td["observation"].float())) * 0.4).to(env.action_spec.dtype)
        _, state["td"] = env.step_and_maybe_reset(td)

    try:
        return _timed(step, seconds, n, warmup=2)
    finally:
        env.close()


def envpool(robot: str, seconds: float, n: int = 64, python: str | None = None) -> float | None:
    """EnvPool (sync, 64 envs, all threads) with the MLP in the loop; in another interpreter
    (``python``, a virtual environment where EnvPool installs) if given."""
    if python:
        cmd = [python, os.path.abspath(__file__), "--only-envpool", robot, "--seconds", str(seconds)]
        done = subprocess.run(cmd, capture_output=True, text=True, check=False)
        if done.returncode != 0:
            print(f"envpool in {python} failed: {done.stderr.strip()[-300:]}", file=sys.stderr)
            return None
        return float(done.stdout.strip().splitlines()[-1])
    try:
        import envpool as ep
    except ImportError:
        return None
    env = ep.make_gymnasium(ENVPOOL_IDS[robot], num_envs=n, num_threads=os.cpu_count() or 1)
    policy = mlp(env.observation_space.shape[0], env.action_space.shape[0])
    obs, _ = env.reset()
    state = {"obs": obs}

    @torch.no_grad()
    def step():
        a = (torch.tanh(policy(torch.as_tensor(state["obs"], dtype=torch.float32))) * 0.4).numpy()
        state["obs"] = env.step(a)[0]

    return _timed(step, seconds, n)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--robots", nargs="+", default=["walker2d", "ant", "humanoid"], choices=list(GYM_IDS))
    parser.add_argument("--seconds", type=float, default=5.0, help="measuring time per path (s)")
    parser.add_argument("--worlds", type=int, nargs="+", default=[256, 700], help="batch sizes of the batched env")
    parser.add_argument("--skip-slow-peers", action="store_true", help="skip 8-worker ParallelEnv/AsyncVectorEnv")
    parser.add_argument("--json", type=str, default=None, help="write the results to this JSON file")
    parser.add_argument("--envpool-python", default=None, help="python of a venv with EnvPool (it pins old deps)")
    parser.add_argument("--only-envpool", default=None, metavar="ROBOT", help=argparse.SUPPRESS)
    args = parser.parse_args()
    torch.set_num_threads(1)
    if args.only_envpool:  # child process in the EnvPool venv: print steps/s only
        print(envpool(args.only_envpool, args.seconds))
        return
    from torchrl_abs.morphology import BodyShapeSpace

    results = {}
    for robot in args.robots:
        space = BodyShapeSpace(robot, "length", eps=0.05)
        r: dict[str, float | None] = {}
        deltas = {B: space.sample(B, 0) for B in args.worlds}
        models = space.apply_batch(deltas[max(args.worlds)])
        r["physics_limit"] = physics_limit(robot, models, args.seconds)
        for B in args.worlds:
            r[f"batched_{B}"] = batched(robot, deltas[B], args.seconds, None)
        r["batched"] = max(r[f"batched_{B}"] for B in args.worlds)
        r["gym_single"] = gym_single(robot, args.seconds)
        counts = [2] if args.skip_slow_peers else [2, 8]
        for n in counts:
            r[f"gym_sync_{n}"] = gym_vector(robot, args.seconds, n, asynchronous=False)
            r[f"gym_async_{n}"] = gym_vector(robot, args.seconds, n, asynchronous=True)
            r[f"torchrl_parallel_{n}"] = torchrl_parallel(robot, args.seconds, n)
        r["gym_vector"] = max(r[k] for k in r if k.startswith(("gym_sync", "gym_async")))
        r["torchrl_parallel"] = max(r[f"torchrl_parallel_{n}"] for n in counts)
        r["envpool"] = envpool(robot, args.seconds, python=args.envpool_python)
        results[robot] = r

        print(f"\n{robot} (env steps/s, {os.cpu_count()} CPUs)")
        for k, v in r.items():
            print(f"  {k:22s} {'n/a' if v is None else f'{v:10.0f}'}")
        print(f"  batched / physics_limit    {r['batched'] / r['physics_limit']:.2f}")
        print(f"  batched / gym_single       {r['batched'] / r['gym_single']:.2f}")
        print(f"  batched / torchrl_parallel {r['batched'] / r['torchrl_parallel']:.2f}")
        if r["envpool"]:
            print(f"  batched / envpool          {r['batched'] / r['envpool']:.2f}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(results, f, indent=2)


if __name__ == "__main__":
    main()
