"""recipes/de_attack.py end to end: run folder, errors, and resume after a kill."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import torch

from torchrl_abs.attack import preflight
from torchrl_abs.policies import PolicySpec, load_policy_file, make_actor, policy_digest, save_policy, shipped_policies

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
RECIPE = os.path.join(ROOT, "recipes", "de_attack.py")


def _recipe():
    from torchrl_abs.cli import attack

    return attack


def _tiny(policy_file, out, *extra, render=False):
    """A tiny attack's argv; pictures and animation only with ``render`` (20 steps of it)."""
    return [
        "--policy",
        str(policy_file),
        "--pop-size",
        "5",
        "--generations",
        "3",
        "--episodes",
        "3",
        "--repeats",
        "3",
        "--max-episode-steps",
        "60",
        "--worlds",
        "16",
        "--out",
        str(out),
        *(["--render-steps", "20"] if render else ["--no-render"]),
        *extra,
    ]


@pytest.mark.slow  # minutes of the fast tier (#48): CI runs it in the slow tier
def test_attack_writes_the_run_folder(policy_file, tmp_path):
    out = tmp_path / "run"
    assert _recipe().main(_tiny(policy_file, out, "--eps", "0.1", render=True)) == 0
    for name in ("config.json", "history.csv", "state.pt", "result.json", "table.md", "adversarial_body.xml"):
        assert (out / name).is_file(), name
    for name in ("fitness.png", "body.png", "filmstrip.png", "walk.mp4"):  # the pictures and the animation
        assert (out / name).stat().st_size > 1000, name
    result = json.loads((out / "result.json").read_text())
    assert result["robot"] == "walker2d" and len(result["delta_best"]) == 7
    assert np.abs(result["delta_best"]).max() <= 0.1
    for key in ("clean_reward", "attacked_reward", "random_reward"):
        lo, hi = result[key]["ci95"]
        assert lo <= result[key]["mean"] <= hi
    budget = result["budget"]
    assert budget["strategy"] == "corners" and budget["limit_episodes"] == (5 + 3 * 10) * 3
    stages = budget["stages"]
    assert budget["episodes"] == stages["vertices"]["episodes"] + stages["search"]["episodes"] <= (5 + 3 * 10) * 3
    assert stages["search"]["episodes"] == (5 + budget["generations"] * 10) * 3
    history = (out / "history.csv").read_text().splitlines()
    # header, the vertex stage, DE's initial population, its generations
    assert len(history) == 1 + 1 + 1 + budget["generations"]
    assert history[1].startswith("vertices,-1,")
    assert "right thigh" in (out / "table.md").read_text()
    import gymnasium

    env = gymnasium.make("Walker2d-v5", xml_file=str(out / "adversarial_body.xml"))
    env.reset(seed=0)
    env.close()


@pytest.mark.parametrize("optimizer", ["random", "cmaes"])
def test_baselines_run_with_the_same_cli(policy_file, tmp_path, optimizer):
    out = tmp_path / optimizer
    assert _recipe().main(_tiny(policy_file, out, "--optimizer", optimizer)) == 0
    result = json.loads((out / "result.json").read_text())
    budget = result["budget"]
    assert result["optimizer"] == optimizer and budget["limit_episodes"] == 3 * 5 * 3
    assert budget["episodes"] == budget["stages"]["vertices"]["episodes"] + 5 * 3 * budget["generations"]
    assert budget["episodes"] <= 3 * 5 * 3 and budget["generations"] >= 1


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--eps", "0"], "eps must be in (0, 1)"),
        (["--eps", "1.5"], "eps must be in (0, 1)"),
        (["--robot", "quadcopter"], "robot must be one of"),
        (["--attack", "weight"], "attack must be names of"),
        (["--pop-size", "3"], "pop-size must be an integer in [4,"),
        (["--generations", "0"], "generations must be an integer in [1,"),
        (["--episodes", "0"], "episodes must be an integer in [1,"),
        (["--optimizer", "pso"], "argument --optimizer: invalid choice: 'pso'"),
        (["--strategy", "vertices"], "argument --strategy: invalid choice: 'vertices'"),
        (["--vertex-episodes", "0"], "vertex-episodes must be an integer in [1, 3]"),
        (["--vertex-share", "0"], "vertex-share must be in (0, 1)"),
        (["--crossover", "2"], "crossover must be in [0, 1]"),
        (["--mutation", "nan"], "mutation must be in [0, 2]"),
        (["--seed", "-1"], "seed must be an integer in [0, 8999]"),
        (["--seed", "1e20"], "argument --seed: invalid int value"),
        (["--worlds", "100000000"], "worlds must be an integer in [1, 10000000]"),
        (["--worlds", "1000000", "--pop-size", "1000", "--episodes", "100"], "more than 80% of the"),
        (["--max-episode-steps", "10000000", "--worlds", "4096", "--pop-size", "4096"], "more than 80% of the"),
        (["--resume", "x"], "takes no other option"),
    ],
)
def test_bad_arguments_write_nothing(policy_file, tmp_path, capsys, extra, message):
    out = tmp_path / "run"
    assert _recipe().main([*_tiny(policy_file, out), *extra]) == 2
    assert message in capsys.readouterr().err
    assert not out.exists()


def test_bad_policies_write_nothing(policy_file, tmp_path, capsys):
    recipe = _recipe()
    out = tmp_path / "run"
    corrupt = tmp_path / "corrupt.pt"
    corrupt.write_bytes(b"\x00garbage")
    spec = PolicySpec(105, 8, (-1.0,) * 8, (1.0,) * 8)
    ant = save_policy(tmp_path / "ant.pt", make_actor(spec), spec, robot="ant")
    for policy, message in [
        (tmp_path / "missing.pt", "no such file"),
        (corrupt, "corrupt"),
        (ant, "is for robot 'ant', not 'walker2d'"),
    ]:
        argv = _tiny(policy_file, out)
        argv[1] = str(policy)
        assert recipe.main(argv) == 2
        assert message in capsys.readouterr().err
        assert not out.exists()


def test_existing_out_folder_is_refused(policy_file, tmp_path, capsys):
    out = tmp_path / "run"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    assert _recipe().main(_tiny(policy_file, out)) == 2
    assert "exists and is not empty" in capsys.readouterr().err
    assert _recipe().main(["--resume", str(out)]) == 2
    assert "not a resumable attack run" in capsys.readouterr().err
    assert sorted(os.listdir(out)) == ["notes.txt"]


@pytest.mark.slow  # 8 s: a killed subprocess and a resumed attack (fast-tier budget)
def test_resume_after_a_kill_gives_the_uninterrupted_result(policy_file, tmp_path):
    full = tmp_path / "full"
    argv = _tiny(policy_file, full)
    argv[argv.index("--generations") + 1] = "6"
    argv[argv.index("--episodes") + 1] = "4"
    argv[argv.index("--max-episode-steps") + 1] = "150"
    assert _recipe().main(argv) == 0

    killed = tmp_path / "killed"
    argv_k = [a if a != str(full) else str(killed) for a in argv]
    env = {**os.environ, "PYTHONPATH": ROOT}
    proc = subprocess.Popen(
        [sys.executable, RECIPE, *argv_k], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )
    deadline = time.time() + 120
    while time.time() < deadline:
        state = killed / "state.pt"
        if state.exists():
            try:
                step = torch.load(state, weights_only=True)["step"]
            except Exception:
                step = 0
            if step >= 3:
                break
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert not (killed / "result.json").exists(), "the run finished before it could be killed"
    assert _recipe().main(["--resume", str(killed)]) == 0
    a = json.loads((full / "result.json").read_text())
    b = json.loads((killed / "result.json").read_text())
    assert a["delta_best"] == b["delta_best"]
    for key in ("clean_reward", "attacked_reward", "random_reward"):
        assert a[key] == b[key]
    assert a["budget"]["episodes"] == b["budget"]["episodes"]


def test_resume_refuses_a_policy_file_that_changed(policy_file, tmp_path, capsys):
    """A shipped name or a path may later hold another policy: a resumed run must not switch."""
    mine = tmp_path / "mine.pt"
    shutil.copy(policy_file, mine)
    out = tmp_path / "run"
    argv = _tiny(mine, out, "--no-render")
    argv[argv.index("--generations") + 1] = "1"
    assert _recipe().main(argv) == 0
    config = json.loads((out / "config.json").read_text())
    result = json.loads((out / "result.json").read_text())
    assert config["policy_sha256"] == result["policy_sha256"] == policy_digest(mine)

    torch.manual_seed(1)  # another policy of the same robot, saved over the same path
    spec = PolicySpec(17, 6, (-1.0,) * 6, (1.0,) * 6)
    save_policy(mine, make_actor(spec), spec, robot="walker2d")
    assert _recipe().main(["--resume", str(out)]) == 2
    assert "not the file this run started with" in capsys.readouterr().err


def test_shipped_policies_are_addressed_by_name(tmp_path):
    """``--policy NAME`` names a shipped policy (current, archived ``<robot>-v<N>`` or another variant
    such as ``walker2d-robust``), not a path."""
    recipe = _recipe()
    for name, path in shipped_policies().items():
        robot = load_policy_file(path)["robot"]
        args = recipe.make_parser().parse_args(["--robot", robot, "--policy", name, "--no-render"])
        cfg = preflight(recipe.config_from_args(args)).config
        assert cfg.policy == name and cfg.policy_sha256 == policy_digest(path)


@pytest.mark.skipif("walker2d" not in shipped_policies(), reason="no shipped walker2d policy")
@pytest.mark.slow  # minutes of the fast tier (#48): CI runs it in the slow tier
def test_tiny_attack_on_the_shipped_walker2d_lowers_its_reward_more_than_a_random_body(tmp_path):
    out = tmp_path / "shipped"
    argv = ["--eps", "0.1", "--pop-size", "6", "--generations", "3", "--episodes", "4", "--repeats", "4"]
    argv += ["--max-episode-steps", "300", "--worlds", "64", "--no-render", "--out", str(out)]
    assert _recipe().main(argv) == 0
    result = json.loads((out / "result.json").read_text())
    attacked, rand = result["attacked_reward"], result["random_reward"]
    # the searched body is worse than a random body of the same box, beyond the random body's interval
    assert attacked["mean"] < rand["ci95"][0] and rand["mean"] <= result["clean_reward"]["mean"]


def test_from_config_reruns_an_earlier_run_with_the_new_default(policy_file, tmp_path, capsys):
    """A folder made by Algorithm 1 (its config has no strategy: read as 'paper') rerun with
    --strategy corners keeps every other setting and gets the vertex stage's own default."""
    old = tmp_path / "old"
    assert _recipe().main(_tiny(policy_file, old, "--strategy", "paper")) == 0
    config = json.loads((old / "config.json").read_text())
    for key in ("strategy", "vertex_share", "vertex_race", "vertex_episodes"):
        config.pop(key)
    (old / "config.json").write_text(json.dumps(config))
    new = tmp_path / "new"
    assert _recipe().main(["--from-config", str(old), "--strategy", "corners", "--out", str(new)]) == 0
    a, b = json.loads((old / "config.json").read_text()), json.loads((new / "config.json").read_text())
    # a folder recorded before the race keeps the flat vertex stage: the documented reruns give their numbers
    assert b["strategy"] == "corners" and b["vertex_episodes"] >= 1 and b["vertex_race"] == "flat"
    assert {k: v for k, v in a.items() if k != "policy_sha256"} == {
        k: v
        for k, v in b.items()
        if k not in ("strategy", "vertex_share", "vertex_race", "vertex_episodes", "policy_sha256")
    }
    assert json.loads((new / "result.json").read_text())["budget"]["strategy"] == "corners"
    assert _recipe().main(["--from-config", str(tmp_path / "none"), "--out", str(tmp_path / "x")]) == 2
    assert "from-config:" in capsys.readouterr().err and not (tmp_path / "x").exists()
