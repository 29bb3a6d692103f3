"""A policy nobody here trained: Stable-Baselines3 PPO on Walker2d-v5 with SB3's own training loop.

    python benchmarks/sb3_walker2d.py --out runs/sb3-walker2d --minutes 35

rl-baselines3-zoo's tuned PPO hyperparameters for Walker2d (``hyperparams/ppo.yml``: one env,
VecNormalize, n_steps 512, batch 32, 20 epochs, lr 5.05e-5, clip 0.1, ent 5.85e-4, vf 0.872,
max_grad_norm 1, gae 0.95, log_std_init -2, 256x256 ReLU, no orthogonal init; 1M steps), run
for at most ``--minutes`` of wall time (the zoo's 1M steps if they fit). Writes ``model.zip``
(SB3's ``model.save``), ``vecnormalize.pkl`` (``VecNormalize.save``) and ``training.json``
(steps, wall time, SB3's own ``evaluate_policy`` on plain Gymnasium).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

import gymnasium
import torch


def make_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", required=True)
    p.add_argument("--minutes", type=float, default=35.0, help="wall-time cap of the training (default: 35)")
    p.add_argument("--steps", type=int, default=1_000_000, help="the zoo's budget (default: 1M)")
    p.add_argument("--seed", type=int, default=0)
    return p


def main(argv: list[str] | None = None) -> int:
    args = make_parser().parse_args(argv)

    from stable_baselines3 import PPO  # noqa: PLC0415 (the peer: SB3, a dev extra)
    from stable_baselines3.common.callbacks import BaseCallback  # noqa: PLC0415 (the peer: SB3, a dev extra)
    from stable_baselines3.common.evaluation import evaluate_policy  # noqa: PLC0415 (the peer: SB3, a dev extra)
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize  # noqa: PLC0415 (the peer: SB3, a dev extra)

    torch.set_num_threads(1)
    os.makedirs(args.out, exist_ok=True)
    venv = VecNormalize(DummyVecEnv([lambda: gymnasium.make("Walker2d-v5")]), gamma=0.99)
    model = PPO(
        "MlpPolicy",
        venv,
        n_steps=512,
        batch_size=32,
        gamma=0.99,
        learning_rate=5.05041e-05,
        ent_coef=0.000585045,
        clip_range=0.1,
        n_epochs=20,
        gae_lambda=0.95,
        max_grad_norm=1.0,
        vf_coef=0.871923,
        policy_kwargs=dict(
            log_std_init=-2, ortho_init=False, activation_fn=torch.nn.ReLU, net_arch=dict(pi=[256, 256], vf=[256, 256])
        ),
        seed=args.seed,
        device="cpu",
        verbose=0,
    )
    deadline = time.time() + args.minutes * 60

    class Stop(BaseCallback):
        def _on_step(self) -> bool:
            if self.num_timesteps % 20_480 == 0:
                model.save(os.path.join(args.out, "model.zip"))
                venv.save(os.path.join(args.out, "vecnormalize.pkl"))
                print(f"{self.num_timesteps} steps, {(time.time() - t0) / 60:.1f} min", file=sys.stderr, flush=True)
            return time.time() < deadline

    t0 = time.time()
    model.learn(args.steps, callback=Stop())
    wall = time.time() - t0
    model.save(os.path.join(args.out, "model.zip"))
    venv.save(os.path.join(args.out, "vecnormalize.pkl"))
    # SB3's own evaluation on plain Gymnasium, with the frozen statistics (deterministic=False: sampled actions)
    venv.training, venv.norm_reward = False, False
    mean, std = evaluate_policy(model, venv, n_eval_episodes=50, deterministic=False)
    info = {"steps": int(model.num_timesteps), "wall_s": wall, "sb3_evaluate_policy": {"mean": mean, "std": std}}
    with open(os.path.join(args.out, "training.json"), "w") as f:
        json.dump(info, f, indent=2)
    print(json.dumps(info))
    return 0


if __name__ == "__main__":
    sys.exit(main())
