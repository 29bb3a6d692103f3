"""Memory of many worlds: each world's MjData arena sized for its task against MuJoCo's default.

    python benchmarks/world_memory.py --robot humanoid --worlds 1000

For each arena size (the robot's own ``arena_bytes``, 1 MiB for the built-in robots, and
MuJoCo's default), a fresh process builds ``MultiBodyEnv(robot, num_worlds=N)``, steps it
for 100 steps with random actions and reports what it holds: the address space it reserved
(VmSize, what a fork's overcommit check counts) and the memory it touched (VmRSS), both
measured from /proc/self/status against the same process before the env was made, and their
ratios side by side (the arena is reserved per world and mostly untouched).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys

from torchrl_abs.robots import get_robot

CHILD = r"""
import dataclasses, json, sys
import numpy as np
import torch

def status():
    out = {}
    for line in open("/proc/self/status"):
        key, _, value = line.partition(":")
        if key in ("VmSize", "VmRSS"):
            out[key] = int(value.split()[0]) * 1024
    return out

robot_name, worlds, arena = sys.argv[1], int(sys.argv[2]), sys.argv[3]
from torchrl_abs import robots
from torchrl_abs.envs import MultiBodyEnv

robot = robots.get_robot(robot_name)
if arena == "mujoco":  # the same robot with MuJoCo's own arena size
    robot = dataclasses.replace(robot, name=robot_name + "-default-arena", arena_bytes=None)
    robots.register_robot(robot)
before = status()
env = MultiBodyEnv(robot.name, num_worlds=worlds, seed=0)
td = env.reset()
for _ in range(100):
    td["action"] = env.action_spec.rand()
    td = env.step(td)["next"]
after = status()
print(json.dumps({k: after[k] - before[k] for k in after}))
"""


def measure(robot: str, worlds: int, arena: str) -> dict:
    out = subprocess.run([sys.executable, "-c", CHILD, robot, str(worlds), arena], capture_output=True, text=True)
    if out.returncode != 0:
        raise SystemExit(f"{arena} arena: the child failed:\n{out.stderr[-2000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def make_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--robot", default="humanoid", help="a built-in robot (default: humanoid)")
    p.add_argument("--worlds", type=int, default=1000, help="worlds of the env (default: 1000)")
    return p


def main(argv: list[str] | None = None) -> int:
    args = make_parser().parse_args(argv)

    sized = get_robot(args.robot).arena_bytes
    rows = {"sized": measure(args.robot, args.worlds, "sized"), "mujoco": measure(args.robot, args.worlds, "mujoco")}
    gib = 1024**3
    print(f"{args.robot}, {args.worlds} worlds, 100 steps (arena: {sized} bytes vs MuJoCo's default)")
    print(f"{'arena':>8} {'reserved GiB':>13} {'touched GiB':>12}")
    for name, r in rows.items():
        print(f"{name:>8} {r['VmSize'] / gib:13.2f} {r['VmRSS'] / gib:12.2f}")
    print(
        f"ratio default / sized: reserved {rows['mujoco']['VmSize'] / rows['sized']['VmSize']:.1f}x, "
        f"touched {rows['mujoco']['VmRSS'] / rows['sized']['VmRSS']:.2f}x"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
