"""Unitree humanoid worlds per second: the batched env against the physics limit and upstream's plain loop.

    python benchmarks/unitree_throughput.py --asset-root ~/unitree_rl_gym --robots h1 h1-2 g1 --worlds 256

(a clone without the G1's torso mesh: add ``--missing-meshes drop``; every path then runs the same
stand-in model)

One unit is a control step of one world (20 ms of simulated time: 10 physics steps of 2 ms and one
call of the pretrained recurrent policy). Per batch size B, run interleaved ``--repeats`` times:

  batched        MultiBodyEnv(robot), B worlds on B / 8 distinct bodies (8 episodes per body, as an
                 attack's M = 8; random length perturbations at eps = 0.05; an H1 model is 57 MB, its
                 meshes), upstream's policy batched with each world's memory (RecurrentModuleAdapter,
                 the attack's default), finished episodes restarted. Its default back end for a PD
                 task: the C loop of ThreadWorlds, the torque PD law inside it (worlds.step_pd)
  per_step       the same with backend="batch": mujoco.batch, the PD law in numpy and one batch step
                 per physics step (the route every PD task took before the law moved into the C loop;
                 the same physics bit for bit)
  physics_limit  mujoco.batch.Batch (its thread pool, all cores) of the same B bodies, the PD law
                 inside MuJoCo (each motor as a position servo with the task's kp/kd), replaying the
                 PD targets the batched run recorded: mj_step only, 10 physics steps per call
  physics_limit_c
                 (--c-limit) the same on the C step loop of ThreadWorlds (the engine ``batched`` runs
                 on): servos and replayed targets as above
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

import mujoco
import mujoco.batch
import numpy as np
import torch

from torchrl_abs.envs import MultiBodyEnv, ThreadWorlds
from torchrl_abs.io import atomic_write
from torchrl_abs.policies.adapters import load_torchscript
from torchrl_abs.robots import get_robot, get_task
from torchrl_abs.robots.unitree import UNITREE_ROBOTS, register_unitree, unitree_paths, unitree_task_settings


def make_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--asset-root", default=os.environ.get("UNITREE_RL_GYM"), help="a unitree_rl_gym clone")
    p.add_argument("--robots", nargs="+", default=["h1"], choices=("h1", "h1-2", "g1"), help="(default: h1)")
    p.add_argument("--missing-meshes", default="error", choices=("error", "drop"), help="see de_attack.py")
    p.add_argument("--worlds", type=int, nargs="+", default=[64, 256], help="batch sizes of the batched env")
    p.add_argument("--seconds", type=float, default=10.0, help="measuring time per path and repeat (s)")
    p.add_argument("--repeats", type=int, default=3, help="interleaved repeats")
    p.add_argument("--no-per-step", action="store_true", help="leave out the per-physics-step path (backend batch)")
    p.add_argument("--c-limit", action="store_true", help="also measure the physics limit on the C step loop")
    p.add_argument("--json", default=None, help="write the results to this JSON file")
    return p


def batched(robot: str, paths: dict, deltas: np.ndarray, seconds: float, record: bool = False, backend="auto"):
    """World control steps per second of the batched env with upstream's policy (and the recorded
    PD targets, initial states and resets when ``record``)."""

    B = len(deltas)
    env = MultiBodyEnv(robot, num_worlds=B, attack="length", eps=0.05, seed=0, backend=backend)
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


def _servos(task, models) -> list:
    servos = []
    for m in models:  # in place (and idempotent): the env that compiled them is closed
        m.actuator_gaintype[:] = mujoco.mjtGain.mjGAIN_FIXED
        m.actuator_biastype[:] = mujoco.mjtBias.mjBIAS_AFFINE
        m.actuator_gainprm[:, 0] = task.kp
        m.actuator_biasprm[:, :3] = np.stack([np.zeros(len(task.kp)), -np.asarray(task.kp), -np.asarray(task.kd)], 1)
        servos.append(m)
    return servos


def physics_limit_c(task, models, trace: dict, seconds: float) -> float:
    """As :func:`physics_limit`, on the C step loop of ThreadWorlds (the engine ``batched`` steps on)
    instead of ``mujoco.batch``: mj_step alone, 10 physics steps per call."""

    servos = _servos(task, models)
    B = len(servos)
    worlds = ThreadWorlds(servos[0], B, native=True)
    for w in range(1, B):
        if servos[w] is not servos[0]:
            worlds.set_model(w, servos[w])
    T = len(trace["target"])
    n, t, t0 = 0, T, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        if t == T:
            worlds.reset(np.arange(B), trace["qpos"], trace["qvel"])
            t = 0
        worlds.step(trace["target"][t], task.decimation)
        idx, q, v = trace["resets"][t]
        if len(idx):
            worlds.reset(idx, q, v)
        t += 1
        n += B
    worlds.close()
    return n / (time.perf_counter() - t0)


def physics_limit(task, models, trace: dict, seconds: float) -> float:
    """The same worlds in ``mujoco.batch`` with the PD law as MuJoCo position servos, replaying the
    recorded targets: world control steps per second of mj_step alone."""

    servos = _servos(task, models)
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


def plain(robot: str, paths: dict, seconds: float) -> float:
    """Upstream's deploy loop, control steps per second (restarted when the robot falls)."""

    c = unitree_task_settings(paths["config"])
    kps, kds = np.array(c["kp"], dtype=np.float32), np.array(c["kd"], dtype=np.float32)
    default = np.array(c["default_angles"], dtype=np.float32)
    n_j, low = len(default), UNITREE_ROBOTS[robot].min_base_height
    m = get_robot(robot).load_spec().compile()  # upstream's MJCF (with the stand-in, if asked for)
    m.opt.timestep = c["physics_dt"]
    d = mujoco.MjData(m)
    policy = torch.jit.load(paths["policy"])
    obs = np.zeros(9 + 3 * n_j + 2, dtype=np.float32)
    target, counter, n = default.copy(), 0, 0
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        d.ctrl[:] = (target - d.qpos[7:]) * kps + (np.zeros_like(kds) - d.qvel[6:]) * kds
        mujoco.mj_step(m, d)
        counter += 1
        if counter % c["decimation"] == 0:
            obs[:3] = d.qvel[3:6] * 0.25  # the observation's cost, not its exact terms
            obs[9 : 9 + n_j] = d.qpos[7:] - default
            obs[9 + n_j : 9 + 2 * n_j] = d.qvel[6:] * 0.05
            action = policy(torch.from_numpy(obs).unsqueeze(0)).detach().numpy().squeeze()
            target = action * c["action_scale"] + default
            n += 1
            if d.qpos[2] < low:
                mujoco.mj_resetData(m, d)
                policy.reset_memory()
    return n / (time.perf_counter() - t0)


def main(argv=None) -> int:
    args = make_parser().parse_args(argv)

    if not args.asset_root:
        raise SystemExit("--asset-root: a clone of github.com/unitreerobotics/unitree_rl_gym (or set UNITREE_RL_GYM)")
    torch.set_num_threads(1)
    out = {}
    for robot in args.robots:
        register_unitree(args.asset_root, robot, missing_meshes=args.missing_meshes)
        paths = unitree_paths(args.asset_root, robot)
        task = get_task(robot)
        rng = np.random.default_rng(0)
        rows = {}
        for B in args.worlds:
            deltas = np.repeat(rng.uniform(-0.05, 0.05, size=(max(1, B // 8), 4)), 8, axis=0)[:B]
            runs = {"batched": [], "per_step": [], "physics_limit": [], "physics_limit_c": [], "plain": []}
            for r in range(args.repeats):
                rate, models, trace = batched(robot, paths, deltas, args.seconds, record=True)
                runs["batched"].append(rate)
                if not args.no_per_step:
                    runs["per_step"].append(batched(robot, paths, deltas, args.seconds, backend="batch")[0])
                runs["physics_limit"].append(physics_limit(task, models, trace, args.seconds))
                if args.c_limit:
                    runs["physics_limit_c"].append(physics_limit_c(task, models, trace, args.seconds))
                runs["plain"].append(plain(robot, paths, args.seconds))
                print(
                    f"{robot} B={B} repeat {r + 1}: " + ", ".join(f"{k} {v[-1]:,.0f}/s" for k, v in runs.items() if v)
                )
            runs = {k: v for k, v in runs.items() if v}

            def ratio(a, b, runs=runs):
                r = [x / y for x, y in zip(runs[a], runs[b], strict=True)]
                return [statistics.median(r), min(r), max(r)]

            rows[B] = {
                **{k: statistics.median(v) for k, v in runs.items()},
                "batched_over_limit": ratio("batched", "physics_limit"),
                "batched_over_plain": ratio("batched", "plain"),
                "runs": runs,
            }
            row = rows[B]
            lim, pl = row["batched_over_limit"], row["batched_over_plain"]
            print(
                f"{robot} B={B}: batched {row['batched']:,.0f} world control steps/s = "
                f"{lim[0]:.2f}x the physics limit [{lim[1]:.2f}, {lim[2]:.2f}], {pl[0]:.1f}x upstream's "
                f"plain loop [{pl[1]:.1f}, {pl[2]:.1f}]",
                flush=True,
            )
            if "physics_limit_c" in runs:
                row["batched_over_limit_c"] = c = ratio("batched", "physics_limit_c")
                print(
                    f"{robot} B={B}: batched = {c[0]:.2f}x the physics limit on the C loop [{c[1]:.2f}, {c[2]:.2f}]",
                    flush=True,
                )
            if "per_step" in runs:
                row["per_step_over_limit"] = old = ratio("per_step", "physics_limit")
                row["batched_over_per_step"] = gain = ratio("batched", "per_step")
                print(
                    f"{robot} B={B}: per_step (PD law in Python per physics step) {row['per_step']:,.0f}/s = "
                    f"{old[0]:.2f}x the physics limit [{old[1]:.2f}, {old[2]:.2f}]; the C PD loop is "
                    f"{gain[0]:.2f}x it [{gain[1]:.2f}, {gain[2]:.2f}]",
                    flush=True,
                )
        out[robot] = rows
    if args.json:
        record = {"cores": os.cpu_count(), "seconds": args.seconds, "missing_meshes": args.missing_meshes}
        atomic_write(args.json, json.dumps({**record, "robots": out}, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
