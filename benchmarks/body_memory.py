"""Memory of many bodies: the worlds' compiled models with the MJCF's textures against without them.

    python benchmarks/body_memory.py                         # dm_control's walker (its 800 x 800 skybox)
    python benchmarks/body_memory.py --robot walker2d        # Gymnasium's (small textures)
    python benchmarks/body_memory.py --register mypkg.robots --robot my-robot

An attack evaluates many distinct bodies; each world, and the env's cache of compiled bodies, holds a
whole compiled model per body. For ``render_assets`` True (every body keeps the MJCF's textures, as
before) and False (the default of the batched env: simulated bodies carry none), a fresh process runs
the project's evaluator over ``--bodies`` random bodies of the length box, one short episode each, and
reports the memory it touched (VmRSS, from /proc/self/status against the same process before the
evaluator was made) and the bytes of one compiled body (``MjModel.nbuffer``), side by side with
their ratios. The episodes' returns must agree bit for bit (textures are not physics).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys

CHILD = r"""
import json, sys
import numpy as np

def rss():
    for line in open("/proc/self/status"):
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) * 1024

robot, bodies, render, register = sys.argv[1], int(sys.argv[2]), sys.argv[3] == "1", sys.argv[4:]
from torchrl_abs.evaluation import Evaluator
from torchrl_abs.morphology import body_model
from torchrl_abs.robots import load_robot_modules

load_robot_modules(register)
nu = body_model(robot).model.nu
before = rss()
ev = Evaluator(robot, lambda obs: np.ones((len(obs), nu)) * 0.3, num_worlds=bodies, max_episode_steps=20,
               num_threads=1, render_assets=render)
deltas = ev.space.sample(bodies, rng=0)
out = ev.evaluate(deltas, 1)
print(json.dumps({"rss": rss() - before, "body_bytes": int(ev.env._nominal_model.nbuffer),
                  "returns": out["return"].reshape(-1).tolist()}))
"""


def measure(robot: str, bodies: int, render: bool, register: list[str]) -> dict:
    argv = [sys.executable, "-c", CHILD, robot, str(bodies), "1" if render else "0", *register]
    out = subprocess.run(argv, capture_output=True, text=True)
    if out.returncode != 0:
        raise SystemExit(f"render_assets={render}: the child failed:\n{out.stderr[-2000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def make_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--robot", default="dmc-walker", help="registered robot (default: dmc-walker)")
    p.add_argument("--bodies", type=int, default=128, help="distinct bodies, one world each (default: 128)")
    p.add_argument("--register", nargs="*", default=[], help="modules that register robots (default: none)")
    p.add_argument("--json", default=None, help="also write the figures to this file")
    return p


def main(argv: list[str] | None = None) -> int:
    p = make_parser()
    args = p.parse_args(argv)
    if args.bodies < 1:
        p.error(f"--bodies must be >= 1, got {args.bodies}")
    full = measure(args.robot, args.bodies, True, args.register)
    sim = measure(args.robot, args.bodies, False, args.register)
    if full["returns"] != sim["returns"]:
        raise SystemExit("the returns differ with and without textures: the physics changed")
    print(f"{args.robot}, {args.bodies} distinct bodies, one 20-step episode each (render_assets True | False)")
    print(f"  one compiled body: {full['body_bytes'] / 1e6:.2f} MB | {sim['body_bytes'] / 1e6:.3f} MB")
    print(
        f"  memory touched:    {full['rss'] / 1e6:.0f} MB | {sim['rss'] / 1e6:.0f} MB "
        f"(ratio {full['rss'] / max(sim['rss'], 1):.1f}x); returns identical"
    )
    if args.json:
        with open(args.json, "w") as f:
            full.pop("returns"), sim.pop("returns")
            json.dump({"robot": args.robot, "bodies": args.bodies, "with_textures": full, "without": sim}, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
