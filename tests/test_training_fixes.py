"""PPO training's frame budget, its resume after Ctrl-C and what its curve and console report (#46)."""

from __future__ import annotations

import json
import logging
import signal

import pytest
import torch

from torchrl_abs.cli import train as recipe
from torchrl_abs.training import PPOConfig, train
from torchrl_abs.training import run as training_run

#: 8 worlds x 64 steps: 512 frames a batch
TINY = ["--robot", "walker2d", "--num-worlds", "8", "--rollout-steps", "64", "--minibatch-size", "256"]
TINY += ["--epochs", "1", "--eval-every", "2", "--eval-episodes", "2", "--final-eval-episodes", "3"]
TINY += ["--max-episode-steps", "50", "--checkpoint-every", "1", "--hidden", "8", "8"]


def _read(folder, name: str) -> dict:
    return json.loads((folder / name).read_text())


# ---------------------------------------------------------------------- the frame budget
def test_a_budget_under_one_batch_is_refused_before_anything_is_written(tmp_path, capsys):
    out = tmp_path / "run"
    assert recipe.main([*TINY, "--total-frames", "50", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "total_frames (50) is less than one batch: frames_per_batch = num_worlds * rollout_steps" in err
    assert "= 8 * 64 = 512; give total_frames >= 512 or a smaller num_worlds / rollout_steps" in err
    assert not out.exists()
    with pytest.raises(ValueError, match=r"total_frames \(127\) is less than one batch"):
        PPOConfig.from_flat(total_frames=127, num_worlds=2, rollout_steps=64, minibatch_size=64).validate()
    with pytest.raises(ValueError, match=r"total_frames must be an integer, got 1024\.0"):
        PPOConfig.from_flat(total_frames=1024.0, num_worlds=2, rollout_steps=64, minibatch_size=64).validate()


def test_a_budget_between_batches_is_rounded_down_said_and_recorded(tmp_path, caplog):
    out = tmp_path / "run"
    with caplog.at_level(logging.INFO, logger="torchrl_abs"):
        assert recipe.main([*TINY, "--total-frames", "1300", "--out", str(out)]) == 0
    assert "total_frames 1300 is not a multiple of frames_per_batch 512" in caplog.text
    assert "the run trains 1024 frames, 2 whole batches (total_frames rounded down to 1024)" in caplog.text
    assert _read(out, "config.json")["ppo"]["total_frames"] == _read(out, "results.json")["frames"] == 1024
    # a resumed run's new budget is rounded too, and recorded as it runs
    caplog.clear()
    with caplog.at_level(logging.INFO, logger="torchrl_abs"):
        assert recipe.main(["--out", str(out), "--resume", "--total-frames", "1600"]) == 0
    assert "rounded down to 1536" in caplog.text and "20000000" not in caplog.text  # of the run, not the defaults
    results = _read(out, "results.json")
    assert _read(out, "config.json")["ppo"]["total_frames"] == results["frames"] == 1536
    assert results["resumes"] == [{"iteration": 2, "setting": "total_frames", "from": 1024, "to": 1536}]


# ---------------------------------------------------------------------- resume after Ctrl-C
def _config(robot: str, morph: str, env: str = "batched") -> PPOConfig:
    worlds, steps = (4, 32) if env == "batched" else (1, 64)  # 128 or 64 frames a batch, 4 batches
    return PPOConfig.from_flat(
        robot=robot,
        env=env,
        morph=morph,
        total_frames=4 * worlds * steps,
        num_worlds=worlds,
        rollout_steps=steps,
        minibatch_size=48,  # not a divisor of the batch: the minibatch order runs across iterations
        epochs=2,
        hidden=(8, 8),
        eval_every=2,
        eval_episodes=1,
        final_eval_episodes=1,
        max_episode_steps=20,  # episodes end inside batches: some are in flight at every boundary
        checkpoint_every=100,  # the only checkpoint of the stopped run is the one of its Ctrl-C
        threads=1,
    )


def _ctrl_c_after(iteration: int):
    """A progress callback that sends this process SIGINT, as a terminal's Ctrl-C does, after ``iteration``."""

    def callback(row: dict) -> None:
        if row["iteration"] == iteration:
            signal.raise_signal(signal.SIGINT)

    return callback


def _stopped_and_resumed(cfg: PPOConfig, out: str):
    with pytest.raises(KeyboardInterrupt):
        train(cfg, out, progress_fn=_ctrl_c_after(2))
    state = torch.load(f"{out}/checkpoint.pt", weights_only=True)
    assert state["iteration"] == 2
    return train(PPOConfig.from_dict(cfg.to_dict()), out, resume=True)


@pytest.mark.parametrize(
    ("robot", "morph"),
    [
        ("walker2d", "none"),  # mujoco.batch worlds
        ("walker2d", "uniform"),  # a body per episode, bodies in flight
        ("ant", "none"),  # a world per MjData (contact forces)
    ],
)
@pytest.mark.slow  # minutes of the fast tier (#48): CI runs it in the slow tier
def test_a_run_resumed_after_ctrl_c_is_the_uninterrupted_run_bit_for_bit(tmp_path, robot, morph):
    straight = train(_config(robot, morph), str(tmp_path / "straight"))
    resumed = _stopped_and_resumed(_config(robot, morph), str(tmp_path / "stopped"))
    mine, theirs = straight.actor.state_dict(), resumed.actor.state_dict()
    assert mine.keys() == theirs.keys()
    for key, value in mine.items():
        assert torch.equal(value, theirs[key]), key
    for key, value in straight.critic.state_dict().items():
        assert torch.equal(value, resumed.critic.state_dict()[key]), key
    numbers = ("train/reward", "train/loss_objective", "train/episode_return", "eval/return_mean")
    for a, b in zip(straight.history, resumed.history, strict=True):
        assert {k: a.get(k) for k in numbers} == {k: b.get(k) for k in numbers}, a["iteration"]
    assert straight.metrics["return_mean"] == resumed.metrics["return_mean"]
    assert straight.metrics["resumed_at"] == []
    assert resumed.metrics["resumed_at"] == [{"iteration": 2, "frames": 256, "exact": True}]


def test_a_resume_on_torchrl_envs_records_that_its_episodes_started_anew(tmp_path):
    """Gymnasium workers cannot hand their episodes over: the resumed run says so in its results."""
    out = tmp_path / "serial"
    resumed = _stopped_and_resumed(_config("walker2d", "none", env="serial"), str(out))
    assert resumed.metrics["resumed_at"] == [{"iteration": 2, "frames": 128, "exact": False}]
    assert _read(out, "results.json")["resumed_at"] == resumed.metrics["resumed_at"]


# ---------------------------------------------------------------------- the curve and the console
def test_the_curve_marks_the_final_evaluation_the_console_prints(tmp_path, capsys, monkeypatch):
    figures = []
    save = training_run.save_figure

    def keep(fig, path, **kw):
        figures.append(fig)
        return save(fig, path, **kw)

    monkeypatch.setattr(training_run, "save_figure", keep)
    out = tmp_path / "run"
    assert recipe.main([*TINY, "--total-frames", "1024", "--out", str(out)]) == 0
    results = _read(out, "results.json")
    assert results["episodes"] == 3 and results["max_episode_steps"] == 50 and results["length_mean"] <= 50
    console = capsys.readouterr().out
    assert (
        f"walker2d: final evaluation, return {results['return_mean']:.0f} ± {results['return_std']:.0f} over 3 "
        "episodes of at most 50 steps" in console
    )
    (ax,) = figures[-1].axes  # the last curve.png written: after the final evaluation
    labels = {c.get_label(): c for c in ax.containers}
    final = labels[f"final evaluation, 3 episodes: {results['return_mean']:.0f} (results.json)"]
    assert list(final.lines[0].get_xdata()) == [1024]
    assert list(final.lines[0].get_ydata()) == [results["return_mean"]]
    assert "periodic evaluations of 2 episodes (stochastic policy)" in labels
