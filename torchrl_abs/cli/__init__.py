"""Command lines of the recipes (``recipes/*.py`` are thin wrappers around these).

Each command parses its arguments before anything heavy loads: its module imports the standard
library, the choice lists and the settings dataclasses only, and the work (TorchRL, torch,
MuJoCo) is imported with :func:`importlib.import_module` once the arguments are parsed, so that
``--help`` and a wrong argument answer in about a second. ``tests/test_layers.py`` holds those
lazy imports to the layers too, and ``tests/test_cli_messages.py`` checks that ``--help``
imports none of the heavy libraries.
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib
import logging
import os
import sys
from collections.abc import Callable, Iterable

from torchrl_abs.choices import MISSING_MESHES

__all__ = [
    "add_config_flags",
    "add_robot_arguments",
    "failure_text",
    "guarded",
    "parse",
    "quiet_library_logs",
    "resume_hint",
    "return_format",
]


def return_format(reference: float) -> Callable[[float], str]:
    """How a command prints returns of the size of ``reference``: :func:`torchrl_abs.report.return_format`
    (imported when a command prints: it loads numpy)."""
    return importlib.import_module("torchrl_abs.report").return_format(reference)


def add_config_flags(
    parser: argparse.ArgumentParser,
    settings: Iterable[tuple[str, dataclasses.Field]],
    *,
    default_text: Callable[[str, dataclasses.Field], str],
    choices: dict[str, tuple] | None = None,
    special: dict[str, dict] | None = None,
    negated: dict[str, str] | None = None,
    bools: str = "switch",
    skip: Iterable[str] = (),
) -> None:
    """One flag per setting of a config, the one way every recipe's command line is built.

    ``settings``: ``(name, dataclass field)`` pairs; the flag is ``--name`` with dashes, its help the
    field's ``help`` metadata and ``default_text(name, field)`` (the effective default, e.g. per
    preset). Its type follows the field's (int, float, str); ``choices`` restricts a setting to a
    choice list; ``special`` gives a setting its own ``add_argument`` keywords (and ``"flag"``,
    ``"help"``);
    ``negated`` maps a default-on boolean to the flag that turns it off; other booleans are a
    switch (``bools="switch"``) or take ``true``/``false`` (``"value"``).
    """
    choices, special, negated, skip = choices or {}, special or {}, negated or {}, set(skip)
    for name, f in settings:
        if name in skip:
            continue
        text = f"{f.metadata['help']} {default_text(name, f)}".strip()
        flag = "--" + name.replace("_", "-")
        kind = f.type if isinstance(f.type, str) else getattr(f.type, "__name__", str(f.type))
        if name in special:
            kwargs = {"help": text, **special[name]}
            parser.add_argument(kwargs.pop("flag", flag), dest=name, **kwargs)
        elif name in negated:
            parser.add_argument(negated[name], dest=name, action="store_false", help=f"turn off: {text}")
        elif kind == "bool" and bools == "switch":
            parser.add_argument(flag, dest=name, action="store_true", help=text)
        elif kind == "bool":
            parser.add_argument(flag, dest=name, type=_bool, metavar="{true,false}", help=text)
        else:
            base = {"int": int, "float": float, "str": str}.get(kind.split(" | ")[0], str)
            extra = {"choices": choices[name]} if name in choices else {}
            parser.add_argument(flag, dest=name, type=base, help=text, **extra)


def _bool(text: str) -> bool:
    if text.lower() in ("1", "true", "yes"):
        return True
    if text.lower() in ("0", "false", "no"):
        return False
    raise argparse.ArgumentTypeError(f"expected true or false, got {text!r}")


def add_contract_argument(parser: argparse.ArgumentParser) -> None:
    """``--contract``, expanded by :func:`parse` before the parser sees it (:func:`expand_contract`)."""
    parser.add_argument(
        "--contract",
        default=argparse.SUPPRESS,
        metavar="FILE|NAME",
        help="a deploy contract (docs/contracts.md): a contract file, or a shipped one (unitree-rl-lab-g1, "
        "unitree-rl-mjlab-g1, playground-g1, playground-go1, playground-t1, playground-berkeley-humanoid) with "
        "--asset-root the folder of its files; sets --robot, and --policy unless given (default: none)",
    )


def add_robot_arguments(parser: argparse.ArgumentParser) -> None:
    """``--register`` and ``--asset-root``, the same on every recipe that loads robots."""
    parser.add_argument(
        "--register", nargs="+", default=(), metavar="MODULE", help="modules that register robots (default: none)"
    )
    parser.add_argument(
        "--asset-root",
        default=None,
        help="folder of a robot read from its upstream repository, with --robot (h1, h1-2, g1: a clone of "
        "unitreerobotics/unitree_rl_gym; default: $UNITREE_RL_GYM)",
    )
    add_contract_argument(parser)
    parser.add_argument(
        "--missing-meshes",
        default="error",
        choices=MISSING_MESHES,
        help="a mesh file the asset folder lacks: error (default) names it; drop runs without the geoms that "
        "use it (a stand-in recorded in the run's config and result)",
    )


def _flag_value(argv: list[str], flag: str) -> tuple[str | None, list[str]]:
    """The value of ``flag`` in ``argv`` (``--flag V`` or ``--flag=V``) and ``argv`` without it."""
    out, value, i = [], None, 0
    while i < len(argv):
        a = argv[i]
        if a == flag and i + 1 < len(argv):
            value, i = argv[i + 1], i + 2
            continue
        if a.startswith(flag + "="):
            value, i = a.split("=", 1)[1], i + 1
            continue
        out.append(a)
        i += 1
    return value, out


def expand_contract(argv: list[str], *, policy_form: str | None = "{spec}") -> list[str]:
    """``--contract FILE|NAME`` as the flags it stands for: ``--robot NAME --asset-root FILE`` (a
    shipped contract: ``--robot NAME`` with the ``--asset-root`` given), and ``--policy`` of the
    contract's policy unless one is given (``policy_form``: how the command writes it, e.g.
    ``"{name}={spec}"``; ``None``: the command takes no policy). The contract is checked here, before
    anything runs (ValueError naming its field)."""
    for a in argv:  # argparse would take an abbreviation (--contr) for --contract, unexpanded
        flag = a.split("=", 1)[0]
        if len(flag) > 4 and flag != "--contract" and "--contract".startswith(flag):
            raise ValueError(f"write --contract in full (got {flag})")
    if not any(a == "--contract" or a.startswith("--contract=") for a in argv):
        return argv
    value, rest = _flag_value(list(argv), "--contract")
    if not value:
        raise ValueError("--contract needs a contract file or a shipped contract's name")
    contract_module = importlib.import_module("torchrl_abs.robots.contract")
    root, _ = _flag_value(rest, "--asset-root")
    missing, _ = _flag_value(rest, "--missing-meshes")
    if value in contract_module.SHIPPED_CONTRACTS:
        if root is None:
            raise ValueError(f"--contract {value} is a shipped contract: give --asset-root, the folder of its files")
        contract = contract_module.load_contract(
            contract_module.shipped_contract(value), root=root, missing_meshes=missing
        )
        robot_flags = ["--robot", contract.name]
    else:
        if root is not None:
            raise ValueError(
                "--asset-root is for a shipped contract; a contract file names its files relative to itself"
            )
        path = os.path.abspath(os.path.expanduser(value))
        if not contract_module.looks_like_contract(path):
            raise ValueError(
                "--contract must be a contract file (.yaml or .yml) or one of "
                f"{list(contract_module.SHIPPED_CONTRACTS)}, got {value!r}"
            )
        contract = contract_module.load_contract(path, missing_meshes=missing)
        robot_flags = ["--robot", contract.name, "--asset-root", path]
    given, rest = _flag_value(rest, "--robot")
    for a in rest:  # an abbreviated --policy (--pol X) is the user's policy too
        flag = a.split("=", 1)[0]
        if len(flag) > 4 and "--policy".startswith(flag):
            policy_form = None
    if given is not None and given != contract.name:
        raise ValueError(f"--robot {given} and --contract {value} (robot {contract.name!r}) disagree: give one")
    has_policy = policy_form is None or any(a == "--policy" or a.startswith("--policy=") for a in rest)
    policy = [] if has_policy else ["--policy", policy_form.format(name=contract.name, spec=contract.policy)]
    return [*rest, *robot_flags, *policy]


def parse(parser: argparse.ArgumentParser, argv: list[str] | None, *, known: bool = False):
    """``parser.parse_args(argv)`` (``parse_known_args`` with ``known``), or the exit code when
    argparse has printed the problem or ``--help`` (an ``int``). A ``--contract`` is expanded first
    (:func:`expand_contract`; the parser's ``contract_policy`` attribute: how it writes ``--policy``);
    a wrong contract is said in one line (exit code 2)."""
    argv = sys.argv[1:] if argv is None else list(argv)
    if "-h" not in argv and "--help" not in argv:
        try:
            argv = expand_contract(argv, policy_form=getattr(parser, "contract_policy", "{spec}"))
        except ValueError as e:
            print(f"{parser.prog}: error: {e}", file=sys.stderr)
            return 2
    try:
        return parser.parse_known_args(argv) if known else parser.parse_args(argv)
    except SystemExit as e:
        return int(e.code or 0)


def show_progress_messages() -> None:
    """The package's INFO messages (which run folder an attack is working in, ...) on stderr, one
    line each, unless the program configured logging for ``torchrl_abs`` itself."""
    logger = logging.getLogger("torchrl_abs")
    if not logger.handlers:
        handler = logging.StreamHandler(sys.stderr)
        handler.setFormatter(logging.Formatter("%(message)s"))
        logger.addHandler(handler)
        logger.setLevel(logging.INFO)


def quiet_library_logs() -> None:
    """TorchRL's own console lines on the commands' normal path: its INFO notes (``Initialized
    LazyTensorStorage ...``) off unless ``RL_LOGGING_LEVEL`` asks for them, and no ANSI colour
    codes where its stream is not a terminal (a log file, a pipe, CI)."""
    logger = logging.getLogger("torchrl")
    if "RL_LOGGING_LEVEL" not in os.environ:
        logger.setLevel(logging.WARNING)
    for handler in logger.handlers:
        stream = getattr(handler, "stream", None)
        if isinstance(handler, logging.StreamHandler) and not (hasattr(stream, "isatty") and stream.isatty()):
            handler.setFormatter(logging.Formatter("%(asctime)s [%(name)s][%(levelname)s] %(message)s"))


def resume_hint(out: str | None, command: str) -> str:
    """What to do after Ctrl-C of a run in ``out``: resume it from its checkpoint, or start again."""
    if out is None:
        return ""
    saved = os.path.isfile(os.path.join(out, "checkpoint.pt"))
    what = "checkpoint saved; continue" if saved else "nothing to keep yet; start again"
    return f"{what} with  python -m torchrl_abs {command} --out {os.path.abspath(out)} --resume"


def failure_text(e: BaseException) -> str:
    """A failure of the disk, a worker or the cluster in words, without the exception's class:
    what went wrong and, for a file, which path (``OSError.filename``)."""
    if isinstance(e, OSError) and e.filename is not None:
        what = e.strerror or str(e)
        path = f"{e.filename} -> {e.filename2}" if e.filename2 is not None else str(e.filename)
        return f"{what[:1].lower()}{what[1:]}: {path}"
    if isinstance(e, OSError) and e.strerror:
        return e.strerror
    text = str(e).strip()
    return text if text else f"{type(e).__name__} (no message)"


def guarded(work: Callable[[], int], *, interrupted: Callable[[], str] | str = "") -> int:
    """Run a command's work and map its failures to exit codes, said in one line on stderr:
    2 for a bad setting (``ValueError``), 1 for the disk, a worker or the cluster (``OSError``,
    ``RuntimeError``; the run folder is kept; :func:`failure_text`), 130 for Ctrl-C
    (``interrupted``: what to do next, e.g. the resume command)."""

    # MuJoCo's warnings not into a MUJOCO_LOG.TXT in the working directory (the env module is
    # imported here, after the arguments are parsed: it loads MuJoCo and TorchRL)
    importlib.import_module("torchrl_abs.mjcf").route_mujoco_warnings()  # MuJoCo alone, not the envs
    quiet_library_logs()
    show_progress_messages()
    try:
        return work()
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except (OSError, RuntimeError) as e:
        print(f"error: {failure_text(e)}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        hint = interrupted() if callable(interrupted) else interrupted
        print(f"\ninterrupted{': ' + hint if hint else ''}", file=sys.stderr)
        return 130
