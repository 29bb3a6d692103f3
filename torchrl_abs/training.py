"""PPO training of a walker with TorchRL on the batched multi-body env (``recipes/ppo_train.py``).

    >>> from torchrl_abs.ppo import PPOConfig
    >>> from torchrl_abs.training import train_ppo
    >>> train_ppo(PPOConfig(robot="walker2d", total_frames=20_000), "runs/smoke")  # doctest: +SKIP

The script ``recipes/ppo_train.py`` is its command line:

    python recipes/ppo_train.py --robot walker2d                # tuned preset
    python recipes/ppo_train.py --robot ant --preset paper      # the paper's hyperparameters
    python recipes/ppo_train.py --robot walker2d --out runs/w --resume   # continue a killed run
    python recipes/ppo_train.py --robot walker2d --env parallel --num-worlds 8   # TorchRL ParallelEnv

The run folder gets: config.json, checkpoint.pt (every --checkpoint-every iterations),
history.csv and curve.png (training and evaluation returns), TorchRL logger output under
logs/, and at the end policy.pt: one file that ``torchrl_abs.load_policy(path)`` loads.
"""

from __future__ import annotations

import functools
import os
import signal
import sys
import time

import numpy as np
import torch
from torchrl.collectors import Collector
from torchrl.data import LazyTensorStorage, ReplayBuffer
from torchrl.data.replay_buffers.samplers import SamplerWithoutReplacement
from torchrl.envs import EnvBase, EnvCreator, GymEnv, ParallelEnv, RewardSum, TransformedEnv
from torchrl.objectives import ClipPPOLoss
from torchrl.objectives.value import GAE
from tqdm import tqdm

from torchrl_abs.envs import MultiBodyEnv
from torchrl_abs.evaluation import Evaluator, evaluate_policy
from torchrl_abs.io import RunFolder, write_json
from torchrl_abs.policies import (
    ObservationNormalizer,
    PolicySpec,
    actor_log_std,
    make_actor,
    make_critic,
    save_policy,
)
from torchrl_abs.ppo import (
    PPOConfig,
    ReturnScaler,
    config_from_args,
    config_to_dict,
    make_parser,
)
from torchrl_abs.robots import get_robot
from torchrl_abs.robust import BodyArchive, BodyRandomization, BodySampler, attack_config

#: what ``--resume`` may change (the rest comes from the checkpoint): the length of the run
#: (the learning-rate and log-std schedules follow it) and the log-std cap.
RESUMABLE = ("total_frames", "final_log_std")


def make_train_env(cfg: PPOConfig, episode: dict, sampler: BodySampler | None = None) -> EnvBase:
    """The env training episodes are collected from (``--env``); ``episode``: the batched env's
    ``num_threads`` and ``max_episode_steps``, as for the evaluation env. With ``sampler``
    (``--morph uniform|adversarial``) every reset world gets a body drawn by it."""
    if cfg.env == "batched":
        if sampler is None:
            return MultiBodyEnv(cfg.robot, num_worlds=cfg.num_worlds, seed=cfg.seed, **episode)
        base = MultiBodyEnv(cfg.robot, num_worlds=cfg.num_worlds, seed=cfg.seed, **body_settings(cfg), **episode)
        return TransformedEnv(base, BodyRandomization(sampler))
    make = functools.partial(_make_gym_env, get_robot(cfg.robot).gym_id, cfg.max_episode_steps)
    env = make() if cfg.env == "gym" else ParallelEnv(cfg.num_worlds, EnvCreator(make))
    env.set_seed(cfg.seed)
    return env


def body_settings(cfg: PPOConfig) -> dict:
    """The batched env's body-shape settings of a run: its morph space, and the body observation."""
    if cfg.morph == "none":
        return {}
    return {
        "attack": cfg.morph_attack,
        "eps": cfg.morph_eps,
        "body_obs_scale": cfg.morph_eps if cfg.observe_body else None,
    }


def _make_gym_env(gym_id: str, max_episode_steps: int) -> GymEnv:
    """A GymEnv; in a ParallelEnv worker, first make the worker deaf to Ctrl-C: a terminal's
    SIGINT reaches the whole process group, and the main process stops the workers itself
    after its checkpoint (a worker killed by it would take the iteration down with it)."""
    import multiprocessing

    from torchrl_abs.envs.worlds import route_mujoco_warnings

    if multiprocessing.current_process().name != "MainProcess":
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    route_mujoco_warnings()  # not into a MUJOCO_LOG.TXT in the working directory
    return GymEnv(gym_id, max_episode_steps=max_episode_steps)


def make_logger(cfg: PPOConfig, out: str):
    if cfg.logger == "csv":
        from torchrl.record.loggers import CSVLogger

        return CSVLogger(exp_name="ppo", log_dir=os.path.join(out, "logs"))
    if cfg.logger == "tensorboard":
        from torchrl.record.loggers import TensorboardLogger

        return TensorboardLogger(exp_name="ppo", log_dir=os.path.join(out, "logs"))
    from torchrl.record.loggers import WandbLogger

    return WandbLogger(exp_name=f"ppo-{cfg.robot}", project="torchrl-abs", log_dir=os.path.join(out, "logs"))


#: the kind recorded in a training run folder (other recipes refuse such a folder)
RUN_KIND = "ppo"
#: seeds of the periodic evaluation episodes (the same episodes every time) and of the final one
EVAL_SEED_OFFSET, FINAL_SEED_OFFSET = 10_000, 20_000
#: seed of the body sampler (--morph): the run's seed plus this
MORPH_SEED_OFFSET = 30_000


def write_history(out: str, history: list[dict]) -> None:
    from torchrl_abs.report import pyplot, save_figure, write_csv

    write_csv(os.path.join(out, "history.csv"), history, sorted({k for row in history for k in row}))
    plt = pyplot()

    fig, ax = plt.subplots(figsize=(7, 4))
    train = [(r["frames"], r["train/episode_return"]) for r in history if "train/episode_return" in r]
    evals = [(r["frames"], r["eval/return_mean"], r["eval/return_std"]) for r in history if "eval/return_mean" in r]
    if train:
        ax.plot(*zip(*train, strict=True), label="training episodes (mean return)", alpha=0.7)
    if evals:
        f_, m_, s_ = (np.array(v) for v in zip(*evals, strict=True))
        ax.errorbar(f_, m_, yerr=s_, fmt="o-", capsize=3, label="evaluation (stochastic policy)")
    ax.set_xlabel("environment steps")
    ax.set_ylabel("episode return")
    ax.set_title(os.path.basename(os.path.abspath(out)))
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    save_figure(fig, os.path.join(out, "curve.png"), dpi=120)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    """The command line: parse, check, train (exit 2 on a bad setting, 130 on Ctrl-C)."""
    from torchrl_abs.cli import guarded, parse
    from torchrl_abs.robots import load_robot_modules

    args = parse(make_parser(), argv)
    if isinstance(args, int):
        return args
    where = {"out": args.out}

    def work() -> int:
        load_robot_modules(args.register or ())
        if args.resume and args.out and os.path.isfile(os.path.join(args.out, "config.json")):
            import json

            with open(os.path.join(args.out, "config.json")) as f:  # the modules the run was started with
                recorded = json.load(f)
            load_robot_modules(tuple(recorded.get("register", ())) if isinstance(recorded, dict) else ())
        if args.resume:
            others = sorted(
                k for k, v in vars(args).items() if v is not None and k not in ("out", "resume", "register", *RESUMABLE)
            )
            if others:
                flags = ", ".join("--" + k.replace("_", "-") for k in others)
                raise ValueError(
                    f"--resume continues the run with its recorded settings; it may change only "
                    f"{', '.join('--' + k.replace('_', '-') for k in RESUMABLE)}, not {flags}"
                )
        cfg = config_from_args(args)
        out = where["out"] = args.out or os.path.join("runs", f"ppo-{cfg.robot}-{cfg.seed}")
        overrides = {name: getattr(args, name) for name in RESUMABLE if getattr(args, name, None) is not None}
        r = train_ppo(cfg, out, resume=args.resume, overrides=overrides, progress=True)
        print(
            f"{r['robot']}: return {r['return_mean']:.0f} ± {r['return_std']:.0f} "
            f"over {r['episodes']} episodes, velocity {r['velocity_mean']:.2f} m/s, "
            f"fall rate {r['fall_rate']:.0%}, {r['frames']} frames in {r['wall_time_s'] / 60:.1f} min -> "
            f"{r['policy_path']}"
        )
        return 0

    def interrupted() -> str:
        out = where["out"]
        if out is None:
            return ""
        saved = os.path.isfile(os.path.join(out, "checkpoint.pt"))
        what = "checkpoint saved; continue" if saved else "nothing to keep yet; start again"
        return f"{what} with  python -m torchrl_abs train --out {os.path.abspath(out)} --resume"

    return guarded(work, interrupted=interrupted)


def train_ppo(
    cfg: PPOConfig,
    out: str,
    *,
    resume: bool = False,
    overrides: dict | None = None,
    progress: bool = False,
) -> dict:
    """Train (or continue with ``resume``) the run in ``out``; returns the final evaluation results.

    ``overrides``: with ``resume``, new values of the settings in :data:`RESUMABLE` (each change
    is recorded). On SIGINT/SIGTERM a checkpoint is written and ``KeyboardInterrupt`` raised.
    """
    folder = RunFolder(out, RUN_KIND)
    ckpt_path = os.path.join(out, "checkpoint.pt")
    cfg = cfg.validate()
    if not resume:
        init = load_init_state(cfg, out)  # before anything is written
        folder.check_new()  # writes nothing: the lock is not left in a folder of someone else's
    with folder.lock():  # before anything of the run is read or written
        if not resume:
            folder.create(config_to_dict(cfg))
        state, changes = None, []
        if resume:
            recorded = folder.read_config()  # a ppo run folder with a readable config, else ValueError
            if folder.restartable():  # stopped before its first checkpoint: start it again
                cfg = PPOConfig(**{**recorded, "hidden": tuple(recorded["hidden"])}).validate()
            else:
                state = folder.load_state("checkpoint.pt")
                cfg = PPOConfig(**{**state["config"], "hidden": tuple(state["config"]["hidden"])})
                changes = list(state.get("changes", []))
            for name, new in (overrides or {}).items():  # the settings a resumed run may change; each is recorded
                if name not in RESUMABLE:
                    raise ValueError(f"resume may change only {list(RESUMABLE)}, not {name!r}")
                old = getattr(cfg, name)
                if new is not None and new != old:
                    it = state["iteration"] if state is not None else 0
                    changes.append({"iteration": it, "setting": name, "from": old, "to": new})
                    setattr(cfg, name, new)
            cfg.validate()
            write_json(os.path.join(out, "config.json"), config_to_dict(cfg))
            init = load_init_state(cfg, out) if state is None else None
        return _train(cfg, out, ckpt_path, state, changes, progress, init)


#: the settings a run started with --init-from must share with the run it starts from (the
#: network and what it observes; a run that observes its body may start from one that does not,
#: see :func:`widen_inputs`)
INIT_MATCH = ("robot", "hidden", "activation", "observe_body")


def widen_inputs(theirs: dict, mine: dict, added: int, what: str) -> dict:
    """The state dict ``theirs`` of a network for ``mine``'s, which observes ``added`` entries more
    at the end of its observation (``--observe-body`` from a run without it). The normaliser sees
    the new entries as already normalised (loc 0, var 1: the body enters as ``delta / eps``) and
    the first layer's new input columns are zeros, so the widened network computes exactly what
    the source did until training moves them. Any other difference is a ValueError."""
    out = {}
    for key, value in theirs.items():
        target = mine.get(key)
        if target is None:
            raise ValueError(f"init_from: the {what} has no {key!r}")
        if value.shape == target.shape:
            out[key] = value
        elif value.dim() == 1 and key.endswith((".loc", ".var")) and target.shape[0] == value.shape[0] + added:
            fill = torch.zeros if key.endswith(".loc") else torch.ones
            out[key] = torch.cat([value, fill(added, dtype=value.dtype)])
        elif value.dim() == 2 and key.endswith(".weight") and target.shape == (value.shape[0], value.shape[1] + added):
            out[key] = torch.cat([value, torch.zeros(value.shape[0], added, dtype=value.dtype)], dim=1)
        else:
            raise ValueError(
                f"init_from: the {what}'s {key} has shape {tuple(value.shape)}, this run's "
                f"{tuple(target.shape)}: only {added} body inputs more can be added"
            )
    return out


def load_init_state(cfg: PPOConfig, out: str) -> dict | None:
    """The checkpoint of ``cfg.init_from`` (``None`` without one), checked against ``cfg``: the same
    robot, network and observation, else ValueError naming the setting. A run that observes its
    body may start from one that does not (``"widen"``: :func:`widen_inputs`), not the reverse."""
    if cfg.init_from is None:
        return None
    src = cfg.init_from
    if os.path.basename(src) == "checkpoint.pt":
        src = os.path.dirname(src) or "."
    if os.path.abspath(src) == os.path.abspath(out):
        raise ValueError(f"init_from {cfg.init_from} is this run's own folder: continue a run with --resume")
    if not os.path.isdir(src):
        raise ValueError(f"init_from {cfg.init_from} is not a training run folder (no such folder)")
    folder = RunFolder(src, RUN_KIND)
    if folder.recorded_kind() != RUN_KIND:
        raise ValueError(f"init_from {cfg.init_from} is not a training run folder (no ppo run.json)")
    try:
        state = folder.load_state("checkpoint.pt")
    except ValueError as e:
        raise ValueError(f"init_from: {e}") from None
    theirs = state["config"]
    mine = config_to_dict(cfg)
    names = list(INIT_MATCH)
    widen = cfg.observe_body and not theirs.get("observe_body", False)  # a blind run gets body inputs
    if widen:
        names.remove("observe_body")
    elif cfg.observe_body:  # the body observation's layout and scale
        names += ["morph_attack", "morph_eps"]
    for name in names:
        if theirs.get(name) != mine[name]:
            raise ValueError(
                f"init_from {cfg.init_from} was trained with {name} {theirs.get(name)!r}; this run has "
                f"{mine[name]!r}: a run starts only from one with the same {', '.join(names)}"
            )
    return {
        "state": state,
        "info": {
            "path": cfg.init_from,
            "iteration": state["iteration"],
            "frames": state["frames"],
            "morph": theirs.get("morph", "none"),
        },
        "widen": widen,
    }


def _train(cfg: PPOConfig, out: str, ckpt_path: str, state, changes: list, progress: bool, init=None) -> dict:
    torch.manual_seed(cfg.seed)
    # Collection: the physics threads use the cores and the policy sees one small batch per step,
    # so torch gets one thread. The update runs while the physics is idle: it gets all of them
    # (1.85x faster for Humanoid's 256x256 nets on 2 cores).
    torch.set_num_threads(1)
    threads = cfg.threads or None
    update_threads = cfg.threads or os.cpu_count() or 1

    # ---- environments (evaluation always on the batched env: the same task, bit for bit)
    episode = {"num_threads": threads, "max_episode_steps": cfg.max_episode_steps}
    sampler = make_sampler(cfg)
    base_env = make_train_env(cfg, episode, sampler)
    if isinstance(base_env, TransformedEnv):  # --morph: one transformed env, not two nested
        base_env.append_transform(RewardSum())
        env = base_env
    else:
        env = TransformedEnv(base_env, RewardSum())
    probe = MultiBodyEnv(cfg.robot, num_worlds=1, **body_settings(cfg), **episode)  # observation, action sizes

    # ---- models
    low, high = probe.action_spec.low[0], probe.action_spec.high[0]
    spec = PolicySpec(
        obs_dim=probe.obs_dim,
        act_dim=probe.nu,
        action_low=tuple(low.tolist()),
        action_high=tuple(high.tolist()),
        hidden=tuple(cfg.hidden),
        activation=cfg.activation,
        init_log_std=cfg.init_log_std,
        mute_constant_obs=True,  # features constant in training (body masses) carry no information
        body_observation=(cfg.morph_attack, cfg.morph_eps) if cfg.observe_body else None,
    )
    normalizer = ObservationNormalizer(spec.obs_dim, mute_constant=spec.mute_constant_obs)
    actor = make_actor(spec, normalizer)
    actor.policy_spec = spec  # what the evaluators read (e.g. that it observes its body)
    critic = make_critic(spec, normalizer)
    log_std = actor_log_std(actor)
    probe.close()
    # a policy that observes its body is evaluated in its own body-shape space (on the clean body)
    eval_body = {"attack": cfg.morph_attack, "eps": cfg.morph_eps} if cfg.observe_body else {}
    # evaluation on the project's one episode loop (the attack's Evaluator): same seeds every time
    evaluator = Evaluator(
        cfg.robot,
        actor,
        num_worlds=min(cfg.eval_episodes, 64),
        num_threads=threads,
        max_episode_steps=cfg.max_episode_steps,
        **eval_body,
    )

    # ---- loss, advantage, optimiser
    loss_module = ClipPPOLoss(
        actor_network=actor,
        critic_network=critic,
        clip_epsilon=cfg.clip_epsilon,
        entropy_bonus=cfg.entropy_coef > 0,
        entropy_coeff=cfg.entropy_coef,
        critic_coeff=cfg.critic_coef,
        loss_critic_type="l2",
        normalize_advantage=True,
    )
    advantage = GAE(gamma=cfg.gamma, lmbda=cfg.gae_lambda, value_network=critic, average_gae=False)
    optim = torch.optim.Adam(loss_module.parameters(), lr=cfg.lr, eps=1e-5)
    scaler = ReturnScaler(cfg.env_rows, cfg.gamma)

    iteration, frames, wall, history = 0, 0, 0.0, []
    if state is not None:
        actor.load_state_dict(state["actor"])
        critic.load_state_dict(state["critic"])
        optim.load_state_dict(state["optim"])
        scaler.load_state_dict(state["scaler"])
        iteration, frames, wall, history = state["iteration"], state["frames"], state["wall"], list(state["history"])
        torch.set_rng_state(state["torch_rng"])
        if sampler is not None:  # the same stream of bodies and the same archive
            sampler.load_state_dict(state["morph"])
        base_env.set_seed(cfg.seed + iteration)
        bound = cfg.log_std_bound(iteration)
        if bound is not None:  # a lowered cap holds from the resumed iteration on (also for a finished run)
            with torch.no_grad():
                log_std.clamp_(max=bound)
        init_info = state.get("init_from")
    elif init is not None:  # --init-from: the weights and statistics of another run, all else fresh
        theirs_actor, theirs_critic = init["state"]["actor"], init["state"]["critic"]
        if init["widen"]:  # --observe-body from a blind run: the body inputs start with no effect
            added = spec.obs_dim - theirs_actor[next(k for k in theirs_actor if k.endswith(".loc"))].shape[0]
            theirs_actor = widen_inputs(theirs_actor, actor.state_dict(), added, "actor")
            theirs_critic = widen_inputs(theirs_critic, critic.state_dict(), added, "critic")
        actor.load_state_dict(theirs_actor)
        critic.load_state_dict(theirs_critic)
        theirs = init["state"]["scaler"]
        scaler.load_state_dict({**theirs, "ret": torch.zeros_like(scaler.ret)})  # running returns restart
        init_info = init["info"]
    else:
        init_info = None

    def checkpoint() -> None:
        payload = {
            "config": config_to_dict(cfg),
            "actor": actor.state_dict(),
            "critic": critic.state_dict(),
            "optim": optim.state_dict(),
            "scaler": scaler.state_dict(),
            "iteration": iteration,
            "frames": frames,
            "wall": wall,
            "history": history,
            "changes": changes,
            "torch_rng": torch.get_rng_state(),
            "morph": None if sampler is None else sampler.state_dict(),
            "init_from": init_info,
        }
        RunFolder(out, RUN_KIND).save_state("checkpoint.pt", payload)
        write_history(out, history)

    collector = Collector(
        env, actor, frames_per_batch=cfg.frames_per_batch, total_frames=-1, auto_register_policy_transforms=False
    )
    buffer = ReplayBuffer(
        storage=LazyTensorStorage(cfg.frames_per_batch),
        sampler=SamplerWithoutReplacement(),
        batch_size=cfg.minibatch_size,
    )
    logger = make_logger(cfg, out)
    updates_per_epoch = cfg.frames_per_batch // cfg.minibatch_size

    bar = tqdm(total=cfg.iterations, initial=iteration, desc=f"ppo {cfg.robot}", unit="it", disable=not progress)
    t_start = time.perf_counter() - wall
    collect_t0 = time.perf_counter()
    stop = _StopRequest()
    with stop:
        for data in collector if iteration < cfg.iterations else ():  # a finished run: straight to its policy file
            if iteration >= cfg.iterations:
                break
            t_collect = time.perf_counter() - collect_t0
            t0 = time.perf_counter()
            frames += data.numel()
            if data.ndim == 1:  # one GymEnv: [T] -> [1, T]
                data = data.unsqueeze(0)
            # data: [B, T]. Episode returns of the episodes that ended in this batch.
            done = data["next", "done"].squeeze(-1)
            ended = data["next", "episode_reward"].squeeze(-1)[done]
            raw_reward = data["next", "reward"]
            if cfg.scale_rewards:
                data["next", "reward"] = scaler(raw_reward.squeeze(-1), done).unsqueeze(-1)

            if cfg.anneal_lr:
                for group in optim.param_groups:
                    group["lr"] = cfg.lr * (1.0 - iteration / cfg.iterations)
            bound = cfg.log_std_bound(iteration + 1)
            torch.set_num_threads(update_threads)
            for _ in range(cfg.epochs):
                with torch.no_grad():
                    advantage(data)
                buffer.extend(data.reshape(-1))
                for _ in range(updates_per_epoch):
                    batch = buffer.sample()
                    losses = loss_module(batch)
                    total = losses["loss_objective"] + losses["loss_critic"] + losses.get("loss_entropy", 0.0)
                    optim.zero_grad(set_to_none=True)
                    total.backward()
                    torch.nn.utils.clip_grad_norm_(loss_module.parameters(), cfg.max_grad_norm)
                    optim.step()
                    if bound is not None:  # projection onto the log-std cap
                        with torch.no_grad():
                            log_std.clamp_(max=bound)
            torch.set_num_threads(1)
            normalizer.update(data["observation"])  # after the update: fixed during collect + update
            iteration += 1
            t_update = time.perf_counter() - t0

            row = {
                "iteration": iteration,
                "frames": frames,
                "time/collect": t_collect,
                "time/update": t_update,
                "train/reward": float(raw_reward.mean()),
                "train/loss_objective": float(losses["loss_objective"].detach()),
                "train/loss_critic": float(losses["loss_critic"].detach()),
                "train/lr": optim.param_groups[0]["lr"],
                "train/log_std": float(log_std.detach().mean()),
            }
            if len(ended):
                row["train/episode_return"] = float(ended.mean())
            if sampler is not None:
                row["morph/bodies_drawn"] = sampler.drawn
                row["morph/from_archive"] = sampler.from_archive
                row["morph/at_vertices"] = sampler.at_vertices
            if cfg.morph == "adversarial" and iteration % cfg.morph_every == 0:
                bar.set_description(f"ppo {cfg.robot}: attacking the policy")  # 30-100 s without a tick
                row.update(_attack_current_policy(cfg, actor, sampler.archive, iteration))
                bar.set_description(f"ppo {cfg.robot}")
            if iteration % cfg.eval_every == 0 or iteration == cfg.iterations:
                actor.eval()
                ev = evaluate_policy(evaluator, cfg.eval_episodes, seed=cfg.seed + EVAL_SEED_OFFSET)
                actor.train()
                row.update({f"eval/{k}": v for k, v in ev.items()})
            wall = time.perf_counter() - t_start
            row["time/wall"] = wall
            history.append(row)
            for k, v in row.items():
                if k not in ("iteration", "frames"):
                    logger.log_scalar(k, v, step=frames)
            bar.update(1)
            bar.set_postfix(  # the latest values: episodes end and evaluations run only on some iterations
                ret=f"{_latest(history, 'train/episode_return'):.0f}",
                eval=f"{_latest(history, 'eval/return_mean'):.0f}",
                fps=f"{data.numel() / (t_collect + t_update):.0f}",
            )
            if iteration % cfg.checkpoint_every == 0:
                checkpoint()
            if stop.requested:  # Ctrl-C / SIGTERM: keep the finished iterations, then stop
                checkpoint()
                bar.close()
                collector.shutdown()
                raise KeyboardInterrupt
            if iteration >= cfg.iterations:  # done: no further collection (it would draw bodies, noise)
                break
            collector.update_policy_weights_()
            collect_t0 = time.perf_counter()
    bar.close()
    collector.shutdown()
    checkpoint()

    # ---- final evaluation (stochastic policy, full episodes) and the policy file
    actor.eval()
    evaluator.close()
    final_evaluator = Evaluator(
        cfg.robot,
        actor,
        num_worlds=min(cfg.final_eval_episodes, 64),
        num_threads=threads,
        max_episode_steps=cfg.max_episode_steps,
        **eval_body,
    )
    with tqdm(total=cfg.final_eval_episodes, desc="final evaluation", unit="ep", disable=not progress) as ebar:

        def tick(done: int) -> None:
            ebar.update(done - ebar.n)

        final = evaluate_policy(
            final_evaluator, cfg.final_eval_episodes, seed=cfg.seed + FINAL_SEED_OFFSET, progress=tick
        )
    final_evaluator.close()
    # settings changed by --resume (iteration: where the change took effect): with them the
    # config above reproduces the run
    results = {**final, "frames": frames, "wall_time_s": wall, "iterations": iteration, "resumes": changes}
    if init_info is not None:  # frames and wall time above are this run's own
        results["init_from"] = init_info
    policy_path = os.path.join(out, "policy.pt")
    save_policy(policy_path, actor, spec, robot=cfg.robot, config=config_to_dict(cfg), results=results)
    write_json(os.path.join(out, "results.json"), results)
    return {**results, "policy_path": policy_path, "robot": cfg.robot}


def make_sampler(cfg: PPOConfig) -> BodySampler | None:
    """The body sampler of ``--morph`` (None for ``none``): seeded from the run's seed."""
    if cfg.morph == "none":
        return None
    from torchrl_abs.morphology import BodyShapeSpace

    space = BodyShapeSpace(cfg.robot, cfg.morph_attack, cfg.morph_eps)
    archive, share = None, 0.0  # uniform: the box only
    if cfg.morph == "adversarial":
        # --morph-mirror: every body (known or found) enters with its mirror image
        archive = BodyArchive(cfg.morph_archive, mirror_names=space.names if cfg.morph_mirror else None)
        for body in cfg.morph_init_bodies:  # iteration -1: known before training (a resumed run reloads its archive)
            archive.add(body["delta"], body["fitness"], -1)
        share = cfg.morph_share
    return BodySampler(
        space.dim,
        cfg.morph_eps,
        share=share,
        archive=archive,
        seed=cfg.seed + MORPH_SEED_OFFSET,
        vertices=cfg.morph_vertices,
    )


def _attack_current_policy(cfg: PPOConfig, actor, archive: BodyArchive, iteration: int) -> dict:
    """Attack the current policy with the ``morph_*`` budget (DE/CMA-ES, or the vertex sweep); the
    bodies found join the archive. The training's torch RNG is left as it was (the attack draws
    its own)."""
    index = iteration // cfg.morph_every
    search = _sweep_current_policy if cfg.morph_optimizer == "vertices" else _search_current_policy
    rng = torch.get_rng_state()
    t0 = time.perf_counter()
    actor.eval()
    try:
        row = search(cfg, actor, archive, iteration, index)
    finally:
        actor.train()
        torch.set_rng_state(rng)
        torch.set_num_threads(1)
    return {**row, "morph/archive_size": len(archive), "time/attack": time.perf_counter() - t0}


def _search_current_policy(cfg: PPOConfig, actor, archive: BodyArchive, iteration: int, index: int) -> dict:
    """``--morph-optimizer de|cmaes``: one small attack (:func:`~torchrl_abs.attack.run_attack`)
    from the ``morph_seed`` strongest archived bodies; its best body joins the archive (with its
    mirror image under ``--morph-mirror``)."""
    from torchrl_abs.attack import run_attack

    result = run_attack(attack_config(cfg, index, archive.strongest(cfg.morph_seed)), policy=actor)
    attacked = result.attacked_reward["mean"]
    archive.add(result.delta_best, attacked, iteration)
    return {
        "morph/attack_clean": result.clean_reward["mean"],
        "morph/attack_return": attacked,
        "morph/attack_reduction_percent": result.reduction_percent,
    }


#: episode seeds of the training's vertex sweeps (--morph-optimizer vertices): the k-th sweep plays
#: seeds VERTEX_SWEEP_SEED + k * morph_episodes + (0 .. morph_episodes - 1), apart from the seeds
#: of evaluate.py (20000+) and of robustness.py's vertex check (40000+, 50000+)
VERTEX_SWEEP_SEED = 1_000_000


def _sweep_current_policy(cfg: PPOConfig, actor, archive: BodyArchive, iteration: int, index: int) -> dict:
    """``--morph-optimizer vertices``: every vertex of the box, ``morph_episodes`` episodes each on
    this sweep's common seeds; the ``morph_top`` worst join the archive (worst last, so that it is
    the most recent), each with its mirror image under ``--morph-mirror``."""
    from torchrl_abs.morphology import BodyShapeSpace
    from torchrl_abs.robust import sweep_vertices

    episodes = 2 ** BodyShapeSpace(cfg.robot, cfg.morph_attack, cfg.morph_eps).dim * cfg.morph_episodes
    evaluator = Evaluator(
        cfg.robot,
        actor,
        attack=cfg.morph_attack,
        eps=cfg.morph_eps,
        num_worlds=min(256, episodes),
        num_threads=cfg.threads or None,
        max_episode_steps=cfg.max_episode_steps,
    )
    try:
        seed = VERTEX_SWEEP_SEED + index * cfg.morph_episodes
        signs, returns = sweep_vertices(evaluator, cfg.morph_eps, cfg.morph_episodes, seed)
    finally:
        evaluator.close()
    order = np.argsort(returns, kind="stable")
    for i in order[: cfg.morph_top][::-1]:
        archive.add(cfg.morph_eps * signs[i], float(returns[i]), iteration)
    return {
        "morph/attack_return": float(returns[order[0]]),
        "morph/vertex_mean": float(returns.mean()),
        "morph/vertex_top_mean": float(returns[order[: cfg.morph_top]].mean()),
    }


def _latest(history: list[dict], key: str) -> float:
    """The last value of ``key`` in the history (NaN before the first)."""
    return next((row[key] for row in reversed(history) if key in row), float("nan"))


class _StopRequest:
    """Within the context, the first SIGINT/SIGTERM only sets ``requested`` (the loop stops at the end
    of its iteration, after a checkpoint); a second one interrupts at once."""

    def __init__(self):
        self.requested = False
        self._previous = {}

    def _handle(self, signum, frame):
        if self.requested:
            raise KeyboardInterrupt
        self.requested = True

    def __enter__(self):
        import threading

        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                self._previous[sig] = signal.signal(sig, self._handle)
        return self

    def __exit__(self, *exc):
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)
        return False


if __name__ == "__main__":
    sys.exit(main())
