"""Every recipe speaks one way (#46): ``--help`` and a wrong argument before any heavy library
loads, a path problem named with its path and why (exit 2, nothing written), a misspelt robot
answered with every robot and the closest name, failures of the disk in words, no library warning
or colour code on the normal path."""

from __future__ import annotations

import errno
import io
import logging
import os
import subprocess
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
RECIPES = ("de_attack.py", "evaluate.py", "ppo_train.py", "adapt_train.py", "robustness.py", "sweep.py", "diagnose.py")
#: what none of the command lines may import before its arguments are parsed
HEAVY = ("torch", "torchrl", "tensordict", "mujoco", "dm_control", "gymnasium", "matplotlib")


def _imported(argv: list[str]) -> tuple[int, set[str]]:
    """Exit code and the top-level packages that ``python -X importtime ARGV`` imported."""
    done = subprocess.run(
        [sys.executable, "-X", "importtime", *argv], cwd=ROOT, capture_output=True, text=True, timeout=120
    )
    names = set()
    for line in done.stderr.splitlines():
        if line.startswith("import time:") and line.count("|") == 2:
            names.add(line.rsplit("|", 1)[1].strip().split(".")[0])
    return done.returncode, names


@pytest.mark.parametrize(
    "argv",
    [
        *([f"recipes/{r}", "--help"] for r in RECIPES),
        ["recipes/de_attack.py", "--eps", "abc"],  # an argument error: argparse's message, exit 2
        ["recipes/ppo_train.py", "--lr", "abc"],
        ["-m", "torchrl_abs", "--help"],
        ["-m", "torchrl_abs", "attack", "--help"],
        ["-m", "torchrl_abs", "robustness", "--help"],
        ["-m", "torchrl_abs", "evaluate", "--help"],
        ["-m", "torchrl_abs", "export", "--help"],
    ],
    ids=lambda a: " ".join(a),
)
def test_help_and_argument_errors_import_no_heavy_library(argv):
    rc, names = _imported(argv)
    assert rc == (0 if "--help" in argv else 2)
    assert "torchrl_abs" in names  # the check sees the package's imports
    assert not names & set(HEAVY), f"{' '.join(argv)} imported {sorted(names & set(HEAVY))} before parsing"


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["recipes/de_attack.py", "--eps", "2"], "error: eps must be in (0, 1), got 2.0"),
        (["recipes/de_attack.py", "--worlds", "0"], "error: worlds must be an integer in [1, 10000000], got 0"),
        (["recipes/ppo_train.py", "--total-frames", "50"], "error: total_frames (50) is less than one batch"),
    ],
    ids=lambda a: " ".join(a) if isinstance(a, list) else "",
)
def test_a_bad_value_is_refused_before_torch_loads(argv, message):
    """A value out of range is a setting's check, not argparse's: refused before torch and TorchRL load
    (MuJoCo may load: the robot registry is read to check the robot)."""
    done = subprocess.run(
        [sys.executable, "-X", "importtime", *argv], cwd=ROOT, capture_output=True, text=True, timeout=120
    )
    names = {line.rsplit("|", 1)[1].strip().split(".")[0] for line in done.stderr.splitlines() if line.count("|") == 2}
    assert done.returncode == 2 and message in done.stderr
    assert not names & {"torch", "torchrl", "tensordict", "matplotlib"}, sorted(names & set(HEAVY))


def test_the_help_lists_the_shipped_policies_without_torch():
    from torchrl_abs.cli.evaluate_command import make_parser
    from torchrl_abs.policies import shipped_policies

    text = " ".join(make_parser().format_help().split())  # argparse wraps the help
    assert "walker2d" in shipped_policies() and str(sorted(shipped_policies())) in text


# --------------------------------------------------------------------------- --out a file, or under one
def _attack(out):
    from torchrl_abs.cli import attack

    return attack.main, ["--no-render", "--out", out]


def _train(out):
    from torchrl_abs.cli import train

    return train.main, ["--out", out]


def _adapt(out):
    from torchrl_abs.cli import adapt

    return adapt.main, ["--out", out]


def _robustness(out):
    from torchrl_abs.cli import robustness

    return robustness.main, ["--quick", "--policy", "vanilla=walker2d", "--out", out]


def _sweep(out):
    from torchrl_abs.cli import sweep

    return sweep.main, ["--out", out]


def _diagnose(out):
    from torchrl_abs.cli import diagnose

    return diagnose.main, ["--out", out]


COMMANDS = [_attack, _train, _adapt, _robustness, _sweep, _diagnose]


@pytest.mark.parametrize("command", COMMANDS, ids=lambda c: c.__name__[1:])
@pytest.mark.parametrize("where", ["file", "under a file"])
def test_an_out_that_cannot_be_a_folder_is_named_with_exit_2_and_nothing_written(tmp_path, capsys, command, where):
    blocker = tmp_path / "taken"
    blocker.write_text("someone's file\n")
    out = blocker if where == "file" else blocker / "run"
    main, argv = command(str(out))
    assert main(argv) == 2
    err = capsys.readouterr().err
    expected = f"out {out} is a file, not a folder" if where == "file" else f"lies under {blocker}, which is a file"
    line = next(x for x in err.splitlines() if x.startswith("error: "))
    assert expected in line, err
    assert "Error" not in line and "Errno" not in line  # a sentence, not an exception's class
    assert sorted(os.listdir(tmp_path)) == ["taken"] and blocker.read_text() == "someone's file\n"


# --------------------------------------------------------------------------- a misspelt robot
def _robot_commands():
    from torchrl_abs.cli import attack, diagnose, evaluate, robustness, sweep, train

    return {
        "de_attack": (attack.main, ["--no-render"]),
        "ppo_train": (train.main, []),
        "evaluate": (evaluate.main, ["--policy", "walker2d", "--episodes", "2"]),
        "robustness": (robustness.main, ["--quick", "--policy", "vanilla=walker2d"]),
        "sweep": (sweep.main, []),
        "diagnose": (diagnose.main, []),
    }


@pytest.mark.parametrize("name", ["de_attack", "ppo_train", "evaluate", "robustness", "sweep", "diagnose"])
def test_a_misspelt_robot_gets_every_robot_and_the_closest_name(tmp_path, capsys, name):
    main, argv = _robot_commands()[name]
    out = tmp_path / "out"
    if name != "evaluate":
        argv = [*argv, "--out", str(out)]
    assert main([*argv, "--robot", "walkr2d"]) == 2
    err = capsys.readouterr().err
    assert "robot must be one of ['walker2d'" in err and "got 'walkr2d'" in err
    assert "(did you mean 'walker2d'?)" in err
    assert "'h1', 'h1-2', 'g1'" in err and "--asset-root" in err  # the robots read from their upstream repository
    assert "policy" not in err  # the robot is named, not the policy blamed
    assert not out.exists()


def test_the_registry_names_a_provided_robot_not_read_yet_and_suggests_close_names():
    from torchrl_abs.choices import not_one_of
    from torchrl_abs.robots import get_robot, get_task

    with pytest.raises(ValueError, match=r"robot 'h1' is read from a clone of its upstream repository: git clone"):
        get_robot("h1")
    with pytest.raises(ValueError, match=r"got 'humanoidd' \(did you mean 'humanoid'\?\)"):
        get_task("humanoidd")
    with pytest.raises(ValueError, match=r"got 'h1x' \(did you mean 'h1'\?\)"):
        get_robot("h1x")
    assert not_one_of("attack", "zzz", ["length", "thickness"]) == (
        "attack must be one of ['length', 'thickness'], got 'zzz'"
    )  # nothing close: no guess


# --------------------------------------------------------------------------- words, not class names
def test_a_failure_of_the_disk_names_the_path_in_words(capsys):
    from torchrl_abs.cli import failure_text, guarded

    def full():
        raise OSError(errno.ENOSPC, "No space left on device", "/data/runs/w/history.csv")

    assert guarded(full) == 1
    err = capsys.readouterr().err
    assert err.strip() == "error: no space left on device: /data/runs/w/history.csv"
    assert failure_text(PermissionError(errno.EACCES, "Permission denied", "/a", None, "/b")) == (
        "permission denied: /a -> /b"
    )
    assert failure_text(OSError(errno.ENOSPC, "no space left on the device writing x")) == (
        "no space left on the device writing x"
    )
    assert failure_text(RuntimeError("worker 3 died")) == "worker 3 died"


def test_a_run_folder_of_another_kind_is_named_with_its_article(tmp_path):
    from torchrl_abs.io import RunFolder

    RunFolder(tmp_path / "a", "attack").create({})
    (tmp_path / "a" / "state.pt").write_bytes(b"")  # it computed something: not started again
    with pytest.raises(ValueError, match="it holds an attack run, not a ppo run"):
        RunFolder(tmp_path / "a", "ppo").check_new()
    with pytest.raises(ValueError, match="it holds an attack run: continue it"):
        RunFolder(tmp_path / "a", "attack").check_new()


# --------------------------------------------------------------------------- the normal path is quiet
def test_the_robot_listing_prints_no_library_warning():
    done = subprocess.run(
        [sys.executable, "-W", "default", "-m", "torchrl_abs", "robots"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0 and "halfcheetah" in done.stdout
    assert "Warning" not in done.stderr, done.stderr  # e.g. MuJoCo's on HalfCheetah's settotalmass


def test_torchrl_logs_carry_no_colour_codes_off_a_terminal(monkeypatch):
    import torchrl  # noqa: F401  (its console handler, with its colour formatter)

    from torchrl_abs.cli import quiet_library_logs

    logger = logging.getLogger("torchrl")
    stream = io.StringIO()
    handler = logging.StreamHandler(stream)
    handler.setFormatter(logging.Formatter("\033[92m%(levelname)s\033[0m %(message)s"))
    level = logger.level
    logger.addHandler(handler)
    monkeypatch.delenv("RL_LOGGING_LEVEL", raising=False)
    try:
        quiet_library_logs()
        logger.info("an INFO note")  # off: the commands' normal path shows no library notes
        logger.warning("a warning")
        assert logger.level == logging.WARNING
    finally:
        logger.removeHandler(handler)
        logger.setLevel(level)
    text = stream.getvalue()
    assert "a warning" in text and "an INFO note" not in text and "\033" not in text
