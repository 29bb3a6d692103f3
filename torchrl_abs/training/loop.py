"""The training loop as a library: PPO with TorchRL on the batched env (or TorchRL's own envs),
optionally over perturbed bodies.

    >>> from torchrl_abs.training import PPOConfig, train
    >>> cfg = PPOConfig.from_flat(robot="walker2d", total_frames=4096, num_worlds=8, rollout_steps=64,
    ...                           minibatch_size=256, eval_every=4, eval_episodes=2, final_eval_episodes=2)
    >>> result = train(cfg)  # doctest: +SKIP
    >>> result.metrics["return_mean"], result.actor  # doctest: +SKIP

:func:`run_training` is the loop itself; it writes no file (callbacks carry checkpoints, scalars
and history rows out). :func:`~torchrl_abs.training.run.train` wraps it with a run folder.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import torch
from torchrl.collectors import Collector
from torchrl.data import LazyTensorStorage, ReplayBuffer
from torchrl.data.replay_buffers.samplers import SamplerWithoutReplacement
from torchrl.envs import RewardSum, TransformedEnv
from torchrl.objectives import ClipPPOLoss
from torchrl.objectives.value import GAE
from tqdm import tqdm

from torchrl_abs.checkpoint import StopRequest
from torchrl_abs.envs import MultiBodyEnv
from torchrl_abs.evaluation import evaluate_policy, make_evaluator
from torchrl_abs.morphology import BodyShapeSpace
from torchrl_abs.policies import ObservationNormalizer, PolicySpec, actor_log_std, make_actor, make_critic
from torchrl_abs.robust import BodyArchive, BodySampler
from torchrl_abs.seeds import EVAL_SEED_OFFSET, FINAL_SEED_OFFSET, MORPH_SEED_OFFSET
from torchrl_abs.training.adversary import make_adversary
from torchrl_abs.training.config import PPOConfig
from torchrl_abs.training.envs import body_settings, make_train_env
from torchrl_abs.training.resume import load_rollout_state, rollout_state

__all__ = ["DEFAULT", "ReturnScaler", "TrainResult", "make_sampler", "run_training", "widen_inputs"]

#: "the config's own" for :func:`run_training`'s sampler and adversary (``None`` means none)
DEFAULT = object()


@dataclass
class TrainResult:
    """What a training run returns.

    Attributes:
        actor: the trained policy (a TorchRL ``ProbabilisticActor``, in eval mode).
        critic: its value network.
        spec: the policy's architecture (:class:`~torchrl_abs.policies.PolicySpec`).
        metrics: the final evaluation (``return_mean``, ``fall_rate``, ...) with ``frames``,
            ``wall_time_s``, ``iterations``, ``resumes`` (settings changed by a resume),
            ``max_episode_steps`` (of every evaluation), ``resumed_at`` (each resume's iteration,
            frames and whether it continued the episodes in flight exactly) and ``init_from``.
        history: one row per iteration (training, evaluation, timing, morph metrics).
        config: the settings it ran with.
        policy_path: the policy file, when the run had a folder.
    """

    actor: object
    critic: object
    spec: PolicySpec
    metrics: dict
    history: list[dict] = field(default_factory=list)
    config: PPOConfig | None = None
    policy_path: str | None = None


def run_training(
    cfg: PPOConfig,
    *,
    state: dict | None = None,
    changes: list | None = None,
    init: dict | None = None,
    sampler=DEFAULT,
    adversary=DEFAULT,
    checkpoint_fn: Callable[[dict], None] | None = None,
    logger=None,
    progress_fn: Callable[[dict], None] | None = None,
    progress: bool = False,
) -> TrainResult:
    """The training loop of a validated ``cfg``: collect, update, evaluate, repeat; then the final
    evaluation. Writes no file itself: ``checkpoint_fn(payload)`` gets every checkpoint (each
    ``checkpoint_every`` iterations, on Ctrl-C and at the end), ``logger`` (a TorchRL logger) every
    scalar, ``progress_fn(row)`` every history row.

    ``state``: a checkpoint to continue from; ``init``: :func:`~torchrl_abs.training.run.load_init_state`'s
    weights to start from; ``sampler`` and ``adversary``: the body sampler and the in-training adversary
    (default: :func:`make_sampler` and :func:`~torchrl_abs.training.adversary.make_adversary` of ``cfg``;
    ``None``: none). On SIGINT/SIGTERM the finished iterations are checkpointed and
    ``KeyboardInterrupt`` raised (:class:`~torchrl_abs.checkpoint.StopRequest`); a checkpoint of the
    batched env holds its episodes in flight (:mod:`~torchrl_abs.training.resume`), so that a run
    resumed from it is the uninterrupted run bit for bit. The torch thread count is restored when it
    returns.
    """
    threads_before = torch.get_num_threads()
    try:
        torch.manual_seed(cfg.seed)
        # Collection: the physics threads use the cores and the policy sees one small batch per step,
        # so torch gets one thread. The update runs while the physics is idle: it gets all of them
        # (1.85x faster for Humanoid's 256x256 nets on 2 cores).
        torch.set_num_threads(1)
        sampler = make_sampler(cfg) if sampler is DEFAULT else sampler
        adversary = make_adversary(cfg) if adversary is DEFAULT else adversary
        run = _Run(cfg, sampler, adversary, list(changes or []))
        run.restore(state, init)
        run.start(state)
        run.iterate(checkpoint_fn, logger, progress_fn, progress)
        return run.finish(progress)
    finally:
        torch.set_num_threads(threads_before)


class _Run:
    """One training run's parts (envs, networks, optimiser, collector) and its progress, the loop's
    steps as methods: build (the constructor), :meth:`restore` (a checkpoint or ``--init-from``),
    :meth:`start` (the collector), :meth:`iterate` (collect, update, evaluate, checkpoint) and
    :meth:`finish` (the final evaluation)."""

    def __init__(self, cfg: PPOConfig, sampler, adversary, changes: list):
        self.cfg, self.sampler, self.adversary, self.changes = cfg, sampler, adversary, changes
        self.threads = cfg.env.threads or None
        self.update_threads = cfg.env.threads or os.cpu_count() or 1
        self.iteration, self.frames, self.wall = 0, 0, 0.0
        self.history: list[dict] = []
        self.resumed: list[dict] = []
        self.init_info = None
        self._make_envs()
        self._make_networks()
        self._make_update()

    # ------------------------------------------------------------------ build
    def _make_envs(self) -> None:
        """The training env (evaluation always on the batched env: the same task, bit for bit) and the
        policy's architecture, read from a one-world probe."""
        cfg = self.cfg
        self.episode = {"num_threads": self.threads, "max_episode_steps": cfg.env.max_episode_steps}
        self.base_env = make_train_env(cfg, self.episode, self.sampler)
        if isinstance(self.base_env, TransformedEnv):  # --morph: one transformed env, not two nested
            self.base_env.append_transform(RewardSum())
            self.env = self.base_env
        else:
            self.env = TransformedEnv(self.base_env, RewardSum())
        probe = MultiBodyEnv(cfg.robot, num_worlds=1, **body_settings(cfg), **self.episode)  # observation, action sizes
        low, high = probe.action_spec.low[0], probe.action_spec.high[0]
        self.spec = PolicySpec(
            obs_dim=probe.obs_dim,
            act_dim=probe.nu,
            action_low=tuple(low.tolist()),
            action_high=tuple(high.tolist()),
            hidden=tuple(cfg.ppo.hidden),
            activation=cfg.ppo.activation,
            init_log_std=cfg.ppo.init_log_std,
            mute_constant_obs=True,  # features constant in training (body masses) carry no information
            body_observation=(cfg.morph.attack, cfg.morph.eps) if cfg.morph.observe_body else None,
        )
        probe.close()

    def _make_networks(self) -> None:
        """The actor, the critic (sharing one observation normaliser) and the periodic evaluator."""
        cfg, spec = self.cfg, self.spec
        self.normalizer = ObservationNormalizer(spec.obs_dim, mute_constant=spec.mute_constant_obs)
        self.actor = make_actor(spec, self.normalizer)
        self.actor.policy_spec = spec  # what the evaluators read (e.g. that it observes its body)
        self.critic = make_critic(spec, self.normalizer)
        self.log_std = actor_log_std(self.actor)
        # a policy that observes its body is evaluated in its own body-shape space (on the clean body)
        self.eval_body = {"attack": cfg.morph.attack, "eps": cfg.morph.eps} if cfg.morph.observe_body else {}
        # evaluation on the project's one episode loop (the attack's Evaluator): same seeds every time
        self.evaluator = self._evaluator(cfg.eval_episodes)

    def _evaluator(self, episodes: int):
        """An evaluator of the actor: always the batched env (the task is Gymnasium's bit for bit)."""
        return make_evaluator(
            self.cfg.robot,
            self.actor,
            worlds=min(episodes, 64),
            threads=self.threads,
            max_episode_steps=self.cfg.env.max_episode_steps,
            **self.eval_body,
        )

    def _make_update(self) -> None:
        """The PPO loss, the advantage, the optimiser and the reward scaler."""
        ppo = self.cfg.ppo
        self.loss_module = ClipPPOLoss(
            actor_network=self.actor,
            critic_network=self.critic,
            clip_epsilon=ppo.clip_epsilon,
            entropy_bonus=ppo.entropy_coef > 0,
            entropy_coeff=ppo.entropy_coef,
            critic_coeff=ppo.critic_coef,
            loss_critic_type="l2",
            normalize_advantage=True,
        )
        self.advantage = GAE(gamma=ppo.gamma, lmbda=ppo.gae_lambda, value_network=self.critic, average_gae=False)
        self.optim = torch.optim.Adam(self.loss_module.parameters(), lr=ppo.lr, eps=1e-5)
        self.scaler = ReturnScaler(self.cfg.env_rows, ppo.gamma)

    # ------------------------------------------------------------------ where the run starts
    def restore(self, state: dict | None, init: dict | None) -> None:
        """Continue from the checkpoint ``state``, or start from ``init``'s weights (``--init-from``)."""
        cfg = self.cfg
        if state is not None:
            self.actor.load_state_dict(state["actor"])
            self.critic.load_state_dict(state["critic"])
            self.optim.load_state_dict(state["optim"])
            self.scaler.load_state_dict(state["scaler"])
            self.iteration, self.frames, self.wall = state["iteration"], state["frames"], state["wall"]
            self.history = list(state["history"])
            self.resumed = list(state.get("resumed", []))
            if state.get("rollout") is None:  # TorchRL's envs (or an older checkpoint): new episodes
                self._restore_streams(state)
                self.base_env.set_seed(cfg.seed + self.iteration)
            bound = cfg.log_std_bound(self.iteration)
            if bound is not None:  # a lowered cap holds from the resumed iteration on (also for a finished run)
                with torch.no_grad():
                    self.log_std.clamp_(max=bound)
            self.init_info = state.get("init_from")
        elif init is not None:  # --init-from: the weights and statistics of another run, all else fresh
            theirs_actor, theirs_critic = init["state"]["actor"], init["state"]["critic"]
            if init["widen"]:  # --observe-body from a blind run: the body inputs start with no effect
                added = self.spec.obs_dim - theirs_actor[next(k for k in theirs_actor if k.endswith(".loc"))].shape[0]
                theirs_actor = widen_inputs(theirs_actor, self.actor.state_dict(), added, "actor")
                theirs_critic = widen_inputs(theirs_critic, self.critic.state_dict(), added, "critic")
            self.actor.load_state_dict(theirs_actor)
            self.critic.load_state_dict(theirs_critic)
            theirs = init["state"]["scaler"]
            self.scaler.load_state_dict({**theirs, "ret": torch.zeros_like(self.scaler.ret)})  # running returns restart
            self.init_info = init["info"]

    def _restore_streams(self, state: dict) -> None:
        """torch's random stream, and the same stream of bodies and the same archive."""
        torch.set_rng_state(state["torch_rng"])
        if self.sampler is not None:
            self.sampler.load_state_dict(state["morph"])

    def start(self, state: dict | None) -> None:
        """The collector and the minibatch buffer; a checkpoint of the batched env puts its episodes in
        flight back (after the collector's reset), and a resume is recorded with whether it was exact."""
        cfg = self.cfg
        self.collector = Collector(
            self.env,
            self.actor,
            frames_per_batch=cfg.frames_per_batch,
            total_frames=-1,
            auto_register_policy_transforms=False,
        )
        self.buffer = ReplayBuffer(
            storage=LazyTensorStorage(cfg.frames_per_batch),
            sampler=SamplerWithoutReplacement(),
            batch_size=cfg.ppo.minibatch_size,
        )
        exact = False  # whether the episodes in flight at the checkpoint continue bit for bit
        if state is not None and state.get("rollout") is not None:  # the batched env: after the collector's reset
            exact = load_rollout_state(self.env, self.collector, self.buffer, state["rollout"])
            self._restore_streams(state)
        if state is not None and self.iteration < cfg.iterations:  # where this run was resumed, and how
            self.resumed.append({"iteration": self.iteration, "frames": self.frames, "exact": exact})

    # ------------------------------------------------------------------ the loop
    def iterate(self, checkpoint_fn, logger, progress_fn, progress: bool) -> None:
        """Collect, update, evaluate until ``cfg.iterations``; a checkpoint every ``checkpoint_every``
        iterations, on Ctrl-C (then ``KeyboardInterrupt``) and at the end."""
        cfg = self.cfg
        bar = tqdm(
            total=cfg.iterations, initial=self.iteration, desc=f"ppo {cfg.robot}", unit="it", disable=not progress
        )
        t_start = time.perf_counter() - self.wall
        collect_t0 = time.perf_counter()
        with StopRequest() as stop:
            for data in self.collector if self.iteration < cfg.iterations else ():  # a finished run: to its policy
                if self.iteration >= cfg.iterations:
                    break
                t_collect = time.perf_counter() - collect_t0
                t0 = time.perf_counter()
                data, raw_reward, ended = self._collected(data)
                losses = self._update(data)
                t_update = time.perf_counter() - t0
                row = self._row(raw_reward, ended, losses, bar, {"time/collect": t_collect, "time/update": t_update})
                self.wall = time.perf_counter() - t_start
                row["time/wall"] = self.wall
                self.history.append(row)
                self._publish(row, logger, progress_fn, bar, fps=data.numel() / (t_collect + t_update))
                if self.iteration % cfg.checkpoint_every == 0 or stop.requested:  # Ctrl-C / SIGTERM: keep them
                    self._checkpoint(checkpoint_fn)
                if stop.requested:
                    bar.close()
                    self.collector.shutdown()
                    raise KeyboardInterrupt
                if self.iteration >= cfg.iterations:  # done: no further collection (it would draw bodies, noise)
                    break
                self.collector.update_policy_weights_()
                collect_t0 = time.perf_counter()
        bar.close()
        rollout = rollout_state(self.env, self.collector, self.buffer)
        self.collector.shutdown()
        self._checkpoint(checkpoint_fn, rollout)

    def _collected(self, data):
        """A collected batch as ``[B, T]`` with its rewards scaled, the raw rewards and the returns of the
        episodes that ended in it."""
        self.frames += data.numel()
        if data.ndim == 1:  # one GymEnv: [T] -> [1, T]
            data = data.unsqueeze(0)
        done = data["next", "done"].squeeze(-1)
        ended = data["next", "episode_reward"].squeeze(-1)[done]
        raw_reward = data["next", "reward"]
        if self.cfg.ppo.scale_rewards:
            data["next", "reward"] = self.scaler(raw_reward.squeeze(-1), done).unsqueeze(-1)
        return data, raw_reward, ended

    def _update(self, data) -> dict:
        """PPO's epochs of minibatch updates on one batch (with all the torch threads), then the
        observation statistics; the iteration is done. Returns the last minibatch's losses."""
        cfg, optim = self.cfg, self.optim
        if cfg.ppo.anneal_lr:
            for group in optim.param_groups:
                group["lr"] = cfg.ppo.lr * (1.0 - self.iteration / cfg.iterations)
        bound = cfg.log_std_bound(self.iteration + 1)
        torch.set_num_threads(self.update_threads)
        for _ in range(cfg.ppo.epochs):
            with torch.no_grad():
                self.advantage(data)
            self.buffer.extend(data.reshape(-1))
            for _ in range(cfg.frames_per_batch // cfg.ppo.minibatch_size):
                batch = self.buffer.sample()
                losses = self.loss_module(batch)
                total = losses["loss_objective"] + losses["loss_critic"] + losses.get("loss_entropy", 0.0)
                optim.zero_grad(set_to_none=True)
                total.backward()
                torch.nn.utils.clip_grad_norm_(self.loss_module.parameters(), cfg.ppo.max_grad_norm)
                optim.step()
                if bound is not None:  # projection onto the log-std cap
                    with torch.no_grad():
                        self.log_std.clamp_(max=bound)
        torch.set_num_threads(1)
        self.normalizer.update(data["observation"])  # after the update: fixed during collect + update
        self.iteration += 1
        return losses

    def _row(self, raw_reward, ended, losses: dict, bar, times: dict) -> dict:
        """The iteration's history row: training numbers, the body sampler's counts, the adversary's
        attack (every ``morph_every`` iterations) and the periodic evaluation."""
        cfg, iteration = self.cfg, self.iteration
        row = {
            "iteration": iteration,
            "frames": self.frames,
            **times,
            "train/reward": float(raw_reward.mean()),
            "train/loss_objective": float(losses["loss_objective"].detach()),
            "train/loss_critic": float(losses["loss_critic"].detach()),
            "train/lr": self.optim.param_groups[0]["lr"],
            "train/log_std": float(self.log_std.detach().mean()),
        }
        if len(ended):
            row["train/episode_return"] = float(ended.mean())
        if self.sampler is not None:
            row["morph/bodies_drawn"] = self.sampler.drawn
            row["morph/from_archive"] = self.sampler.from_archive
            row["morph/at_vertices"] = self.sampler.at_vertices
        if self.adversary is not None and iteration % cfg.morph.every == 0:
            bar.set_description(f"ppo {cfg.robot}: attacking the policy")  # 30-100 s without a tick
            row.update(self.adversary(self.actor, self.sampler.archive, iteration))
            bar.set_description(f"ppo {cfg.robot}")
        if iteration % cfg.eval_every == 0 or iteration == cfg.iterations:
            self.actor.eval()
            ev = evaluate_policy(self.evaluator, cfg.eval_episodes, seed=cfg.seed + EVAL_SEED_OFFSET)
            self.actor.train()
            row.update({f"eval/{k}": v for k, v in ev.items()})
        return row

    def _publish(self, row: dict, logger, progress_fn, bar, fps: float) -> None:
        """The row to the logger, ``progress_fn`` and the progress bar."""
        if logger is not None:
            for k, v in row.items():
                if k not in ("iteration", "frames"):
                    logger.log_scalar(k, v, step=self.frames)
        if progress_fn is not None:
            progress_fn(row)
        bar.update(1)
        bar.set_postfix(  # the latest values: episodes end and evaluations run only on some iterations
            ret=f"{_latest(self.history, 'train/episode_return'):.0f}",
            eval=f"{_latest(self.history, 'eval/return_mean'):.0f}",
            fps=f"{fps:.0f}",
        )

    def _checkpoint(self, checkpoint_fn, rollout=DEFAULT) -> None:
        """``checkpoint_fn`` of everything the run continues from: the networks, the optimiser, the
        streams and the episodes in flight (``rollout``; default: the collector's now)."""
        if rollout is DEFAULT:
            rollout = rollout_state(self.env, self.collector, self.buffer)
        payload = {
            "config": self.cfg.to_dict(),
            "actor": self.actor.state_dict(),
            "critic": self.critic.state_dict(),
            "optim": self.optim.state_dict(),
            "scaler": self.scaler.state_dict(),
            "iteration": self.iteration,
            "frames": self.frames,
            "wall": self.wall,
            "history": self.history,
            "changes": self.changes,
            "torch_rng": torch.get_rng_state(),
            "morph": None if self.sampler is None else self.sampler.state_dict(),
            "init_from": self.init_info,
            "rollout": rollout,  # the episodes in flight: a resumed run continues them
            "resumed": self.resumed,
        }
        if checkpoint_fn is not None:
            checkpoint_fn(payload)

    # ------------------------------------------------------------------ the end
    def finish(self, progress: bool) -> TrainResult:
        """The final evaluation (stochastic policy, full episodes) and the result."""
        cfg = self.cfg
        self.actor.eval()
        self.evaluator.close()
        final_evaluator = self._evaluator(cfg.final_eval_episodes)
        with tqdm(total=cfg.final_eval_episodes, desc="final evaluation", unit="ep", disable=not progress) as ebar:

            def tick(done: int) -> None:
                ebar.update(done - ebar.n)

            final = evaluate_policy(
                final_evaluator, cfg.final_eval_episodes, seed=cfg.seed + FINAL_SEED_OFFSET, progress=tick
            )
        final_evaluator.close()
        # settings changed by --resume (iteration: where the change took effect): with them the
        # config above reproduces the run
        results = {
            **final,
            "frames": self.frames,
            "wall_time_s": self.wall,
            "iterations": self.iteration,
            "resumes": self.changes,
        }
        # every evaluation of the run is of episodes of this length; the resumes from a checkpoint
        # (exact: the episodes in flight continued bit for bit, see docs/training.md)
        results.update(max_episode_steps=cfg.env.max_episode_steps, resumed_at=self.resumed)
        if self.init_info is not None:  # frames and wall time above are this run's own
            results["init_from"] = self.init_info
        return TrainResult(
            actor=self.actor, critic=self.critic, spec=self.spec, metrics=results, history=self.history, config=cfg
        )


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


def make_sampler(cfg: PPOConfig) -> BodySampler | None:
    """The body sampler of ``--morph`` (None for ``none``): seeded from the run's seed."""
    if cfg.morph.mode == "none":
        return None

    space = BodyShapeSpace(cfg.robot, cfg.morph.attack, cfg.morph.eps)
    archive, share = None, 0.0  # uniform: the box only
    if cfg.morph.mode == "adversarial":
        # --morph-mirror: every body (known or found) enters with its mirror image
        archive = BodyArchive(cfg.morph.archive, mirror_names=space.names if cfg.morph.mirror else None)
        for body in cfg.morph.init_bodies:  # iteration -1: known before training (a resumed run reloads its archive)
            archive.add(body["delta"], body["fitness"], -1)
        share = cfg.morph.share
    return BodySampler(
        space.dim,
        cfg.morph.eps,
        share=share,
        archive=archive,
        seed=cfg.seed + MORPH_SEED_OFFSET,
        vertices=cfg.morph.vertices,
    )


class ReturnScaler:
    """Divide rewards by the running std of the discounted return (as Gymnasium's NormalizeReward).

    State is plain tensors so that it checkpoints with the run.
    """

    def __init__(self, num_worlds: int, gamma: float):
        self.gamma = gamma
        self.ret = torch.zeros(num_worlds, dtype=torch.float64)
        self.mean = torch.zeros((), dtype=torch.float64)
        self.var = torch.ones((), dtype=torch.float64)
        self.count = torch.tensor(1e-4, dtype=torch.float64)

    def __call__(self, reward: torch.Tensor, done: torch.Tensor) -> torch.Tensor:
        """reward, done: (B, T) -> scaled reward (B, T)."""
        r, d = reward.to(torch.float64), done.to(torch.float64)
        rets = torch.empty_like(r)
        for t in range(r.shape[1]):
            self.ret = self.ret * self.gamma + r[:, t]
            rets[:, t] = self.ret
            self.ret = self.ret * (1 - d[:, t])
        n, m, v = rets.numel(), rets.mean(), rets.var(unbiased=False)
        total = self.count + n
        delta = m - self.mean
        self.mean = self.mean + delta * n / total
        self.var = (self.var * self.count + v * n + delta**2 * self.count * n / total) / total
        self.count = total
        return (r / torch.sqrt(self.var + 1e-8)).to(reward.dtype)

    def state_dict(self) -> dict:
        return {"ret": self.ret, "mean": self.mean, "var": self.var, "count": self.count}

    def load_state_dict(self, state: dict) -> None:
        self.ret, self.mean, self.var, self.count = state["ret"], state["mean"], state["var"], state["count"]


def _latest(history: list[dict], key: str) -> float:
    """The last value of ``key`` in the history (NaN before the first)."""
    return next((row[key] for row in reversed(history) if key in row), float("nan"))
