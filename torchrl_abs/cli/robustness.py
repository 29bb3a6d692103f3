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

This module is the command line, built from :class:`~torchrl_abs.robustness.RobustnessConfig`: it
imports no heavy library, so ``--help`` and a wrong argument answer at once; the protocol itself
is :func:`torchrl_abs.robustness.run_protocol`, imported once the arguments are parsed.
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib

from torchrl_abs.choices import STRATEGIES
from torchrl_abs.cli import add_config_flags, add_robot_arguments, guarded, parse
from torchrl_abs.cli.evaluate_command import summary_line
from torchrl_abs.io import check_output_folder
from torchrl_abs.robustness.config import FULL, QUICK, RobustnessConfig, parse_policies

__all__ = ["FULL", "QUICK", "config_from_args", "main", "make_parser"]

#: settings whose flag is not one typed value, or whose help is its own
_SPECIAL = {
    "policies": {"flag": "--policy", "action": "append", "required": True, "metavar": "NAME=POLICY"},
    "eps": {"type": float, "nargs": "+"},
    "pictures": {
        "flag": "--no-pictures",
        "action": "store_false",
        "help": "no picture of the strongest body on the cards (default: one)",
    },
}
#: what the help says of a default
_SHOWN = {
    "attack": "(default: length)",
    "eps": "(default: 0.05 0.1)",
    "quick": "(default: the full budget, each flag's default)",
    "render": "(default: off)",
}
#: the settings of add_robot_arguments' flags (--register, --asset-root, --contract, --missing-meshes)
_ROBOT = ("register", "asset_root", "missing_meshes")


def _default_text(name: str, f: dataclasses.Field) -> str:
    if name in FULL:
        return f"(default: {FULL[name]}; --quick: {QUICK[name]})"
    if name in ("policies", "robot"):  # required, or said in the help
        return ""
    return _SHOWN.get(name, f"(default: {f.default})")


def make_parser() -> argparse.ArgumentParser:
    """The protocol's parser: a flag per :class:`RobustnessConfig` setting; every help shows its default."""
    p = argparse.ArgumentParser(
        prog="robustness.py",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
        argument_default=argparse.SUPPRESS,  # only what was given reaches the config
    )
    p.contract_policy = "{name}={spec}"  # --contract adds --policy NAME=SPEC
    settings = {f.name: f for f in dataclasses.fields(RobustnessConfig) if f.name not in _ROBOT}
    first = [(name, settings.pop(name)) for name in ("policies", "robot")]  # --policy, --robot, then --out
    add_config_flags(p, first, default_text=_default_text, special=_SPECIAL)
    p.add_argument("--out", required=True, help="folder of the attacks, evaluations, table and chart")
    add_robot_arguments(p)
    choices = {"strategy": STRATEGIES}
    add_config_flags(p, settings.items(), default_text=_default_text, choices=choices, special=_SPECIAL)
    return p


def config_from_args(args: argparse.Namespace) -> RobustnessConfig:
    """The config of the given flags (every other setting keeps its default; the budget not given
    is the preset's, filled by :meth:`RobustnessConfig.resolved`). ValueError naming a bad ``--policy``."""
    values = {k: v for k, v in vars(args).items() if k not in ("out", "contract")}
    values["policies"] = parse_policies(values["policies"])
    for name in ("eps", "register"):
        if name in values:
            values[name] = tuple(values[name])
    return RobustnessConfig(**values)


def _print_evaluations(event: dict) -> None:
    """Each evaluation made (not read back) in the line evaluate.py prints of it."""
    if event["measure"] in ("clean", "reference") and not event["reused"]:
        print(summary_line(event["result"]), flush=True)


def main(argv: list[str] | None = None) -> int:
    args = parse(make_parser(), argv)
    if isinstance(args, int):
        return args

    def work() -> int:
        check_output_folder(args.out, "out")  # a file, or under one: said first
        config = config_from_args(args)
        config.resolved()  # a bad value is refused before torch, TorchRL and MuJoCo's envs load
        protocol = importlib.import_module("torchrl_abs.robustness.protocol")
        result = protocol.run_protocol(config, args.out, progress=True, progress_fn=_print_evaluations)
        if result.summary["kept_rows"]:
            kept = ", ".join(f"{name} at eps {eps:g}" for name, eps in result.summary["kept_rows"])
            print(f"robustness: the table keeps the earlier rows of {kept} (same settings, not requested now)")
        print(result.table())
        return 0

    return guarded(work, interrupted="run the same command again: finished attacks are reused, a killed one resumed")
