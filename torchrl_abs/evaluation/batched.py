"""Evaluate bodies under a fixed policy: N perturbations x M episodes -> TensorDict [N, M].

    >>> import torch
    >>> from torchrl_abs import load_policy
    >>> from torchrl_abs.evaluation import Evaluator
    >>> ev = Evaluator("walker2d", load_policy("walker2d"), attack="length", eps=0.05, max_episode_steps=100)
    >>> deltas = torch.tensor([[0.0] * 7, [0.05] * 7])   # (N, D): the clean body, every part 5% longer
    >>> out = ev.evaluate(deltas, episodes=3)            # M = 3 episodes of each body
    >>> out["return"].shape                              # [N, M]; out["return"].mean(-1) is the fitness
    torch.Size([2, 3])

All N x M episodes run on one :class:`~torchrl_abs.envs.MultiBodyEnv` of B worlds: each
world plays an episode of its own body; when it ends, the world is reset with the next
pending episode (its body arrives with the reset), and at the end idle worlds are frozen
(not simulated). Every episode is reproducible on its own: its reset noise and the policy's
action noise come from its episode seed (an action-noise table drawn from it), whatever world
or batch it ran in. Give every candidate the same seeds (common random numbers) to compare
bodies on the same noise.
"""

from __future__ import annotations

import torch
from tensordict import TensorDict
from torchrl.envs import step_mdp

from torchrl_abs.envs import MultiBodyEnv
from torchrl_abs.envs.batched import BODY_CACHE_BYTES
from torchrl_abs.evaluation.base import WORLD_BYTES, EpisodeNoise, body_capacity, check_memory
from torchrl_abs.keys import DELTA_KEY, SEED_KEY
from torchrl_abs.morphology import body_model
from torchrl_abs.policies.adapters import as_policy

__all__ = ["Evaluator"]


class Evaluator:
    """Run batches of episodes of many bodies with one policy.

    Args:
        robot: robot of the batched env.
        policy: an actor from :func:`~torchrl_abs.policies.load_policy` / ``make_actor``, or any
            policy :func:`torchrl_abs.policies.adapters.as_policy` wraps (TensorDictModule, nn.Module,
            TorchScript, Stable-Baselines3 model, numpy callable).
        attack, eps: the body-shape space of the candidates.
        num_worlds: B, worlds simulated at once.
        deterministic: act with the policy's mode instead of sampling (default: sample, as
            the paper evaluates the stochastic policy).
        max_episode_steps: episode length.
        num_threads, backend, follow_body_height, render_assets, task_kwargs: passed to the env (e.g.
            ``terminate_when_unhealthy=False`` to keep simulating after a fall, as the videos do).

    This is the project's one episode loop: the attack, the held-out selection, the final
    evaluation, training-time evaluation (:func:`evaluate_policy`), ``recipes/evaluate.py`` and
    the videos (:func:`torchrl_abs.viz.record_episode`, through ``on_step``) all run it.
    """

    def __init__(
        self,
        robot: str,
        policy,
        *,
        attack: str = "length",
        eps: float = 0.05,
        num_worlds: int = 256,
        deterministic: bool = False,
        max_episode_steps: int = 1000,
        num_threads: int | None = None,
        backend: str = "auto",
        follow_body_height: bool = False,
        render_assets: bool = False,
        **task_kwargs,
    ):

        check_memory(num_worlds, max_episode_steps, body_model(robot, render_assets=False).model.nu)
        self.policy = as_policy(policy, deterministic=deterministic)
        if self.policy.robot is not None and self.policy.robot != robot:
            raise ValueError(f"policy is for robot {self.policy.robot!r}, the evaluator for {robot!r}")
        body = self.policy.body_observation
        if body is not None and body[0] != attack:
            raise ValueError(
                f"attack: the policy observes its body's {body[0]} deltas, so it is evaluated in that space "
                f"(attack {body[0]!r}), not {attack!r}"
            )
        self.env = MultiBodyEnv(
            robot,
            num_worlds=num_worlds,
            attack=attack,
            eps=eps,
            freeze_done=True,
            num_threads=num_threads,
            backend=backend,
            follow_body_height=follow_body_height,
            render_assets=render_assets,
            max_episode_steps=max_episode_steps,
            body_obs_scale=None if body is None else body[1],
            **task_kwargs,
        )
        self.policy.check_sizes(self.env.obs_dim, self.env.nu, robot)
        self.deterministic = bool(deterministic)
        self.noise = EpisodeNoise(max_episode_steps, self.env.nu)
        self.space = self.env.space
        self.steps_simulated = 0
        # distinct bodies in flight at once: the worlds hold one compiled model per body they run
        # (57-145 MB for the Unitree humanoids, mostly meshes); at most this many, the other worlds wait
        reserved = num_worlds * (WORLD_BYTES + max_episode_steps * self.env.nu * 4) + BODY_CACHE_BYTES
        per_body = int(self.env._nominal_model.nbuffer) * getattr(self.env.worlds, "model_copies", 1)
        self.max_bodies = body_capacity(per_body, reserved)

    def close(self) -> None:
        self.env.close()

    # ------------------------------------------------------------------ actions
    def actions(self, observation: torch.Tensor, base_noise: torch.Tensor) -> torch.Tensor:
        """Actions (B, A) of the policy for the given standard-normal base noise (B, A); see
        :mod:`torchrl_abs.policies.adapters` (the project's own actors are computed row by row, so that
        an episode does not depend on the batch it ran in)."""
        return self.policy.actions(observation, base_noise)

    # ------------------------------------------------------------------ episodes
    @torch.no_grad()
    def evaluate(self, deltas, episodes: int, seeds=None, progress=None, on_step=None) -> TensorDict:
        """Run ``episodes`` episodes of each body.

        Args:
            deltas: (N, D) perturbations.
            episodes: M.
            seeds: (N, M) int64 episode seeds; default ``m`` for every candidate (common
                random numbers over candidates).
            progress: optional callable ``progress(episodes_done)``.
            on_step: optional callable ``on_step(env, td)`` after every env step, with the
                step's TensorDict (``td["next", "reward"]``, ...) while the worlds still hold
                the new state (e.g. to render a frame).

        Returns:
            TensorDict [N, M]: ``return`` (float64), ``length``, ``fell`` (terminated before
            the time limit), ``unstable`` (the simulation diverged), ``x_velocity`` (mean
            forward velocity, m/s).

        Worlds take the episodes in order (candidate by candidate); at most :attr:`max_bodies`
        distinct bodies run at once (the rest of the worlds wait, holding the nominal model), and a
        world left without an episode gives its body back (:meth:`MultiBodyEnv.release`).
        """
        deltas = torch.as_tensor(self.space.validate(deltas, batch=True))
        N, M = deltas.shape[0], int(episodes)
        if M < 1:
            raise ValueError(f"episodes must be >= 1, got {episodes}")
        seeds = torch.arange(M).expand(N, M) if seeds is None else torch.as_tensor(seeds, dtype=torch.int64)
        if seeds.shape != (N, M):
            raise ValueError(f"seeds must have shape ({N}, {M}), got {tuple(seeds.shape)}")
        env, B = self.env, self.env.batch_size[0]
        queue = _EpisodeQueue(self, deltas, seeds)
        td = queue.assign(torch.arange(B))
        # worlds left without an episode (N * M < B, or bodies beyond the cap) start frozen
        if (queue.episode < 0).any():
            env.set_idle(torch.nonzero(queue.episode < 0).reshape(-1).numpy())
        while (queue.episode >= 0).any():
            active = queue.episode >= 0
            base = queue.noise[torch.arange(B), queue.t.clamp(max=self.noise.max_steps - 1)]
            td["action"] = self.actions(td["observation"], base)
            td = env.step(td)
            if on_step is not None:
                on_step(env, td)
            nxt = td["next"]
            self.steps_simulated += int(active.sum())
            finished = queue.account(active, nxt)
            td = step_mdp(td)
            if finished.any():
                worlds = torch.nonzero(finished).reshape(-1)
                queue.finish(worlds, nxt)
                if progress is not None:
                    progress(queue.done)
                if queue.next_episode < queue.total:  # the finished worlds and those waiting for room
                    td = queue.assign(torch.nonzero(queue.episode < 0).reshape(-1), td)
                else:
                    env.release(worlds.numpy())
        return TensorDict({k: v.reshape(N, M) for k, v in queue.out.items()}, batch_size=[N, M])

    def __enter__(self) -> Evaluator:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class _EpisodeQueue:
    """The episodes of one :meth:`Evaluator.evaluate` call and the worlds playing them:
    candidate by candidate, at most ``max_bodies`` distinct bodies at once, each world's running
    return, velocity and instability, and the finished episodes' results."""

    def __init__(self, evaluator: Evaluator, deltas: torch.Tensor, seeds: torch.Tensor):
        self.evaluator, self.env = evaluator, evaluator.env
        B = self.env.batch_size[0]
        self.M = seeds.shape[1]
        self.total = deltas.shape[0] * self.M
        self.out = {
            "return": torch.zeros(self.total, dtype=torch.float64),
            "length": torch.zeros(self.total, dtype=torch.int64),
            "fell": torch.zeros(self.total, dtype=torch.bool),
            "unstable": torch.zeros(self.total, dtype=torch.bool),
            "x_velocity": torch.zeros(self.total, dtype=torch.float64),
        }
        self.flat_delta = deltas.repeat_interleave(self.M, dim=0)
        self.flat_seed = seeds.reshape(-1)
        self.episode = torch.full((B,), -1, dtype=torch.long)  # episode each world plays, -1 idle
        self.t = torch.zeros(B, dtype=torch.long)
        self.ret = torch.zeros(B, dtype=torch.float64)
        self.vel = torch.zeros(B, dtype=torch.float64)
        self.unstable = torch.zeros(B, dtype=torch.bool)
        self.noise = torch.zeros((B, evaluator.noise.max_steps, self.env.nu))
        self.next_episode = 0
        self.done = 0
        self.cap = evaluator.max_bodies if evaluator.max_bodies is not None else self.total
        self.live: dict[int, int] = {}  # candidate -> worlds playing one of its episodes

    def assign(self, worlds: torch.Tensor, td=None):
        """Give ``worlds`` the next episodes, as long as their candidates fit the cap; the reset
        TensorDict (``td`` with those worlds reset)."""
        env, M, B = self.env, self.M, self.env.batch_size[0]
        n = 0
        while n < len(worlds) and self.next_episode + n < self.total:
            c = (self.next_episode + n) // M
            if c not in self.live and len(self.live) >= self.cap:
                break
            self.live[c] = self.live.get(c, 0) + 1
            n += 1
        waiting = worlds[n:]
        if len(waiting):
            env.release(waiting.numpy())  # idle until a body finishes, holding the nominal model
        worlds = worlds[:n]
        if n == 0:
            return td
        ids = torch.arange(self.next_episode, self.next_episode + n)
        self.next_episode += n
        self.episode[worlds] = ids
        self.t[worlds], self.ret[worlds], self.vel[worlds], self.unstable[worlds] = 0, 0.0, 0.0, False
        for w, e in zip(worlds.tolist(), ids.tolist(), strict=True):
            self.noise[w] = self.evaluator.noise.table(int(self.flat_seed[e]))
        delta = env.delta if td is None else td[DELTA_KEY].clone()
        delta = torch.as_tensor(delta).clone()
        delta[worlds] = self.flat_delta[ids]
        seed = torch.full((B,), -1, dtype=torch.int64)
        seed[worlds] = self.flat_seed[ids]
        mask = torch.zeros(B, 1, dtype=torch.bool)
        mask[worlds] = True
        self.evaluator.policy.reset(worlds, B)  # a recurrent policy forgets these worlds' memory
        reset = TensorDict({DELTA_KEY: delta, SEED_KEY: seed, "_reset": mask}, batch_size=[B])
        if td is not None:
            reset.update(td.exclude("_reset", DELTA_KEY, "episode_seed"))
        return env.reset(reset)

    def account(self, active: torch.Tensor, nxt) -> torch.Tensor:
        """Add a step's reward and velocity to the active worlds; the worlds whose episode ended."""
        B = self.env.batch_size[0]
        r = nxt["reward"].reshape(B).to(torch.float64)
        self.ret += torch.where(active, r, 0.0)
        self.vel += torch.where(active, nxt["info", "x_velocity"].reshape(B).to(torch.float64), 0.0)
        self.unstable |= active & nxt["info", "unstable"].reshape(B)
        self.t += active.long()
        return active & nxt["done"].reshape(B)

    def finish(self, worlds: torch.Tensor, nxt) -> None:
        """Record the episodes that ``worlds`` finished and free their candidates' room."""
        B, t, out = self.env.batch_size[0], self.t, self.out
        e = self.episode[worlds]
        out["return"][e] = self.ret[worlds]
        out["length"][e] = t[worlds]
        out["fell"][e] = nxt["terminated"].reshape(B)[worlds] & (t[worlds] < self.env.task.max_episode_steps)
        out["unstable"][e] = self.unstable[worlds]
        out["x_velocity"][e] = self.vel[worlds] / t[worlds].clamp(min=1)
        self.episode[worlds] = -1
        for c in (e // self.M).tolist():
            self.live[c] -= 1
            if self.live[c] == 0:
                del self.live[c]
        self.done += len(worlds)
