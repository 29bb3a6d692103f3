"""Frames per second of our PPO training loop vs TorchRL's own PPO example setup, in one run.

    python benchmarks/ppo_speed.py --frames 65536

Ours: recipes/ppo_train.py with its tuned preset (batched env of 128 worlds, 5 epochs of
minibatch 4096). TorchRL's example setup (sota-implementations/ppo, MuJoCo config): one
``GymEnv("Walker2d-v5")``, ``Collector`` with 2048 frames per batch, ``ClipPPOLoss`` + ``GAE``,
10 epochs of minibatch 64, the same 64x64 networks, the same number of frames. Both include
collection and updates; start-up is excluded.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time

import torch
from torchrl.collectors import Collector
from torchrl.data import LazyTensorStorage, ReplayBuffer
from torchrl.data.replay_buffers.samplers import SamplerWithoutReplacement
from torchrl.envs import GymEnv
from torchrl.objectives import ClipPPOLoss
from torchrl.objectives.value import GAE

from torchrl_abs.policies import ObservationNormalizer, PolicySpec, make_actor, make_critic
from torchrl_abs.training import PPOConfig, train
from torchrl_abs.training.config import preset_values

HERE = os.path.dirname(os.path.abspath(__file__))


def ours(frames: int) -> float:
    with tempfile.TemporaryDirectory() as tmp:
        settings = dict(total_frames=frames, eval_every=100000, final_eval_episodes=1, max_episode_steps=1000)
        cfg = PPOConfig.from_flat(**preset_values(PPOConfig.preset, "walker2d"), **settings, robot="walker2d")
        train(cfg.validate(), tmp)  # the training library, with ppo_train.py's preset for the robot
        ckpt = torch.load(os.path.join(tmp, "checkpoint.pt"), weights_only=True)
    rows = ckpt["history"][1:]  # the first iteration includes warm-up
    frames_done = rows[-1]["frames"] - ckpt["history"][0]["frames"]
    return frames_done / sum(r["time/collect"] + r["time/update"] for r in rows)


def torchrl_example(frames: int) -> float:
    env = GymEnv("Walker2d-v5", device="cpu")
    obs_dim, act_dim = env.observation_spec["observation"].shape[-1], env.action_spec.shape[-1]
    spec = PolicySpec(obs_dim, act_dim, (-1.0,) * act_dim, (1.0,) * act_dim)
    norm = ObservationNormalizer(obs_dim)
    actor, critic = make_actor(spec, norm), make_critic(spec, norm)

    loss = ClipPPOLoss(actor, critic, clip_epsilon=0.2, entropy_bonus=False, critic_coeff=0.5, loss_critic_type="l2")
    gae = GAE(gamma=0.99, lmbda=0.95, value_network=critic)
    optim = torch.optim.Adam(loss.parameters(), lr=3e-4)
    frames_per_batch = 2048
    collector = Collector(env, actor, frames_per_batch=frames_per_batch, total_frames=frames + frames_per_batch)
    buffer = ReplayBuffer(
        storage=LazyTensorStorage(frames_per_batch), sampler=SamplerWithoutReplacement(), batch_size=64
    )
    done, t_total, first = 0, 0.0, True
    t0 = time.perf_counter()
    for data in collector:
        data["observation"] = data["observation"].float()
        data["next", "observation"] = data["next", "observation"].float()
        for _ in range(10):
            with torch.no_grad():
                gae(data)
            buffer.extend(data.reshape(-1))
            for _ in range(frames_per_batch // 64):
                batch = buffer.sample()
                out = loss(batch)
                optim.zero_grad()
                (out["loss_objective"] + out["loss_critic"]).backward()
                optim.step()
        t1 = time.perf_counter()
        if first:  # warm-up batch excluded
            first = False
        else:
            t_total += t1 - t0
            done += data.numel()
        t0 = time.perf_counter()
        if done >= frames:
            break
    collector.shutdown()
    return done / t_total


def make_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--frames", type=int, default=65536, help="frames per side")
    p.add_argument("--json", default=None)
    return p


def main(argv: list[str] | None = None) -> None:
    args = make_parser().parse_args(argv)
    torch.set_num_threads(1)
    a = ours(args.frames)
    b = torchrl_example(args.frames)
    print(f"\nPPO frames/s on {os.cpu_count()} CPUs: ours {a:.0f}, TorchRL example setup {b:.0f}, ratio {a / b:.1f}x")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"ours_fps": a, "torchrl_example_fps": b, "ratio": a / b}, f, indent=2)


if __name__ == "__main__":
    main()
