"""Bad inputs and faults: each gives one clear error (or a counted, reported outcome); the files stay as they were."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from tensordict import TensorDict

from torchrl_abs.envs import MultiBodyEnv
from torchrl_abs.policies import PolicySpec, load_policy, load_policy_file, make_actor, save_policy


@pytest.mark.parametrize("robot", ["walker2d", "ant"])
def test_action_of_the_wrong_shape_is_refused_on_every_backend(robot):
    env = MultiBodyEnv(robot, num_worlds=3, max_episode_steps=10)
    td = env.reset()
    td["action"] = torch.zeros(3, 1)
    with pytest.raises(ValueError, match=rf"action must have shape \(3, {env.nu}\)"):
        env.step(td)
    env.close()


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), -float("inf"), 1e300, -3e6])
def test_non_finite_action_ends_the_episode_as_unstable(bad):
    env = MultiBodyEnv("walker2d", num_worlds=3, max_episode_steps=10)
    td = env.reset()
    action = torch.zeros(3, env.nu, dtype=torch.float64)  # 1e300 does not fit a float32
    action[1, 2] = bad
    td["action"] = action
    nxt = env.step(td)["next"]
    assert torch.isfinite(nxt["reward"]).all() and torch.isfinite(nxt["observation"]).all()
    assert nxt["info", "unstable"].tolist() == [False, True, False]
    assert nxt["terminated"].reshape(-1).tolist() == [False, True, False]
    env.close()


def test_complex_actions_are_refused():
    env = MultiBodyEnv("walker2d", num_worlds=2, max_episode_steps=10)
    td = env.reset()
    td["action"] = torch.zeros(2, env.nu, dtype=torch.complex64)
    with pytest.raises(ValueError, match=r"action must be real, got torch\.complex64"):
        env.step(td)
    env.close()


def test_a_policy_of_huge_finite_actions_falls_with_finite_returns():
    from torchrl_abs.evaluation import Evaluator, evaluate_policy

    ev = Evaluator("walker2d", lambda obs: np.full((len(obs), 6), 1e200), num_worlds=4, max_episode_steps=20)
    s = evaluate_policy(ev, 4)
    ev.close()
    assert np.isfinite(s["return_mean"]) and np.isfinite(s["return_std"]) and s["fall_rate"] == 1.0


def test_evaluator_counts_non_finite_policies_as_unstable_falls():
    from torchrl_abs.evaluation import Evaluator

    torch.manual_seed(0)
    policy = make_actor(PolicySpec(17, 6, (-1.0,) * 6, (1.0,) * 6))
    with torch.no_grad():
        for p in policy.parameters():
            p.fill_(float("nan"))
    ev = Evaluator("walker2d", policy, num_worlds=4, max_episode_steps=20)
    out = ev.evaluate(torch.zeros(2, 7, dtype=torch.float64), 2)
    assert out["unstable"].all() and out["fell"].all() and torch.isfinite(out["return"]).all()
    ev.close()


def test_morphology_transform_on_the_wrong_robot_changes_nothing():
    from torchrl.envs import GymEnv, TransformedEnv

    from torchrl_abs.envs import MorphologyTransform

    base = GymEnv("Walker2d-v5")
    model = base._env.unwrapped.model
    before = {k: getattr(model, k).copy() for k in ("body_mass", "actuator_gear", "geom_size", "body_pos")}
    env = TransformedEnv(base, MorphologyTransform("dmc-walker", attack="length", eps=0.05))
    with pytest.raises(ValueError, match="wrong robot"):
        env.reset(TensorDict({("morph", "delta"): torch.full((7,), 0.05, dtype=torch.float64)}))
    for k, v in before.items():
        np.testing.assert_array_equal(getattr(model, k), v, err_msg=k)
    env.close()


def _tampered(tmp_path, policy_file, change) -> str:
    payload = load_policy_file(policy_file)
    change(payload)
    path = tmp_path / "tampered.pt"
    torch.save(payload, path)
    return str(path)


def _relabel(payload):
    payload["robot"] = "ant"


def _drop_key(payload):
    del payload["spec"]["act_dim"]


def _huge_hidden(payload):
    payload["spec"]["hidden"] = [10**9, 10**9]


def _nan_action_low(payload):
    payload["spec"]["action_low"] = [float("nan")] * len(payload["spec"]["action_low"])


def _nan_weights(payload):
    key = next(k for k in payload["actor_state"] if k.endswith("weight"))
    payload["actor_state"][key] = torch.full_like(payload["actor_state"][key], float("nan"))


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (_relabel, "labelled robot 'ant', whose observation has 105 and action 8 entries"),
        (_drop_key, "spec lacks ['act_dim']"),
        (_huge_hidden, "implausible sizes"),
        (_nan_weights, "non-finite"),
        (_nan_action_low, "action_low / action_high must be 6 finite pairs with low < high"),
    ],
)
def test_tampered_policy_files_are_refused_before_anything_is_built(tmp_path, policy_file, change, message):
    path = _tampered(tmp_path, policy_file, change)
    with pytest.raises(ValueError, match=pytest.importorskip("re").escape(message)):
        load_policy(path)


def test_tampered_policy_is_refused_by_the_recipes_without_writing(tmp_path, policy_file, capsys):
    from torchrl_abs.cli import attack, evaluate

    path = _tampered(tmp_path, policy_file, _nan_weights)
    out = tmp_path / "run"
    assert attack.main(["--policy", path, "--out", str(out), "--no-render"]) == 2
    assert "non-finite" in capsys.readouterr().err and not out.exists()
    assert evaluate.main(["--policy", path, "--episodes", "2"]) == 2
    assert "non-finite" in capsys.readouterr().err
    bounds = _tampered(tmp_path, policy_file, _nan_action_low)
    assert attack.main(["--policy", bounds, "--out", str(out), "--no-render"]) == 2
    assert "finite pairs with low < high" in capsys.readouterr().err and not out.exists()


def test_policy_with_the_wrong_robot_sizes_is_refused(tmp_path):
    spec = PolicySpec(20, 6, (-1.0,) * 6, (1.0,) * 6)
    path = save_policy(tmp_path / "p.pt", make_actor(spec), spec, robot="walker2d")
    with pytest.raises(ValueError, match="takes 20 and gives 6"):
        load_policy(path)


# ---------------------------------------------------------------------- the recipes' bad inputs, as a table
def _attack(*extra):
    from torchrl_abs.cli import attack

    return attack.main, ["--no-render", "--pop-size", "4", "--generations", "1", "--episodes", "2", *extra]


def _train(*extra):
    from torchrl_abs.cli import train as training

    return training.main, [
        "--total-frames",
        "2048",
        "--num-worlds",
        "8",
        "--rollout-steps",
        "64",
        "--minibatch-size",
        "256",
        *extra,
    ]


def _evaluate(*extra):
    from torchrl_abs.cli import evaluate

    return evaluate.main, ["--policy", "walker2d", "--episodes", "2", *extra]


def _sweep(*extra):
    from torchrl_abs.cli import sweep

    return sweep.main, ["--no-render", "--eps", "0", "0.05", "--generations", "1", *extra]


BAD_INPUTS = [
    # (recipe, extra argv, expected message); every one must exit 2 and leave the out folder as it was
    (_attack, ["--crossover", "2"], "crossover must be in [0, 1]"),
    (_attack, ["--mutation", "nan"], "mutation must be in [0, 2]"),
    (_attack, ["--seed", "1e20"], "invalid int value"),
    (_attack, ["--seed", "-800"], "seed must be an integer in [0, 8999]"),
    (_attack, ["--pop-size", "1000000000"], "pop-size must be an integer in [4, 100000]"),
    (_attack, ["--max-episode-steps", "100000000"], "max-episode-steps must be an integer in [1, 10000000]"),
    (_attack, ["--worlds", "5000000", "--pop-size", "100000", "--episodes", "100"], "more than 80% of the"),
    (_attack, ["--policy", "no/such/file.pt"], "no such file"),
    (_train, ["--seed", "-1"], "seed must be an integer in [0,"),
    (_train, ["--lr", "nan"], "lr must be in"),
    (_evaluate, ["--seed", "-5"], "seed must be an integer in [0,"),
    (_evaluate, ["--max-episode-steps", "0"], "max-episode-steps must be >= 1"),
    (_sweep, ["--eps", "1.5"], "eps values must be in [0, 1)"),
    (_sweep, ["--resume", "x"], "are the sweep's own options"),
]


@pytest.mark.parametrize(
    ("recipe", "extra", "message"), BAD_INPUTS, ids=[f"{r.__name__[1:]}:{m}" for r, _, m in BAD_INPUTS]
)
def test_bad_input_is_refused_before_anything_is_written(tmp_path, capsys, recipe, extra, message):
    out = tmp_path / "out"
    main, argv = recipe(*extra)
    if not main.__module__.startswith("torchrl_abs.cli.evaluate"):
        argv += ["--out", str(out)]
    assert main(argv) == 2
    assert message in capsys.readouterr().err
    assert not out.exists()


def test_a_corrupt_training_checkpoint_names_the_file(tmp_path, capsys):
    from torchrl_abs.cli import train as training
    from torchrl_abs.io import RunFolder

    out = tmp_path / "ppo"
    RunFolder(out, "ppo").create({"robot": "walker2d"})
    (out / "checkpoint.pt").write_bytes(b"\x00truncated")
    assert training.main(["--out", str(out), "--resume"]) == 2
    err = capsys.readouterr().err
    assert "checkpoint.pt is corrupt or unreadable" in err and "Traceback" not in err
    assert (out / "checkpoint.pt").read_bytes() == b"\x00truncated"


def test_two_processes_cannot_work_in_one_run_folder(policy_file, tmp_path, capsys):
    """A second resume of a run in use is refused, naming the holder (no race on the checkpoint)."""
    from torchrl_abs.attack import AttackConfig, run_attack
    from torchrl_abs.io import RunFolder

    out = tmp_path / "run"
    cfg = AttackConfig(policy=str(policy_file), pop_size=4, generations=1, episodes=2, repeats=2, worlds=8)
    cfg = cfg.replace(render=False, max_episode_steps=30)
    run_attack(cfg, out=out)
    with RunFolder(out, "attack").lock():  # another process holds it
        with pytest.raises(ValueError, match="is in use by process"):
            run_attack(cfg, out=out, resume=True)


def _tiny_attack_config(policy_file, **kw):
    from torchrl_abs.attack import AttackConfig

    cfg = AttackConfig(policy=str(policy_file), pop_size=4, generations=2, episodes=2, repeats=2, worlds=8)
    return cfg.replace(render=False, max_episode_steps=30, **kw)


def test_a_second_run_on_a_folder_in_use_writes_nothing(policy_file, tmp_path):
    """The first run holds the folder's lock before it writes its config: a second run with other
    settings on the same out is refused and the first run's config.json stays as it was."""
    from torchrl_abs.attack import preflight, run_attack
    from torchrl_abs.io import RunFolder

    out = tmp_path / "run"
    first = RunFolder(out, "attack")
    with first.lock():  # the first run, created and working, before its first checkpoint
        first.create(preflight(_tiny_attack_config(policy_file, seed=3)).config.to_dict())
        before = {p.name: p.read_bytes() for p in out.iterdir() if p.name != ".lock"}
        with pytest.raises(ValueError, match="is in use by process"):
            run_attack(_tiny_attack_config(policy_file, seed=5), out=out)
        assert {p.name: p.read_bytes() for p in out.iterdir() if p.name != ".lock"} == before
    assert not (out / ".lock").exists()  # the lock leaves with its holder


def test_a_lock_is_not_left_in_a_folder_of_someone_else(policy_file, tmp_path):
    from torchrl_abs.attack import run_attack

    other = tmp_path / "mine"
    other.mkdir()
    (other / "notes.txt").write_text("mine")
    with pytest.raises(ValueError, match="is not a run folder"):
        run_attack(_tiny_attack_config(policy_file), out=other)
    assert sorted(p.name for p in other.iterdir()) == ["notes.txt"]


def test_resume_refuses_a_config_json_edited_after_the_run_started(policy_file, tmp_path):
    import json

    from torchrl_abs.attack import AttackConfig, run_attack

    out = tmp_path / "run"

    class Stop(Exception):
        pass

    def stop(row):
        if row["generation"] >= 0:
            raise Stop

    with pytest.raises(Stop):
        run_attack(_tiny_attack_config(policy_file, seed=3), out=out, on_generation=stop)
    config = json.loads((out / "config.json").read_text())
    edited = {**config, "seed": 5, "episodes": 3}
    (out / "config.json").write_text(json.dumps(edited))
    state = (out / "state.pt").read_bytes()
    with pytest.raises(ValueError, match=r"not the config this run was computed with \(episodes: 2 in state.pt"):
        run_attack(AttackConfig.from_dict(edited), out=out, resume=True)
    assert (out / "state.pt").read_bytes() == state and json.loads((out / "config.json").read_text()) == edited
    assert not (out / "result.json").exists() and not (out / ".lock").exists()


def test_resuming_a_finished_run_changes_nothing(policy_file, tmp_path, capsys):
    from torchrl_abs.attack import run_attack
    from torchrl_abs.cli import attack

    out = tmp_path / "run"
    result = run_attack(_tiny_attack_config(policy_file), out=out)
    assert not (out / ".lock").exists()
    files = {p.name: (p.stat().st_mtime_ns, p.read_bytes()) for p in out.iterdir()}
    again = run_attack(_tiny_attack_config(policy_file), out=out, resume=True)
    assert again.delta_best == result.delta_best and again.attacked_reward == result.attacked_reward
    assert attack.main(["--resume", str(out)]) == 0
    assert "is finished: nothing to resume, nothing changed" in capsys.readouterr().err
    assert {p.name: (p.stat().st_mtime_ns, p.read_bytes()) for p in out.iterdir()} == files


@pytest.mark.slow  # end to end in worker processes (the fast tier stays under 4 min)
def test_parallel_workers_are_bounded_and_die_with_their_parent(tmp_path):
    """256 worlds on --env parallel start at most max_processes workers, and a kill -9 of the
    parent leaves none of them running (they ignore Ctrl-C, so only the parent's death ends them)."""
    import os
    import signal
    import subprocess
    import sys
    import time

    script = tmp_path / "parent.py"
    script.write_text(
        "import time\n"
        "from torchrl_abs.evaluation import GymEvaluator\n"
        "from torchrl_abs.policies import load_policy\n"
        "if __name__ == '__main__':\n"
        "    ev = GymEvaluator('walker2d', load_policy('walker2d'), workers=256, parallel=True, max_processes=2,\n"
        "                      max_episode_steps=20)\n"
        "    ev.env.reset()\n"
        "    print(ev.workers, ' '.join(str(p.pid) for p in ev.env._workers), flush=True)\n"
        "    time.sleep(600)\n"
    )
    proc = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE, text=True, cwd=tmp_path)
    try:
        line = proc.stdout.readline().split()
        workers, pids = int(line[0]), [int(p) for p in line[1:]]
        assert workers == 2 and len(pids) == 2
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()

    def running(pid):
        try:
            with open(f"/proc/{pid}/status") as f:
                return "State:\tZ" not in f.read()
        except FileNotFoundError:
            return False

    deadline = time.time() + 10
    while time.time() < deadline and any(running(p) for p in pids):
        time.sleep(0.1)
    left = [p for p in pids if running(p)]
    for p in left:
        os.kill(p, signal.SIGKILL)
    assert not left, f"workers {left} outlived their parent"


def test_parallel_workers_count_in_the_memory_check(monkeypatch):
    from torchrl_abs.evaluation import base, check_worker_memory, max_workers

    monkeypatch.setattr(base, "available_memory", lambda: 2**30)  # where the memory checks read it
    with pytest.raises(ValueError, match=r"worlds: 8 worker processes need about 1\.2 GiB, more than 80% of the"):
        check_worker_memory(8)
    assert max_workers() >= 1


@pytest.mark.slow  # end to end in worker processes (the fast tier stays under 4 min)
@pytest.mark.parametrize("bound", [True, False])
def test_a_worker_bound_to_its_parent_dies_with_it(tmp_path, bound):
    """die_with_parent: a worker that ignores Ctrl-C and waits on nothing (a busy ParallelEnv
    worker) exits when its parent is killed with SIGKILL; without it, it lives on (the control)."""
    import os
    import signal
    import subprocess
    import sys
    import time

    script = tmp_path / "parent.py"
    script.write_text(
        "import multiprocessing, signal, time\n"
        "from torchrl_abs.evaluation.gym import die_with_parent\n"
        "def work(bound):\n"
        "    signal.signal(signal.SIGINT, signal.SIG_IGN)\n"
        "    if bound:\n"
        "        die_with_parent()\n"
        "    time.sleep(600)\n"
        "if __name__ == '__main__':\n"
        f"    p = multiprocessing.get_context('spawn').Process(target=work, args=({bound},))\n"
        "    p.start()\n"
        "    time.sleep(2.0)\n"  # the child has called prctl
        "    print(p.pid, flush=True)\n"
        "    time.sleep(600)\n"
    )
    proc = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE, text=True, cwd=tmp_path)
    try:
        pid = int(proc.stdout.readline())
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()

    def running():
        try:
            with open(f"/proc/{pid}/status") as f:
                return "State:\tZ" not in f.read()
        except FileNotFoundError:
            return False

    deadline = time.time() + (10 if bound else 2)
    while time.time() < deadline and running():
        time.sleep(0.1)
    alive = running()
    if alive:
        os.kill(pid, signal.SIGKILL)
    assert alive != bound


@pytest.mark.parametrize("where", ["folder", "under_a_file"])
def test_evaluate_json_path_is_checked_before_the_evaluation(tmp_path, capsys, where, monkeypatch):
    from torchrl_abs.cli import evaluate
    from torchrl_abs.evaluation import Evaluator

    (tmp_path / "a_file").write_text("x")
    target = tmp_path if where == "folder" else tmp_path / "a_file" / "out.json"
    ran = []
    monkeypatch.setattr(Evaluator, "evaluate", lambda *a, **k: ran.append(1))
    assert evaluate.main(["--policy", "walker2d", "--episodes", "2", "--json", str(target)]) == 2
    err = capsys.readouterr().err
    assert ("is a folder" if where == "folder" else "which is a file") in err and not ran


def test_a_transform_on_another_robot_s_env_is_refused():
    from torchrl.envs import GymEnv, TransformedEnv

    from torchrl_abs.envs import MorphologyTransform

    env = TransformedEnv(GymEnv("Hopper-v5"), MorphologyTransform("walker2d"))
    with pytest.raises(
        ValueError,
        match=r"MorphologyTransform\('walker2d'\) is attached to the wrong robot: the env's MuJoCo model has",
    ):
        env.reset()
    env.close()


def test_type_errors_become_messages_naming_the_argument(policy_file):
    from torchrl_abs.attack import AttackConfig
    from torchrl_abs.robots import Robot, register_robot

    with pytest.raises(ValueError, match="xml_path must be the path of its MJCF file"):
        register_robot(Robot(name="nofile", xml_path=None))
    bad = AttackConfig(policy=str(policy_file), init_bodies=((0.01j,) * 7,), render=False)
    with pytest.raises(ValueError, match="init-bodies must be a list of lists of numbers, got tuple"):
        bad.resolved()
    wrong_width = AttackConfig(policy=str(policy_file), init_bodies=((0.01,) * 6,), render=False)
    with pytest.raises(ValueError, match="init-bodies: body 0 must be 7 finite length deltas"):
        wrong_width.resolved()


def test_the_memory_check_says_what_it_compares_with(monkeypatch):
    from torchrl_abs.evaluation import base

    monkeypatch.setattr(base, "available_memory", lambda: 2**30)
    with pytest.raises(ValueError, match=r"more than 80% of the 1\.0 GiB this machine has available"):
        base.check_memory(100_000, 1000, 6)


@pytest.mark.slow  # a fresh interpreter that renders
def test_the_library_renders_headless_without_mujoco_gl(tmp_path):
    """The README's "From Python" block on a machine without a display and without MUJOCO_GL:
    importing the package picks egl, so an attack with pictures passes its rendering check."""
    import os
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "DISPLAY", "PYOPENGL_PLATFORM")}
    code = (
        "import os\n"
        "from torchrl_abs.attack import AttackConfig, preflight\n"
        "print(os.environ['MUJOCO_GL'])\n"
        "preflight(AttackConfig(robot='walker2d', generations=2))  # render=True: the rendering check\n"
        "from torchrl_abs.viz import check_rendering\n"
        "check_rendering()\n"
    )
    out = subprocess.run([sys.executable, "-c", code], env=env, cwd=tmp_path, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.split()[0] == "egl"


def test_an_unknown_robot_is_named_before_the_policy_is_blamed(capsys):
    from torchrl_abs.cli import evaluate

    assert evaluate.main(["--robot", "walkr", "--policy", "walker2d", "--episodes", "2"]) == 2
    err = capsys.readouterr().err
    assert "robot must be one of" in err and "'walkr'" in err and "is for robot" not in err


def test_the_command_lists_robots_and_policies_and_runs_the_recipes(capsys):
    from torchrl_abs.cli.main import main

    assert main(["robots"]) == 0
    out = capsys.readouterr().out
    assert "walker2d (Gymnasium: Walker2d-v5)" in out and "right thigh" in out and "h1 (read from a clone" in out
    assert main(["policies"]) == 0
    out = capsys.readouterr().out
    assert "walker2d-robust: robot walker2d, observes its body's length deltas" in out
    assert main(["attack", "--help"]) == 0 and "--strategy" in capsys.readouterr().out
    assert main(["atack"]) == 2 and "command must be one of" in capsys.readouterr().err


def test_resume_hints_work_from_any_folder(policy_file, tmp_path, capsys, monkeypatch):
    import os

    from torchrl_abs.attack import run as attack_run
    from torchrl_abs.cli import attack

    def interrupt(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(attack_run, "run_attack", interrupt)  # where the command line finds it, once parsed
    monkeypatch.chdir(tmp_path)
    assert attack.main(["--policy", str(policy_file), "--no-render", "--out", "rel/run"]) == 130
    err = capsys.readouterr().err
    assert f"python -m torchrl_abs attack --resume {os.path.join(tmp_path, 'rel', 'run')}" in err


def test_an_attack_on_a_policy_that_cannot_act_stops_at_its_first_round(tmp_path, policy_file):
    """A policy of NaN actions: every episode unstable, every return 0, the reduction undefined;
    the attack says so after its first round instead of reporting a NaN reduction."""
    from torchrl_abs.attack import run_attack

    def nan_policy(obs):
        return np.full((len(obs), 6), np.nan)

    with pytest.raises(ValueError, match="episodes of the search's first round were unstable"):
        run_attack(_tiny_attack_config(policy_file), out=tmp_path / "run", policy=nan_policy)
    assert not (tmp_path / "run" / "result.json").exists()
