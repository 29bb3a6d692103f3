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
        total = N * M
        out = {
            "return": torch.zeros(total, dtype=torch.float64),
            "length": torch.zeros(total, dtype=torch.int64),
            "fell": torch.zeros(total, dtype=torch.bool),
            "unstable": torch.zeros(total, dtype=torch.bool),
            "x_velocity": torch.zeros(total, dtype=torch.float64),
        }
        flat_delta = deltas.repeat_interleave(M, dim=0)
        flat_seed = seeds.reshape(-1)

        episode = torch.full((B,), -1, dtype=torch.long)  # episode each world plays, -1 idle
        t = torch.zeros(B, dtype=torch.long)
        ret = torch.zeros(B, dtype=torch.float64)
        vel = torch.zeros(B, dtype=torch.float64)
        unstable = torch.zeros(B, dtype=torch.bool)
        noise = torch.zeros((B, self.noise.max_steps, env.nu))
        next_episode = 0

        cap = self.max_bodies if self.max_bodies is not None else total
        live: dict[int, int] = {}  # candidate -> worlds playing one of its episodes

        def assign(worlds: torch.Tensor, td=None):
            """Give ``worlds`` the next episodes, as long as their candidates fit ``cap``."""
            nonlocal next_episode
            n = 0
            while n < len(worlds) and next_episode + n < total:
                c = (next_episode + n) // M
                if c not in live and len(live) >= cap:
                    break
                live[c] = live.get(c, 0) + 1
                n += 1
            waiting = worlds[n:]
            if len(waiting):
                env.release(waiting.numpy())  # idle until a body finishes, holding the nominal model
            worlds = worlds[:n]
            if n == 0:
                return td, worlds
            ids = torch.arange(next_episode, next_episode + n)
            next_episode += n
            episode[worlds] = ids
            t[worlds], ret[worlds], vel[worlds], unstable[worlds] = 0, 0.0, 0.0, False
            for w, e in zip(worlds.tolist(), ids.tolist(), strict=True):
                noise[w] = self.noise.table(int(flat_seed[e]))
            delta = env.delta if td is None else td[DELTA_KEY].clone()
            delta = torch.as_tensor(delta).clone()
            delta[worlds] = flat_delta[ids]
            seed = torch.full((B,), -1, dtype=torch.int64)
            seed[worlds] = flat_seed[ids]
            mask = torch.zeros(B, 1, dtype=torch.bool)
            mask[worlds] = True
            self.policy.reset(worlds, B)  # a recurrent policy forgets these worlds' memory
            reset = TensorDict({DELTA_KEY: delta, SEED_KEY: seed, "_reset": mask}, batch_size=[B])
            if td is not None:
                reset.update(td.exclude("_reset", DELTA_KEY, "episode_seed"))
            return env.reset(reset), worlds

        td, _ = assign(torch.arange(B))
        # worlds left without an episode (N * M < B, or bodies beyond the cap) start frozen
        if (episode < 0).any():
            env.set_idle(torch.nonzero(episode < 0).reshape(-1).numpy())
        done_count = 0
        while (episode >= 0).any():
            active = episode >= 0
            base = noise[torch.arange(B), t.clamp(max=self.noise.max_steps - 1)]
            td["action"] = self.actions(td["observation"], base)
            td = env.step(td)
            if on_step is not None:
                on_step(env, td)
            nxt = td["next"]
            self.steps_simulated += int(active.sum())
            r = nxt["reward"].reshape(B).to(torch.float64)
            ret += torch.where(active, r, 0.0)
            vel += torch.where(active, nxt["info", "x_velocity"].reshape(B).to(torch.float64), 0.0)
            unstable |= active & nxt["info", "unstable"].reshape(B)
            t += active.long()
            finished = active & nxt["done"].reshape(B)
            td = step_mdp(td)
            if finished.any():
                worlds = torch.nonzero(finished).reshape(-1)
                e = episode[worlds]
                out["return"][e] = ret[worlds]
                out["length"][e] = t[worlds]
                out["fell"][e] = nxt["terminated"].reshape(B)[worlds] & (t[worlds] < env.task.max_episode_steps)
                out["unstable"][e] = unstable[worlds]
                out["x_velocity"][e] = vel[worlds] / t[worlds].clamp(min=1)
                episode[worlds] = -1
                for c in (e // M).tolist():
                    live[c] -= 1
                    if live[c] == 0:
                        del live[c]
                done_count += len(worlds)
                if progress is not None:
                    progress(done_count)
                if next_episode < total:  # the finished worlds and those waiting for room
                    pool = torch.nonzero(episode < 0).reshape(-1)
                    td, _ = assign(pool, td)
                else:
                    env.release(worlds.numpy())
        return TensorDict({k: v.reshape(N, M) for k, v in out.items()}, batch_size=[N, M])

    def __enter__(self) -> Evaluator:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
