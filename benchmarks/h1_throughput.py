"""Unitree H1 worlds per second: the batched env against the physics limit and upstream's plain loop.

    python benchmarks/h1_throughput.py --asset-root ~/unitree_rl_gym --worlds 64 256 --seconds 10

One unit is a control step of one world (20 ms of simulated time: 10 physics steps of 2 ms and one
call of the pretrained recurrent policy). Per batch size B, run interleaved ``--repeats`` times:

  batched        MultiBodyEnv("h1"), B worlds on B / 8 distinct bodies (8 episodes per body, as an
                 attack's M = 8; random length perturbations at eps = 0.05; an H1 model is 57 MB, its
                 meshes), upstream's policy run world by world with each world's memory
                 (RecurrentModuleAdapter, bit-identical to upstream), finished episodes restarted
  physics_limit  mujoco.batch.Batch (its thread pool, all cores) of the same B bodies, the PD law
                 inside MuJoCo (each motor as a position servo with the task's kp/kd), replaying the
                 PD targets the batched run recorded: mj_step only, 10 physics steps per call
  plain          upstream's deploy loop (one world, one thread): mj_step per physics step, the policy
                 at 50 Hz, measured once per repeat

The machine is shared and noisy: read the ratios (medians, with the range over repeats).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time

import numpy as np
import torch


def make_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--asset-root", default=os.environ.get("UNITREE_RL_GYM"), help="a unitree_rl_gym clone")
    p.add_argument("--worlds", type=int, nargs="+", default=[64, 256], help="batch sizes of the batched env")
    p.add_argument("--seconds", type=float, default=10.0, help="measuring time per path and repeat (s)")
    p.add_argument("--repeats", type=int, default=3, help="interleaved repeats")
    p.add_argument("--json", default=None, help="write the results to this JSON file")
    return p


def batched(paths: dict, deltas: np.ndarray, seconds: float, record: bool = False):
    """World control steps per second of the batched env with upstream's policy (and the recorded
    PD targets, initial states and resets when ``record``)."""
    from torchrl_abs.adapters import load_torchscript
    from torchrl_abs.envs import MultiBodyEnv

    B = len(deltas)
    env = MultiBodyEnv("h1", num_worlds=B, attack="length", eps=0.05, seed=0)
    policy = load_torchscript(paths["policy"])
    policy.reset(torch.arange(B), B)
    td = env.reset(env.reset_with_delta(torch.as_tensor(deltas)))
    s, task = env.worlds.state, env.task
    trace = {"qpos": s["qpos"].copy(), "qvel": s["qvel"].copy(), "target": [], "resets": []}
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        td["action"] = policy.actions(td["observation"], None)
        if record:
            trace["target"].append(td["action"].numpy() * task.action_scale + task._default)
        out, td = env.step_and_maybe_reset(td)
        done = np.flatnonzero(out["next", "done"].squeeze(-1).numpy())
        if len(done):
            policy.reset(torch.as_tensor(done), B)
        if record:
            trace["resets"].append((done, s["qpos"][done].copy(), s["qvel"][done].copy()))
        n += B
    rate = n / (time.perf_counter() - t0)
    models = list(env.worlds.models)
    env.close()
    return rate, models, trace


def physics_limit(task, models, trace: dict, seconds: float) -> float:
    """The same worlds in ``mujoco.batch`` with the PD law as MuJoCo position servos, replaying the
    recorded targets: world control steps per second of mj_step alone."""
    import mujoco
    import mujoco.batch

    servos = []
    for m in models:  # in place: the env that compiled them is closed
        m.actuator_gaintype[:] = mujoco.mjtGain.mjGAIN_FIXED
        m.actuator_biastype[:] = mujoco.mjtBias.mjBIAS_AFFINE
        m.actuator_gainprm[:, 0] = task.kp
        m.actuator_biasprm[:, :3] = np.stack([np.zeros(len(task.kp)), -np.asarray(task.kp), -np.asarray(task.kd)], 1)
        servos.append(m)
    B = len(servos)
    batch = mujoco.batch.Batch(servos[0], B, nthread=0, persistent=True)
    batch.set_models(servos)
    qpos, qvel, ctrl = batch.bind("qpos"), batch.bind("qvel"), batch.bind("ctrl")
    T = len(trace["target"])
    n, t, t0 = 0, T, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        if t == T:
            batch.reset()
            qpos[:], qvel[:] = trace["qpos"], trace["qvel"]
            batch.forward()
            t = 0
        ctrl[:] = trace["target"][t]
        batch.step(nstep=task.decimation)
        idx, q, v = trace["resets"][t]
        if len(idx):
            batch.reset(idx, stage=mujoco.mjtStage.mjSTAGE_NONE)
            qpos[idx], qvel[idx] = q, v
            batch.forward(idx)
        t += 1
        n += B
    return n / (time.perf_counter() - t0)


def plain(paths: dict, seconds: float) -> float:
    """Upstream's deploy loop, control steps per second (restarted when the H1 falls)."""
    import mujoco

    from torchrl_abs.unitree import h1_task_settings

    c = h1_task_settings(paths["config"])
    kps, kds = np.array(c["kp"], dtype=np.float32), np.array(c["kd"], dtype=np.float32)
    default = np.array(c["default_angles"], dtype=np.float32)
    m = mujoco.MjModel.from_xml_path(paths["xml"])
    d = mujoco.MjData(m)
    policy = torch.jit.load(paths["policy"])
    obs = np.zeros(41, dtype=np.float32)
    target, counter, n = default.copy(), 0, 0
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        d.ctrl[:] = (target - d.qpos[7:]) * kps + (np.zeros_like(kds) - d.qvel[6:]) * kds
        mujoco.mj_step(m, d)
        counter += 1
        if counter % c["decimation"] == 0:
            obs[:3] = d.qvel[3:6] * 0.25  # the observation's cost, not its exact terms
            obs[9:19] = d.qpos[7:] - default
            obs[19:29] = d.qvel[6:] * 0.05
            action = policy(torch.from_numpy(obs).unsqueeze(0)).detach().numpy().squeeze()
            target = action * c["action_scale"] + default
            n += 1
            if d.qpos[2] < 0.6:
                mujoco.mj_resetData(m, d)
                policy.reset_memory()
    return n / (time.perf_counter() - t0)


def main(argv=None) -> int:
    args = make_parser().parse_args(argv)
    from torchrl_abs.unitree import h1_paths, register_h1

    if not args.asset_root:
        raise SystemExit("--asset-root: a clone of github.com/unitreerobotics/unitree_rl_gym (or set UNITREE_RL_GYM)")
    register_h1(args.asset_root)
    paths = h1_paths(args.asset_root)
    torch.set_num_threads(1)
    rng = np.random.default_rng(0)
    from torchrl_abs.envs import get_task

    task = get_task("h1")
    rows = {}
    for B in args.worlds:
        deltas = np.repeat(rng.uniform(-0.05, 0.05, size=(max(1, B // 8), 4)), 8, axis=0)[:B]
        runs = {"batched": [], "physics_limit": [], "plain": []}
        for r in range(args.repeats):
            rate, models, trace = batched(paths, deltas, args.seconds, record=True)
            runs["batched"].append(rate)
            runs["physics_limit"].append(physics_limit(task, models, trace, args.seconds))
            runs["plain"].append(plain(paths, args.seconds))
            print(f"B={B} repeat {r + 1}: " + ", ".join(f"{k} {v[-1]:,.0f}/s" for k, v in runs.items()), flush=True)
        ratio_limit = [b / p for b, p in zip(runs["batched"], runs["physics_limit"], strict=True)]
        ratio_plain = [b / p for b, p in zip(runs["batched"], runs["plain"], strict=True)]
        rows[B] = {
            **{k: statistics.median(v) for k, v in runs.items()},
            "batched_over_limit": [statistics.median(ratio_limit), min(ratio_limit), max(ratio_limit)],
            "batched_over_plain": [statistics.median(ratio_plain), min(ratio_plain), max(ratio_plain)],
            "runs": runs,
        }
        row = rows[B]
        print(
            f"B={B}: batched {row['batched']:,.0f} world control steps/s = "
            f"{row['batched_over_limit'][0]:.2f}x the physics limit "
            f"[{min(ratio_limit):.2f}, {max(ratio_limit):.2f}], {row['batched_over_plain'][0]:.1f}x upstream's "
            f"plain loop [{min(ratio_plain):.1f}, {max(ratio_plain):.1f}]"
        )
    if args.json:
        from torchrl_abs.io import atomic_write

        atomic_write(args.json, json.dumps({"cores": os.cpu_count(), "seconds": args.seconds, "rows": rows}, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
