"""Do robust policies survive the body-shape attack? Policies compared under attack, side by side.

    python recipes/robustness.py --policy vanilla=walker2d \\
        --policy uniform=training/ppo-walker2d-uniform-0/policy.pt \\
        --policy adversarial=training/ppo-walker2d-adversarial-0/policy.pt --out results/robust-walker2d

For every policy (the first one is the reference, e.g. the vanilla policy), at each ``--eps``:

  clean       full episodes on the nominal body (``--clean-episodes``, 500: the fall rate's interval)
  random      the attack's Eq. 9 evaluation of random bodies in the eps box
  attacked    a fresh attack on this policy (``--pop-size 14 --generations 15 --episodes 20
              --repeats 20``, held-out selection): the attacked return and its fall rate
  reference   the reference policy's adversarial body (from its attack above) applied to this
              policy (``--body-episodes``): does it survive the body that felled the reference?
  vertex      every vertex of the eps box (each part at +-eps; the corners where attacks find
              their bodies), ``--vertex-episodes`` each on common seeds; the ``--vertex-top``
              worst again on ``--episodes`` (M) other episodes, and the worst of those
              evaluated on ``--body-episodes`` more (held out from the choice, as the attack's
              selection); skipped above 4096 vertices (12 parts)
  worst       the lowest of attacked, reference and vertex, as a share of clean: the strongest
              body measured against this policy (a small search on a robust policy can miss a
              body that the reference's attack or the enumeration found; the reference policy's
              reference body is its own attack's, on other episodes, and counts as well)
  certificate ``--certify-bodies`` (299) bodies uniform in the box, ``--certify-episodes`` each on
              held-out seeds: the return over the box and, with 95% confidence, the share of the
              box that keeps half of the clean return (exact Clopper-Pearson bound)
  transfer    the strongest body in the plain Gymnasium env (robots with a Gymnasium id, policies
              that do not observe their body), ``--transfer-episodes`` on it and on the nominal body

Each policy gets a robustness card per eps, ``<out>/<name>/card-<attack>-eps<eps>.md`` with its
JSON and chart: the measures above, the strongest body's per-part table and its picture.
``--quick`` sets a small budget for every measure (a Walker2d card in under two minutes on an
idle 2-core CPU machine, measured 1 min 53 s; longer on a busy one); flags given explicitly override it.

Each attack is a run folder under ``--out/<name>/<attack>-eps<eps>`` and is resumed, not rerun,
when the script runs again with the same settings; each evaluation is a JSON file next to it.
The script writes ``table.md``, ``protocol.json`` and ``protocol.png`` (a bar chart) in ``--out``;
rows of an earlier run in the folder with the same settings stay in them (a policy added at one
eps does not drop the others from the table).

This module is the command line (its parser, the budgets and :func:`main`): it imports no heavy
library, so ``--help`` and a wrong argument answer at once; the protocol itself is
:func:`torchrl_abs.cli.robustness.run_protocol`, imported once the arguments are parsed.
"""

from __future__ import annotations

import argparse
import importlib

from torchrl_abs.choices import ATTACK_HELP
from torchrl_abs.cli import add_robot_arguments, guarded, parse

__all__ = ["FULL", "QUICK", "fill_budget", "main", "make_parser"]


#: the budget of every measure, and the quick one (--quick)
FULL = {
    "pop_size": 14,
    "generations": 15,
    "episodes": 20,
    "repeats": 20,
    "clean_episodes": 500,
    "body_episodes": 200,
    "vertex_episodes": 2,
    "vertex_top": 8,
    "certify_bodies": 299,
    "certify_episodes": 8,
    "transfer_episodes": 50,
}
QUICK = {
    "pop_size": 8,
    "generations": 10,
    "episodes": 8,
    "repeats": 10,
    "clean_episodes": 100,
    "body_episodes": 50,
    "vertex_episodes": 2,
    "vertex_top": 4,
    "certify_bodies": 299,
    "certify_episodes": 2,
    "transfer_episodes": 10,
}


def fill_budget(args) -> argparse.Namespace:
    """Every budget flag not given: from :data:`QUICK` with ``--quick``, else :data:`FULL`."""
    preset = QUICK if args.quick else FULL
    for name, value in preset.items():
        if getattr(args, name, None) is None:
            setattr(args, name, value)
    return args


def make_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="robustness.py", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.contract_policy = "{name}={spec}"  # --contract adds --policy NAME=SPEC
    p.add_argument(
        "--policy",
        action="append",
        required=True,
        default=argparse.SUPPRESS,
        metavar="NAME=POLICY",
        help="a policy to compare (a shipped name or a file), repeated; the first is the reference",
    )
    p.add_argument(
        "--robot",
        default=argparse.SUPPRESS,
        help="the robot (default: the policy files' own; needed for torchscript:, sb3: and onnx:)",
    )
    p.add_argument(
        "--out", required=True, default=argparse.SUPPRESS, help="folder of the attacks, evaluations, table and chart"
    )
    add_robot_arguments(p)
    p.add_argument(
        "--attack",
        default="length",
        help=ATTACK_HELP + " (default: length)",
    )
    p.add_argument(
        "--eps", type=float, nargs="+", default=[0.05, 0.1], help="the eps boxes of the attacks (default: 0.05 0.1)"
    )
    p.add_argument(
        "--quick",
        action="store_true",
        help="the quick budget for every measure not given explicitly: "
        + ", ".join(f"--{k.replace('_', '-')} {v}" for k, v in QUICK.items())
        + " (default: the full budget, each flag's default)",
    )

    def budget(flag: str, help: str, kind=int) -> None:
        name = flag[2:].replace("-", "_")
        p.add_argument(flag, type=kind, default=None, help=f"{help} (default: {FULL[name]}; --quick: {QUICK[name]})")

    budget("--pop-size", "NP of the attacks")
    budget("--generations", "generations of the attacks' budget")
    budget("--episodes", "M, episodes per fitness of the attacks")
    budget("--repeats", "R of the attacks' final evaluation")
    budget("--clean-episodes", "episodes on the nominal body")
    budget("--body-episodes", "episodes on the reference's adversarial body and on the worst vertex")
    budget("--vertex-episodes", "episodes per vertex of the eps box in the vertex check, 0: no vertex check")
    budget("--vertex-top", "the worst vertices run again on --episodes (M) episodes before the worst is chosen")
    budget("--certify-bodies", "uniform bodies of the certificate over the box, 0: no certificate")
    budget("--certify-episodes", "episodes per body of the certificate")
    budget("--transfer-episodes", "episodes of the strongest body in plain Gymnasium, 0: no transfer")
    p.add_argument(
        "--certify-threshold",
        type=float,
        default=0.5,
        help="a certificate body fails below this share of the clean return (default: 0.5)",
    )
    p.add_argument(
        "--strategy",
        default="corners",
        choices=["corners", "paper"],
        help="the attacks' search: corners (vertex stage, then DE) or paper (Algorithm 1 alone) (default: corners)",
    )
    p.add_argument(
        "--no-pictures", action="store_true", help="no picture of the strongest body on the cards (default: one)"
    )
    p.add_argument("--max-episode-steps", type=int, default=1000, help="episode length (default: 1000)")
    p.add_argument("--seed", type=int, default=0, help="seed of the attacks (default: 0)")
    p.add_argument("--render", action="store_true", help="pictures and animations of every attack (default: off)")
    return p


def main(argv: list[str] | None = None) -> int:
    args = parse(make_parser(), argv)
    if isinstance(args, int):
        return args
    fill_budget(args)

    def work() -> int:
        protocol = importlib.import_module("torchrl_abs.cli.robustness")  # torch, TorchRL, MuJoCo
        print(protocol.markdown_table(protocol.run_protocol(args)))
        return 0

    return guarded(work, interrupted="run the same command again: finished attacks are reused, a killed one resumed")
