"""Env steps per second of the ways to run many closed-loop episodes, side by side, in one run.

    python benchmarks/throughput.py --robots walker2d ant humanoid --seconds 5 --json throughput.json

Per robot, each path runs for ``--seconds`` with an MLP policy (obs -> 64 -> 64 -> act, tanh)
evaluated on the whole batch every step (except the physics limit), on distinct bodies
(random length perturbations at eps = 0.05), resetting finished episodes:

  batched           torchrl_abs MultiBodyEnv, B = 256 and B = 700 worlds
  physics_limit     mujoco.batch.Batch, all cores, replaying the batched env's own worlds and
                    states (its recorded controls and resets): mj_step only, per B
  gym_single        one Gymnasium env, the policy called per step (the paper's method)
  gym_sync/async    Gymnasium SyncVectorEnv / AsyncVectorEnv, 2 and 8 envs (best reported)
  torchrl_parallel  TorchRL ParallelEnv of GymEnv, 2 and 8 workers (best reported)
  envpool           EnvPool, if it is installed here or in --envpool-python's venv (optional)

An env step is frame_skip physics steps. The machine is shared and noisy: read the ratios. The
batched env and its physics limit run ``--repeats`` times interleaved (batched, limit, batched,
limit, ...); the medians are reported with the range of the per-repeat ratio.
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import subprocess
import sys
import time

import gymnasium
import mujoco.batch
import numpy as np
import torch
from torch import nn
from torchrl.envs import GymEnv, ParallelEnv

from torchrl_abs.envs import MultiBodyEnv
from torchrl_abs.morphology import BodyShapeSpace
from torchrl_abs.robots import get_robot, get_task


def gym_id(robot: str) -> str:
    """The robot's Gymnasium id (imported here: the EnvPool child's venv has no torchrl_abs)."""

    return get_robot(robot).gym_id


def envpool_id(robot: str) -> str:
    """EnvPool 1.2.5 ships Gymnasium's v4 MuJoCo tasks: the robot's v5 id with v4."""
    return gym_id(robot).replace("-v5", "-v4")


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


def record_trace(robot: str, deltas: np.ndarray, steps: int) -> dict:
    """What the batched env's physics does in ``steps`` closed-loop steps of the benchmark's
    policy: the worlds' initial state, every step's controls, and where episodes restarted, the
    worlds and their new state. :func:`physics_limit` replays it."""

    env = MultiBodyEnv(robot, num_worlds=len(deltas), eps=0.05, seed=0)
    policy = mlp(env.obs_dim, env.nu)
    td = env.reset(env.reset_with_delta(torch.as_tensor(deltas)))
    s = env.worlds.state
    trace = {"qpos": s["qpos"].copy(), "qvel": s["qvel"].copy(), "ctrl": [], "resets": []}
    with torch.no_grad():
        for _ in range(steps):
            td["action"] = torch.tanh(policy(td["observation"])) * 0.4
            trace["ctrl"].append(td["action"].numpy().astype(np.float64))
            out, td = env.step_and_maybe_reset(td)
            idx = np.flatnonzero(out["next", "done"].squeeze(-1).numpy())
            trace["resets"].append((idx, s["qpos"][idx].copy(), s["qvel"][idx].copy()))
    trace["final_qpos"] = s["qpos"].copy()
    env.close()
    return trace


def physics_limit(robot: str, models, trace: dict, seconds: float) -> float:
    """``mujoco.batch.Batch`` (one model per world, its thread pool, all cores) stepping the very
    worlds of the batched env through the very states they went through (replaying
    :func:`record_trace`): ``mj_step`` and the resets only, no policy, no observation, no reward.

    Random actions would not do: they give other states, and another cost per step (Humanoid
    under random actions is mostly in the air, 0.4 contacts per world against 1.1-1.6 under the
    benchmark's policy, and steps 15% faster)."""

    nstep = get_task(robot).frame_skip
    B = len(models)
    batch = mujoco.batch.Batch(models[0], B, nthread=0, persistent=True)
    batch.set_models(models)
    qpos, qvel, ctrl = batch.bind("qpos"), batch.bind("qvel"), batch.bind("ctrl")
    pos = {"t": len(trace["ctrl"]), "passes": 0}

    def step():
        t = pos["t"]
        if t == len(trace["ctrl"]):  # start (again) where the env started
            if pos["passes"] == 1:  # the first full pass must have ended where the env did
                pos["replayed"] = float(np.abs(qpos - trace["final_qpos"]).max())
            pos["passes"] += 1
            batch.reset()
            qpos[:], qvel[:] = trace["qpos"], trace["qvel"]
            batch.forward()
            t = 0
        ctrl[:] = trace["ctrl"][t]
        batch.step(nstep=nstep)
        idx, q, v = trace["resets"][t]
        if len(idx):  # as the env's reset: mj_resetData, the new state, mj_forward
            batch.reset(idx, stage=mujoco.mjtStage.mjSTAGE_NONE)
            qpos[idx], qvel[idx] = q, v
            batch.forward(idx)
        pos["t"] = t + 1

    rate = _timed(step, seconds, B)
    if pos.get("replayed", 0.0) > 1e-6:  # the bodies and states are not the env's: say so
        print(f"warning: {robot} replay left the recorded trajectory (max |dqpos| {pos['replayed']:.2g})")
    return rate


def batched(robot: str, deltas: np.ndarray, seconds: float, threads: int | None) -> float:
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
    env = gymnasium.make(gym_id(robot))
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
    cls = gymnasium.vector.AsyncVectorEnv if asynchronous else gymnasium.vector.SyncVectorEnv
    env = cls([lambda: gymnasium.make(gym_id(robot)) for _ in range(n)])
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
    name = gym_id(robot)
    env = ParallelEnv(n, lambda: GymEnv(name), mp_start_method="fork")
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


def envpool(task_id: str, seconds: float, n: int = 64, python: str | None = None) -> float | None:
    """EnvPool (sync, 64 envs, all threads) on ``task_id`` with the MLP in the loop; in another
    interpreter (``python``, a virtual environment where EnvPool installs) if given."""
    if python:
        cmd = [python, os.path.abspath(__file__), "--only-envpool", task_id, "--seconds", str(seconds)]
        done = subprocess.run(cmd, capture_output=True, text=True, check=False)
        if done.returncode != 0:
            print(f"envpool in {python} failed: {done.stderr.strip()[-300:]}", file=sys.stderr)
            return None
        return float(done.stdout.strip().splitlines()[-1])
    try:
        import envpool as ep  # noqa: PLC0415 (the peer: EnvPool, optional)
    except ImportError:
        return None
    env = ep.make_gymnasium(task_id, num_envs=n, num_threads=os.cpu_count() or 1)
    policy = mlp(env.observation_space.shape[0], env.action_space.shape[0])
    obs, _ = env.reset()
    state = {"obs": obs}

    @torch.no_grad()
    def step():
        a = (torch.tanh(policy(torch.as_tensor(state["obs"], dtype=torch.float32))) * 0.4).numpy()
        state["obs"] = env.step(a)[0]

    return _timed(step, seconds, n)


def make_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--robots", nargs="+", default=["walker2d", "ant", "humanoid"], help="robots with a gym_id")
    parser.add_argument("--seconds", type=float, default=5.0, help="measuring time per path (s)")
    parser.add_argument("--worlds", type=int, nargs="+", default=[256, 700], help="batch sizes of the batched env")
    parser.add_argument("--repeats", type=int, default=3, help="interleaved repeats of batched vs physics limit")
    parser.add_argument("--skip-slow-peers", action="store_true", help="skip 8-worker ParallelEnv/AsyncVectorEnv")
    parser.add_argument("--json", type=str, default=None, help="write the results to this JSON file")
    parser.add_argument("--envpool-python", default=None, help="python of a venv with EnvPool (it pins old deps)")
    parser.add_argument("--only-envpool", default=None, metavar="TASK_ID", help=argparse.SUPPRESS)
    return parser


def main(argv: list[str] | None = None) -> None:
    args = make_parser().parse_args(argv)
    torch.set_num_threads(1)
    if args.only_envpool:  # child process in the EnvPool venv: print steps/s only
        print(envpool(args.only_envpool, args.seconds))
        return

    results = {}
    for robot in args.robots:
        space = BodyShapeSpace(robot, "length", eps=0.05)
        r: dict[str, float | None] = {}
        ratios: dict[int, list[float]] = {}
        for B in args.worlds:
            deltas = space.sample(B, 0)
            models = space.apply_batch(deltas)
            runs_b, runs_p = [], []
            for _ in range(args.repeats):  # interleaved: batched, limit, batched, limit, ...
                runs_b.append(batched(robot, deltas, args.seconds, None))
                trace = record_trace(robot, deltas, steps=max(20, int(args.seconds * runs_b[-1] / B)))
                runs_p.append(physics_limit(robot, models, trace, args.seconds))
                del trace
                gc.collect()  # 700 worlds' MjData, three times over: the peers below fork
            r[f"batched_{B}"], r[f"physics_limit_{B}"] = float(np.median(runs_b)), float(np.median(runs_p))
            ratios[B] = [b / p for b, p in zip(runs_b, runs_p, strict=True)]
            r[f"ratio_runs_{B}"] = ratios[B]
        best = max(args.worlds, key=lambda B: r[f"batched_{B}"])
        r["batched"], r["physics_limit"] = r[f"batched_{best}"], r[f"physics_limit_{best}"]
        r["gym_single"] = gym_single(robot, args.seconds)
        counts = [2] if args.skip_slow_peers else [2, 8]
        for n in counts:
            r[f"gym_sync_{n}"] = gym_vector(robot, args.seconds, n, asynchronous=False)
            r[f"gym_async_{n}"] = gym_vector(robot, args.seconds, n, asynchronous=True)
            r[f"torchrl_parallel_{n}"] = torchrl_parallel(robot, args.seconds, n)
        r["gym_vector"] = max(r[k] for k in r if k.startswith(("gym_sync", "gym_async")))
        r["torchrl_parallel"] = max(r[f"torchrl_parallel_{n}"] for n in counts)
        r["envpool"] = envpool(envpool_id(robot), args.seconds, python=args.envpool_python)
        results[robot] = r

        print(f"\n{robot} (env steps/s, {os.cpu_count()} CPUs)")
        for k, v in r.items():
            if not k.startswith("ratio_runs"):
                print(f"  {k:22s} {'n/a' if v is None else f'{v:10.0f}'}")
        for B in args.worlds:
            q = ratios[B]
            print(
                f"  batched / physics_limit, {B:4d} worlds: median {np.median(q):.2f} "
                f"(range {min(q):.2f}-{max(q):.2f} over {len(q)} interleaved repeats)"
            )
        print(f"  batched / gym_single       {r['batched'] / r['gym_single']:.2f}")
        print(f"  batched / torchrl_parallel {r['batched'] / r['torchrl_parallel']:.2f}")
        if r["envpool"]:
            print(f"  batched / envpool          {r['batched'] / r['envpool']:.2f}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(results, f, indent=2)


if __name__ == "__main__":
    main()
