"""Unitree humanoid worlds per second: the batched env against the physics limit and upstream's plain loop.

    python benchmarks/unitree_throughput.py --asset-root ~/unitree_rl_gym --robots h1 h1-2 g1 --worlds 256
    python benchmarks/unitree_throughput.py --contracts-root ~/third_party --contracts all --worlds 128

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

Deploy-contract robots (``--contracts``): each ``NAME[:FOLDER]`` is a shipped contract
(``torchrl_abs/assets/contracts``; ``all``: the six) read against FOLDER, by default its folder in
the third-party layout under ``--contracts-root`` (``$TORCHRL_ABS_THIRD_PARTY``; ``unitree_rl_lab_g1``,
``unitree_rl_mjlab_g1``, ``mujoco_playground/<g1|go1|t1|berkeley_humanoid>``: :data:`CONTRACT_FOLDERS`),
or a contract file (its paths relative to the file; no FOLDER). One unit is a control step of one
world (``decimation`` physics steps and one call of the contract's policy, ONNX through onnxruntime
with one thread). Per batch size, interleaved ``--repeats`` times:

  batched        MultiBodyEnv(contract robot), B worlds on B / 8 bodies (length, eps = 0.05), the
                 contract's policy on the whole batch, finished episodes restarted; the targets the
                 task applied recorded (ctrl = target of the contract's actuators)
  per_step       torque-PD contracts only (not with --no-per-step): backend="batch", the PD law in
                 numpy and one batch step per physics step
  physics_limit  mujoco.batch.Batch (all cores) of the same B bodies replaying the recorded ctrl:
                 position actuators as the MJCF has them (ctrl = the recorded targets); torque PD as
                 servos with the contract's kp / kd on its actuators (a motor's ctrlrange becomes the
                 servo's forcerange, as the torque's clamp), mj_step only, ``decimation`` steps a call
  physics_limit_c
                 (--c-limit) the same on the C step loop of ThreadWorlds
  policy share   the time of the policy's calls inside ``batched``'s loop over the loop's time

``--robots`` runs when ``--asset-root`` is given (default h1); with ``--contracts`` alone no
Unitree robot runs.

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
from torchrl_abs.morphology.physics import perturbation_space
from torchrl_abs.policies import load_policy
from torchrl_abs.policies.adapters import load_torchscript
from torchrl_abs.robots import get_robot, get_task
from torchrl_abs.robots.contract import SHIPPED_CONTRACTS
from torchrl_abs.robots.deploy_task import register_contract
from torchrl_abs.robots.unitree import UNITREE_ROBOTS, register_unitree, unitree_paths, unitree_task_settings

#: each shipped contract's folder in the third-party layout (``--contracts-root``; see
#: ``torchrl_abs/assets/contracts/*.yaml`` for where the files come from)
CONTRACT_FOLDERS = {
    "unitree-rl-lab-g1": "unitree_rl_lab_g1",
    "unitree-rl-mjlab-g1": "unitree_rl_mjlab_g1",
    "playground-g1": "mujoco_playground/g1",
    "playground-go1": "mujoco_playground/go1",
    "playground-t1": "mujoco_playground/t1",
    "playground-berkeley-humanoid": "mujoco_playground/berkeley_humanoid",
}


def make_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--asset-root", default=os.environ.get("UNITREE_RL_GYM"), help="a unitree_rl_gym clone")
    p.add_argument(
        "--robots", nargs="+", default=None, choices=("h1", "h1-2", "g1"), help="(default: h1, with --asset-root)"
    )
    p.add_argument(
        "--contracts",
        nargs="+",
        default=[],
        metavar="NAME[:FOLDER]",
        help=f"deploy-contract robots: shipped contracts ({', '.join(SHIPPED_CONTRACTS)}; all: the six) read against "
        "FOLDER (default: their folder under --contracts-root), or contract files",
    )
    p.add_argument(
        "--contracts-root",
        default=os.environ.get("TORCHRL_ABS_THIRD_PARTY"),
        help="the folder of the contracts' third-party files ($TORCHRL_ABS_THIRD_PARTY)",
    )
    p.add_argument("--missing-meshes", default="error", choices=("error", "drop"), help="see de_attack.py")
    p.add_argument("--worlds", type=int, nargs="+", default=[64, 256], help="batch sizes of the batched env")
    p.add_argument("--seconds", type=float, default=10.0, help="measuring time per path and repeat (s)")
    p.add_argument("--repeats", type=int, default=3, help="interleaved repeats")
    p.add_argument("--no-per-step", action="store_true", help="leave out the per-physics-step path (backend batch)")
    p.add_argument("--c-limit", action="store_true", help="also measure the physics limit on the C step loop")
    p.add_argument("--json", default=None, help="write the results to this JSON file")
    return p


def _record_targets(task, sink: list) -> None:
    """Append to ``sink`` each (B, n) target the task's ``advance`` applies (a ContractTask's
    ``_apply``: PD targets, or position actuators' ctrl, in policy order), as it applies them."""

    apply, advance, inside = task._apply, task.advance, [False]

    def _apply(worlds, target, active, nstep):
        if inside[0]:
            sink.append(np.array(target, dtype=np.float64))
        apply(worlds, target, active, nstep)

    def _advance(worlds, action, active):
        inside[0] = True
        try:
            advance(worlds, action, active)
        finally:
            inside[0] = False

    task._apply, task.advance = _apply, _advance


def run_env(robot: str, policy, deltas: np.ndarray, seconds: float, *, record=False, backend="auto", memory=False):
    """World control steps per second of the batched env with ``policy`` (its ``actions(obs, noise)``;
    ``memory``: a recurrent adapter, its memory reset with each world's episode), the models, the trace
    (the recorded ctrl, initial states and resets when ``record``) and the policy's share of the loop."""

    B = len(deltas)
    env = MultiBodyEnv(robot, num_worlds=B, attack="length", eps=0.05, seed=0, backend=backend)
    if memory:
        policy.reset(torch.arange(B), B)
    td = env.reset(env.reset_with_delta(torch.as_tensor(deltas)))
    s, task = env.worlds.state, env.task
    act = np.asarray(getattr(task, "_act", np.arange(env.nu)))  # policy order -> actuators
    trace = {"qpos": s["qpos"].copy(), "qvel": s["qvel"].copy(), "ctrl": [], "resets": [], "act": act}
    targets: list = []
    if record:
        if not hasattr(task, "_apply"):
            raise SystemExit(f"{robot}: its task ({type(task).__name__}) is not a deploy contract's")
        _record_targets(task, targets)
    noise = torch.zeros(B, env.nu)
    n, policy_s, t0 = 0, 0.0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        p0 = time.perf_counter()
        td["action"] = policy.actions(td["observation"], None if memory else noise)
        policy_s += time.perf_counter() - p0
        out, td = env.step_and_maybe_reset(td)
        done = np.flatnonzero(out["next", "done"].squeeze(-1).numpy())
        if memory and len(done):
            policy.reset(torch.as_tensor(done), B)
        if record:
            ctrl = np.zeros((B, env.nu))
            ctrl[:, act] = targets.pop()
            trace["ctrl"].append(ctrl)
            trace["resets"].append((done, s["qpos"][done].copy(), s["qvel"][done].copy()))
        n += B
    elapsed = time.perf_counter() - t0
    models = list(env.worlds.models)
    env.close()
    return n / elapsed, models, trace, policy_s / elapsed


def batched(robot: str, paths: dict, deltas: np.ndarray, seconds: float, record: bool = False, backend="auto"):
    """World control steps per second of the batched env with upstream's policy (and the recorded
    PD targets, initial states and resets when ``record``)."""

    policy = load_torchscript(paths["policy"])
    return run_env(robot, policy, deltas, seconds, record=record, backend=backend, memory=True)[:3]


def _torque_pd(task) -> bool:
    contract = getattr(task, "contract", None)
    return contract is None or contract.actuation == "torque_pd"


def _servos(task, models, act=None) -> list:
    """The models with the task's torque PD law as MuJoCo position servos on its actuators (``act``:
    policy order -> actuator; the ctrl is then the PD target). A motor's ctrlrange, which clamps the
    torque, becomes the servo's forcerange, and the contract's effort clips it as the law does.
    Position-actuated contracts: the models as they are."""
    if not _torque_pd(task):
        return list(models)
    kp, kd = np.asarray(task.kp, dtype=np.float64), np.asarray(task.kd, dtype=np.float64)
    act = np.arange(len(kp)) if act is None else np.asarray(act)
    effort = getattr(task, "_effort", None)
    servos, done = [], set()
    for m in models:  # in place: the env that compiled them is closed
        servos.append(m)
        if id(m) in done:  # a body shared by several worlds
            continue
        done.add(id(m))
        m.actuator_gaintype[act] = mujoco.mjtGain.mjGAIN_FIXED
        m.actuator_biastype[act] = mujoco.mjtBias.mjBIAS_AFFINE
        m.actuator_gainprm[act, 0] = kp
        m.actuator_biasprm[act, :3] = np.stack([np.zeros(len(kp)), -kp, -kd], 1)
        limited = m.actuator_ctrllimited[act].astype(bool)
        lo = np.where(limited, m.actuator_ctrlrange[act, 0], -np.inf)
        hi = np.where(limited, m.actuator_ctrlrange[act, 1], np.inf)
        if effort is not None:
            lo, hi = np.maximum(lo, -effort), np.minimum(hi, effort)
        bounded = np.isfinite(lo) | np.isfinite(hi)
        m.actuator_forcelimited[act] = np.where(bounded, 1, m.actuator_forcelimited[act])
        m.actuator_forcerange[act] = np.where(bounded[:, None], np.stack([lo, hi], 1), m.actuator_forcerange[act])
        m.actuator_ctrllimited[act] = 0  # the ctrl is a target angle now
    return servos


def physics_limit_c(task, models, trace: dict, seconds: float) -> float:
    """As :func:`physics_limit`, on the C step loop of ThreadWorlds (the engine ``batched`` steps on)
    instead of ``mujoco.batch``: mj_step alone, 10 physics steps per call."""

    servos = _servos(task, models, trace["act"])
    B = len(servos)
    worlds = ThreadWorlds(servos[0], B, native=True)
    for w in range(1, B):
        if servos[w] is not servos[0]:
            worlds.set_model(w, servos[w])
    T = len(trace["ctrl"])
    n, t, t0 = 0, T, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        if t == T:
            worlds.reset(np.arange(B), trace["qpos"], trace["qvel"])
            t = 0
        worlds.step(trace["ctrl"][t], task.decimation)
        idx, q, v = trace["resets"][t]
        if len(idx):
            worlds.reset(idx, q, v)
        t += 1
        n += B
    worlds.close()
    return n / (time.perf_counter() - t0)


def physics_limit(task, models, trace: dict, seconds: float) -> float:
    """The same worlds in ``mujoco.batch`` with the PD law as MuJoCo position servos (position
    actuators: as they are), replaying the recorded ctrl: world control steps per second of mj_step
    alone."""

    servos = _servos(task, models, trace["act"])
    B = len(servos)
    batch = mujoco.batch.Batch(servos[0], B, nthread=0, persistent=True)
    batch.set_models(servos)
    qpos, qvel, ctrl = batch.bind("qpos"), batch.bind("qvel"), batch.bind("ctrl")
    T = len(trace["ctrl"])
    n, t, t0 = 0, T, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        if t == T:
            batch.reset()
            qpos[:], qvel[:] = trace["qpos"], trace["qvel"]
            batch.forward()
            t = 0
        ctrl[:] = trace["ctrl"][t]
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


def parse_contracts(items: list[str], root: str | None) -> list[tuple[str, str | None]]:
    """``--contracts`` as (shipped name or contract file, folder or None), ``all`` as the six shipped
    contracts; SystemExit naming the item that cannot be read."""
    out = []
    for item in items:
        if item == "all":
            out += parse_contracts(list(SHIPPED_CONTRACTS), root)
            continue
        name, sep, folder = item.partition(":")
        if name not in SHIPPED_CONTRACTS:
            if sep or not os.path.isfile(name):
                raise SystemExit(
                    f"--contracts {item}: not a shipped contract ({', '.join(SHIPPED_CONTRACTS)}) or a contract file"
                )
            out.append((name, None))  # a contract file: its paths are relative to it
            continue
        if not folder:
            if not root:
                raise SystemExit(
                    f"--contracts {item}: give its folder (NAME:FOLDER) or --contracts-root "
                    "(or set TORCHRL_ABS_THIRD_PARTY)"
                )
            folder = os.path.join(root, CONTRACT_FOLDERS[name])
        if not os.path.isdir(folder):
            raise SystemExit(f"--contracts {item}: no folder {folder}")
        out.append((name, folder))
    return out


def _ratio(runs: dict, a: str, b: str) -> list[float]:
    r = [x / y for x, y in zip(runs[a], runs[b], strict=True)]
    return [statistics.median(r), min(r), max(r)]


def contract_rows(name: str, folder: str | None, args) -> tuple[str, dict]:
    """The contract robot's rows, one per batch size (printed as they are measured)."""
    robot = register_contract(name, root=folder)
    policy = load_policy(robot.contract.policy)
    torque = robot.contract.actuation == "torque_pd"
    dim = perturbation_space(robot.name, "length", 0.05).dim
    rng = np.random.default_rng(0)
    rows = {}
    for B in args.worlds:
        deltas = np.repeat(rng.uniform(-0.05, 0.05, size=(max(1, B // 8), dim)), 8, axis=0)[:B]
        runs = {"batched": [], "per_step": [], "physics_limit": [], "physics_limit_c": [], "policy_share": []}
        for r in range(args.repeats):
            rate, models, trace, share = run_env(robot.name, policy, deltas, args.seconds, record=True)
            task = get_task(robot.name)
            runs["batched"].append(rate)
            runs["policy_share"].append(share)
            if torque and not args.no_per_step:
                runs["per_step"].append(run_env(robot.name, policy, deltas, args.seconds, backend="batch")[0])
            runs["physics_limit"].append(physics_limit(task, models, trace, args.seconds))
            if args.c_limit:
                runs["physics_limit_c"].append(physics_limit_c(task, models, trace, args.seconds))
            print(
                f"{robot.name} B={B} repeat {r + 1}: "
                + ", ".join(f"{k} {v[-1]:,.0f}/s" for k, v in runs.items() if v and k != "policy_share")
                + f", policy {share:.1%} of the loop",
                flush=True,
            )
        runs = {k: v for k, v in runs.items() if v}
        row = rows[B] = {k: statistics.median(v) for k, v in runs.items()}
        row["actuation"] = robot.contract.actuation
        row["batched_over_limit"] = lim = _ratio(runs, "batched", "physics_limit")
        sh = runs["policy_share"]
        row["policy_share_range"] = [min(sh), max(sh)]
        row["runs"] = runs
        replay = "PD as servos" if torque else "position actuators"
        print(
            f"{robot.name} B={B}: batched {row['batched']:,.0f} world control steps/s = {lim[0]:.2f}x the physics "
            f"limit ({replay}) [{lim[1]:.2f}, {lim[2]:.2f}]; the policy {row['policy_share']:.1%} of the loop "
            f"[{min(sh):.1%}, {max(sh):.1%}]",
            flush=True,
        )
        if "physics_limit_c" in runs:
            row["batched_over_limit_c"] = c = _ratio(runs, "batched", "physics_limit_c")
            print(f"{robot.name} B={B}: batched = {c[0]:.2f}x the physics limit on the C loop [{c[1]:.2f}, {c[2]:.2f}]")
        if "per_step" in runs:
            row["per_step_over_limit"] = old = _ratio(runs, "per_step", "physics_limit")
            row["batched_over_per_step"] = gain = _ratio(runs, "batched", "per_step")
            print(
                f"{robot.name} B={B}: per_step (PD law in Python per physics step) {row['per_step']:,.0f}/s = "
                f"{old[0]:.2f}x the physics limit [{old[1]:.2f}, {old[2]:.2f}]; the C PD loop is "
                f"{gain[0]:.2f}x it [{gain[1]:.2f}, {gain[2]:.2f}]",
                flush=True,
            )
    return robot.name, rows


def main(argv=None) -> int:
    args = make_parser().parse_args(argv)

    contracts = parse_contracts(args.contracts, args.contracts_root)
    if args.robots is None:
        args.robots = ["h1"] if args.asset_root or not contracts else []
    if args.robots and not args.asset_root:
        raise SystemExit("--asset-root: a clone of github.com/unitreerobotics/unitree_rl_gym (or set UNITREE_RL_GYM)")
    torch.set_num_threads(1)
    out, contract_out = {}, {}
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
    for name, folder in contracts:
        robot, rows = contract_rows(name, folder, args)
        contract_out[robot] = rows
    if args.json:
        record = {"cores": os.cpu_count(), "seconds": args.seconds, "missing_meshes": args.missing_meshes}
        if contract_out:
            record["contracts"] = contract_out
        atomic_write(args.json, json.dumps({**record, "robots": out}, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
