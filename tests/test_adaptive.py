"""The adaptive policy (blind at deployment, its body estimated from its own history) and its training."""

from __future__ import annotations

import json
import os

import gymnasium
import numpy as np
import pytest
import torch

from torchrl_abs import load_policy
from torchrl_abs.cli.adapt import main as adapt_main
from torchrl_abs.envs import MultiBodyEnv
from torchrl_abs.evaluation import Evaluator, GymEvaluator
from torchrl_abs.policies import (
    AdaptiveAdapter,
    AdaptivePolicy,
    PolicySpec,
    actor_normalizer,
    as_policy,
    export_torchscript,
    load_actor,
    load_torchscript,
    make_actor,
    save_adaptive,
    save_policy,
)
from torchrl_abs.training import adaptation
from torchrl_abs.training.adaptation import AdaptConfig, train_adaptive

H = 40  # steps of history in these tests (the shortest the convolutions take)
EVERY = 3  # control steps between two estimates


@pytest.fixture(scope="module")
def teacher_file(tmp_path_factory):
    """An untrained Walker2d policy that observes its body's length deltas (eps 0.05)."""
    torch.manual_seed(1)
    spec = PolicySpec(17 + 7, 6, (-1.0,) * 6, (1.0,) * 6, hidden=(32, 32), body_observation=("length", 0.05))
    actor = make_actor(spec)
    actor_normalizer(actor).update(torch.randn(200, 24) * 2 + 0.3)
    return str(save_policy(tmp_path_factory.mktemp("teacher") / "teacher.pt", actor, spec, robot="walker2d"))


@pytest.fixture(scope="module")
def adaptive_file(teacher_file, tmp_path_factory):
    torch.manual_seed(2)
    policy = AdaptivePolicy(load_policy(teacher_file), history=H, channels=4, estimate_every=EVERY)
    with torch.no_grad():  # an estimate that moves: weights large enough to reach tanh's range
        for p in policy.estimator.parameters():
            p.mul_(3.0)
    return str(save_adaptive(tmp_path_factory.mktemp("adaptive") / "adaptive.pt", policy))


def test_a_blind_teacher_and_bad_sizes_are_refused(policy_file, teacher_file):
    with pytest.raises(ValueError, match="observe-body"):
        AdaptivePolicy(load_policy(policy_file))
    with pytest.raises(ValueError, match="history must be"):
        AdaptivePolicy(load_policy(teacher_file), history=0)
    with pytest.raises(ValueError, match="channels must be"):
        AdaptivePolicy(load_policy(teacher_file), channels=0)
    with pytest.raises(ValueError, match="estimate_every must be"):
        AdaptivePolicy(load_policy(teacher_file), estimate_every=0)


def test_the_file_round_trips_and_is_blind(adaptive_file, teacher_file):
    policy = load_policy(adaptive_file)
    assert isinstance(policy, AdaptivePolicy)
    assert policy.policy_spec.obs_dim == 17 and policy.policy_spec.body_observation is None
    assert policy.teacher_spec.body_observation == ("length", 0.05)
    adapter = as_policy(policy)
    assert isinstance(adapter, AdaptiveAdapter) and adapter.body_observation is None
    assert adapter.describe()["history"] == H and adapter.describe()["observes_body"] is None
    with pytest.raises(ValueError, match="adaptive policy"):
        load_actor(adaptive_file)
    # the teacher's weights are kept bit for bit
    teacher = load_policy(teacher_file)
    for k, v in teacher.state_dict().items():
        assert torch.equal(v, policy.teacher.state_dict()[k])


def test_a_tampered_file_is_refused(adaptive_file, tmp_path):
    payload = torch.load(adaptive_file, weights_only=True)
    payload["adaptation"]["channels"] = 5
    torch.save(payload, tmp_path / "bad.pt")
    with pytest.raises(ValueError, match="estimator does not match"):
        load_policy(str(tmp_path / "bad.pt"))
    del payload["adaptation"]
    torch.save(payload, tmp_path / "bad2.pt")
    with pytest.raises(ValueError, match="adaptation"):
        load_policy(str(tmp_path / "bad2.pt"))


def test_the_estimator_reads_the_last_h_steps_of_its_own_observations_and_actions(adaptive_file):
    """Against a hand-run episode: at step t the estimator's input is [o_{t-H+1}, a_{t-H}] ... [o_t, a_{t-1}]
    (normalised; zeros before the episode's start), it runs at every EVERY-th step, and the teacher
    acts on (o_t, the last estimate)."""
    policy = load_policy(adaptive_file, deterministic=True)
    adapter = AdaptiveAdapter(policy, deterministic=True)
    env = MultiBodyEnv("walker2d", num_worlds=1, attack="length", eps=0.05, max_episode_steps=30)
    td = env.reset()
    adapter.reset(torch.arange(1), 1)
    obs_seen, act_seen = [], []
    teacher = as_policy(policy.teacher, deterministic=True)
    z = None
    for t in range(50):
        obs = td["observation"]
        action = adapter.actions(obs, torch.zeros(1, 6))
        prev = act_seen[-1] if act_seen else torch.zeros(1, 6)
        obs_seen.append(obs)
        records = [policy.record(o, a) for o, a in zip(obs_seen, [torch.zeros(1, 6), *act_seen], strict=True)]
        window = torch.cat([torch.zeros(1, max(0, H - len(records)), policy.step_dim), torch.stack(records[-H:], 1)], 1)
        assert torch.equal(adapter.last_history, window), t
        if t % EVERY == 0:
            z = policy.estimate(window)
        assert torch.equal(adapter.last_estimate, z)
        assert torch.equal(action, teacher.actions(torch.cat([obs, z], -1), torch.zeros(1, 6)))
        assert torch.equal(policy.record(obs, prev)[:, 17:], prev)  # actions in [-1, 1] map to themselves
        act_seen.append(action)
        td["action"] = action
        td = env.step(td)["next"]
    env.close()
    assert float(z.abs().max()) > 0.1  # the estimate moves
    # the plain (batched matrix product) estimator of training is the same function
    assert torch.allclose(policy.estimate(window, rowwise=False), policy.estimate(window), atol=1e-6)


@pytest.mark.slow  # minutes of the fast tier (#48): CI runs it in the slow tier
def test_episodes_do_not_depend_on_their_batch_and_memory_resets(adaptive_file):
    policy = load_policy(adaptive_file)
    deltas = torch.tensor([[0.0] * 7, [0.05, -0.05, 0.05, -0.05, 0.05, -0.05, 0.05]])
    seeds = torch.tensor([[3, 4, 5], [3, 4, 5]])
    outs = []
    for worlds in (1, 2, 6):
        with Evaluator("walker2d", policy, num_worlds=worlds, max_episode_steps=40) as ev:
            outs.append(ev.evaluate(deltas, 3, seeds=seeds))
    for o in outs[1:]:
        assert torch.equal(o["return"], outs[0]["return"])
    assert not torch.equal(outs[0]["return"][0], outs[0]["return"][1])  # the bodies differ


@pytest.mark.slow  # minutes of the fast tier (#48): CI runs it in the slow tier
def test_torchscript_export_keeps_its_history_inside_and_runs_in_a_plain_gymnasium_loop(adaptive_file, tmp_path):
    """The exported module, called once per step in Gymnasium's own Walker2d-v5 loop, earns the
    return the batched env gives the adaptive policy on the same seed; loaded with ``torchscript:``
    its memory is per world (RecurrentModuleAdapter)."""
    policy = load_policy(adaptive_file, deterministic=True)
    path = export_torchscript(policy, str(tmp_path / "adaptive.ts"))
    module = torch.jit.load(path)
    steps, seeds = 60, [11, 12]
    with Evaluator("walker2d", policy, deterministic=True, num_worlds=2, max_episode_steps=steps) as ev:
        native = ev.evaluate(torch.zeros(1, 7), 2, seeds=torch.tensor([seeds]))["return"][0]
    env = gymnasium.make("Walker2d-v5", max_episode_steps=steps)
    for k, seed in enumerate(seeds):
        module.reset_memory()
        obs, _ = env.reset(seed=seed)
        total, done = 0.0, False
        while not done:
            with torch.no_grad():
                action = module(torch.as_tensor(obs, dtype=torch.float32)[None])[0].numpy()
            obs, r, term, trunc, _ = env.step(action.astype(np.float64))
            total, done = total + r, term or trunc
        assert total == pytest.approx(float(native[k]), rel=1e-4, abs=1e-3)
    env.close()
    adapter = load_torchscript(path)
    assert adapter.kind == "torchscript-recurrent"
    with Evaluator("walker2d", adapter, num_worlds=2, max_episode_steps=steps) as ev:
        scripted = ev.evaluate(torch.zeros(1, 7), 2, seeds=torch.tensor([seeds]))["return"][0]
    assert torch.allclose(scripted, native, rtol=1e-4, atol=1e-3)


def test_gymnasium_workers_start_every_episode_with_a_fresh_history(adaptive_file):
    policy = load_policy(adaptive_file, deterministic=True)
    seeds = torch.tensor([[7, 8, 7]])
    with GymEvaluator("walker2d", policy, workers=1, parallel=False, deterministic=True, max_episode_steps=30) as ev:
        out = ev.evaluate(torch.zeros(1, 7), 3, seeds=seeds)["return"][0]
    with Evaluator("walker2d", policy, deterministic=True, num_worlds=3, max_episode_steps=30) as ev:
        batched = ev.evaluate(torch.zeros(1, 7), 3, seeds=seeds)["return"][0]
    assert float(out[0]) == pytest.approx(float(out[2]), abs=1e-9)  # the same seed, after another episode
    assert torch.allclose(out, batched, rtol=1e-5, atol=1e-4)


def tiny(teacher, **kw) -> AdaptConfig:
    values = dict(
        teacher=teacher,
        history=H,
        channels=4,
        estimate_every=EVERY,
        iterations=2,
        bodies=4,
        episodes=2,
        num_worlds=8,
        max_episode_steps=25,
        keep=0.5,
        eval_every=1,
        vertex_episodes=1,
        final_episodes=4,
        oracle_iterations=1,
    )
    return AdaptConfig(**{**values, **kw})


@pytest.mark.slow  # minutes of the fast tier (#48): CI runs it in the slow tier
def test_training_fits_the_estimator_and_writes_its_run_folder(teacher_file, tmp_path):
    out = tmp_path / "run"
    result = train_adaptive(tiny(teacher_file, epochs=60, lr=1e-2, channels=8, eval_every=2), str(out))
    rows = result.history
    assert [r["iteration"] for r in rows] == [1, 2]
    assert rows[0]["acted_on"] == "true body" and rows[1]["acted_on"] == "estimate"
    assert rows[-1]["train_mse"] < rows[0]["estimate_rmse_fresh"] ** 2  # the fit learns something
    assert {"vertex_worst_return", "vertex_worst_share"} <= set(rows[1]) - set(rows[0])
    for name in ("config.json", "checkpoint.pt", "history.csv", "curve.png", "policy.pt", "results.json"):
        assert (out / name).is_file(), name
    policy = load_policy(str(out / "policy.pt"))
    assert isinstance(policy, AdaptivePolicy) and policy.results["episodes"] == 4
    for k, v in result.policy.estimator.state_dict().items():
        assert torch.equal(v, policy.estimator.state_dict()[k])
    assert json.loads((out / "config.json").read_text())["history"] == H


@pytest.mark.slow  # minutes of the fast tier (#48): CI runs it in the slow tier
def test_a_run_stopped_after_a_checkpoint_resumes_where_it_stopped(teacher_file, tmp_path):
    out = str(tmp_path / "run")

    def stop(row):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        train_adaptive(tiny(teacher_file, eval_every=0), out, progress_fn=stop)
    assert os.path.isfile(os.path.join(out, "checkpoint.pt")) and not os.path.isfile(os.path.join(out, "policy.pt"))
    result = train_adaptive(AdaptConfig(), out, resume=True)  # the recorded settings, not these
    assert [r["iteration"] for r in result.history] == [1, 2]
    longer = train_adaptive(AdaptConfig(), out, resume=True, iterations=3)  # a finished run, lengthened
    assert [r["iteration"] for r in longer.history] == [1, 2, 3]
    assert longer.metrics["changes"] == [{"iteration": 2, "setting": "iterations", "from": 2, "to": 3}]
    with pytest.raises(ValueError, match="cannot stop at 1"):
        train_adaptive(AdaptConfig(), out, resume=True, iterations=1)
    with pytest.raises(ValueError, match=r"exists and is not empty"):
        train_adaptive(tiny(teacher_file), out)


@pytest.mark.slow  # minutes of the fast tier (#48): CI runs it in the slow tier
def test_every_evaluation_of_a_run_has_its_episode_length_and_records_it(teacher_file, tmp_path, monkeypatch):
    """The rollouts, the vertex checks and the final evaluation all run max_episode_steps (25) steps at most."""
    lengths = []

    class Recording(adaptation.Evaluator):
        def __init__(self, *args, **kw):
            lengths.append(kw.get("max_episode_steps", "the default"))
            super().__init__(*args, **kw)

    monkeypatch.setattr(adaptation, "Evaluator", Recording)
    out = tmp_path / "run"
    result = train_adaptive(tiny(teacher_file, iterations=1, eval_every=0, final_episodes=3), str(out))
    assert lengths == [25] * 3  # the rollouts, the final evaluation, the vertex check (as every vertex check)
    results = json.loads((out / "results.json").read_text())
    assert results["max_episode_steps"] == 25 and 1 <= results["length_mean"] <= 25
    assert result.metrics["max_episode_steps"] == load_policy(str(out / "policy.pt")).results["max_episode_steps"]


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"history": 0}, "history must be"),
        ({"keep": 0.0}, "keep must be"),
        ({"share": 1.5}, "share must be"),
        ({"channels": 0}, "channels must be"),
        ({"estimate_every": 0}, "estimate_every must be"),
        ({"lr": 0}, "lr must be"),
        ({"buffer": 100_000_000}, "buffer: 100000000 steps of .* float16 histories need about"),
    ],
)
def test_bad_settings_are_named_before_anything_is_written(teacher_file, tmp_path, change, message):
    with pytest.raises(ValueError, match=message):
        train_adaptive(tiny(teacher_file, **change), str(tmp_path / "run"))
    assert not (tmp_path / "run").exists()


def test_a_blind_teacher_is_refused_before_anything_is_written(policy_file, tmp_path):
    with pytest.raises(ValueError, match="observe-body"):
        train_adaptive(tiny(policy_file), str(tmp_path / "run"))
    assert not (tmp_path / "run").exists()


def test_the_command_line(teacher_file, tmp_path, capsys):
    assert adapt_main(["--history", "0", "--teacher", teacher_file, "--out", str(tmp_path / "r")]) == 2
    assert "history must be" in capsys.readouterr().err
    assert adapt_main(["--out", str(tmp_path / "r"), "--resume", "--history", "4"]) == 2
    assert "may change only --iterations, not --history" in capsys.readouterr().err
    args = ["--teacher", teacher_file, "--history", "40", "--channels", "2", "--iterations", "1", "--bodies", "2"]
    args += ["--episodes", "1", "--num-worlds", "2", "--max-episode-steps", "10", "--final-episodes", "2"]
    args += ["--vertex-episodes", "0", "--out", str(tmp_path / "r")]
    assert adapt_main(args) == 0
    assert "r/policy.pt" in capsys.readouterr().out
