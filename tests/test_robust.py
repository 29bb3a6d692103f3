"""Robust training over body shapes: the sampler, the reset transform, --morph uniform|adversarial."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest
import torch
from tensordict import TensorDict
from torchrl.collectors import Collector
from torchrl.envs import TransformedEnv

from torchrl_abs import seeds, training
from torchrl_abs.cli import train as train_cli
from torchrl_abs.envs import MultiBodyEnv
from torchrl_abs.policies import load_policy
from torchrl_abs.robust import BodyArchive, BodyRandomization, BodySampler, box_vertices, sweep_vertices
from torchrl_abs.training import PPOConfig

# a tiny training run: 512 frames per iteration, 50-step episodes
TINY = ["--robot", "walker2d", "--total-frames", "2048", "--num-worlds", "8", "--rollout-steps", "64"]
TINY += ["--minibatch-size", "256", "--epochs", "2", "--eval-every", "2", "--eval-episodes", "2"]
TINY += ["--final-eval-episodes", "2", "--max-episode-steps", "50", "--checkpoint-every", "1"]

ADVERSARIAL = ["--morph", "adversarial", "--morph-every", "1", "--morph-pop-size", "4"]
ADVERSARIAL += ["--morph-generations", "1", "--morph-episodes", "1", "--morph-share", "1.0"]


def test_sampler_draws_in_the_box_and_from_the_archive():
    uniform = BodySampler(7, 0.05, seed=0).sample(1000)
    assert uniform.shape == (1000, 7) and np.abs(uniform).max() <= 0.05
    assert np.abs(uniform).max() > 0.049 and abs(uniform.mean()) < 0.005  # fills the box
    archive = BodyArchive(2)
    sampler = BodySampler(7, 0.05, share=1.0, archive=archive, seed=0)
    assert np.abs(sampler.sample(3)).max() <= 0.05 and sampler.from_archive == 0  # empty archive: uniform
    for k in range(3):  # the oldest body leaves a full archive
        archive.add(np.full(7, 0.01 * (k + 1)), fitness=100.0 - k, iteration=k)
    assert len(archive) == 2 and [e["iteration"] for e in archive.entries] == [1, 2]
    drawn = sampler.sample(50)
    assert {round(float(d[0]), 6) for d in drawn} == {0.02, 0.03}
    half = BodySampler(7, 0.05, share=0.5, archive=archive, seed=1)
    half.sample(2000)
    assert 0.45 < half.from_archive / half.drawn < 0.55


def test_sampler_puts_a_share_of_the_box_draws_on_vertices():
    sampler = BodySampler(7, 0.05, vertices=0.5, seed=0)
    drawn = sampler.sample(2000)
    at_vertex = np.isclose(np.abs(drawn), 0.05, rtol=0, atol=1e-15).all(axis=1)
    assert sampler.at_vertices == int(at_vertex.sum()) and 0.45 < at_vertex.mean() < 0.55
    corners = {tuple(np.sign(d).astype(int)) for d in drawn[at_vertex]}
    assert len(corners) > 100  # 2^7 = 128 vertices, each part's sign drawn independently
    assert (np.abs(drawn[~at_vertex]) < 0.05).all()  # the rest uniform inside
    # without vertices the stream of bodies is the one of earlier runs (no extra draws)
    np.testing.assert_array_equal(
        BodySampler(7, 0.05, seed=4).sample(9), np.random.default_rng(4).uniform(-0.05, 0.05, (9, 7))
    )
    # the archive share applies first: every draw from a full-share archive is the archive's body
    archive = BodyArchive(1)
    archive.add(np.full(7, 0.01), 1.0, 0)
    both = BodySampler(7, 0.05, share=1.0, archive=archive, vertices=1.0, seed=0)
    np.testing.assert_array_equal(both.sample(5), np.full((5, 7), 0.01))
    with pytest.raises(ValueError, match=r"morph_vertices must be in \[0, 1\]"):
        BodySampler(7, 0.05, vertices=1.5)


def test_sampler_state_round_trips():
    archive = BodyArchive(4)
    archive.add(np.full(4, 0.02), 10.0, 5)
    a = BodySampler(4, 0.05, share=0.3, archive=archive, seed=3, vertices=0.4)
    a.sample(17)
    state = a.state_dict()
    torch.save(state, "/dev/null")  # plain values: savable, and loadable with weights_only
    b = BodySampler(4, 0.05, share=0.3, archive=BodyArchive(4), seed=99, vertices=0.4)
    b.load_state_dict(state)
    np.testing.assert_array_equal(a.sample(40), b.sample(40))
    assert (a.drawn, a.from_archive, a.at_vertices) == (b.drawn, b.from_archive, b.at_vertices)
    assert a.at_vertices > 0 and b.archive.entries == archive.entries


def test_transform_gives_reset_worlds_new_bodies_and_keeps_the_others():
    base = MultiBodyEnv("walker2d", num_worlds=4, attack="length", eps=0.05, seed=0, max_episode_steps=20)
    env = TransformedEnv(base, BodyRandomization(BodySampler(base.space.dim, 0.05, seed=0)))
    td = env.reset()
    first = td["morph", "delta"].clone()
    assert len({tuple(d) for d in first.tolist()}) == 4 and first.abs().max() <= 0.05
    np.testing.assert_array_equal(base.delta, first.numpy())  # the env really carries them
    reset = td.clone()
    reset["_reset"] = torch.tensor([[True], [False], [True], [False]])
    env.reset(reset)
    after = torch.as_tensor(base.delta)
    assert torch.equal(after[[1, 3]], first[[1, 3]])
    assert not torch.equal(after[0], first[0]) and not torch.equal(after[2], first[2])


def test_collector_episodes_run_on_different_bodies():
    """A whole collection, as the trainer runs it: every episode's delta is recorded in the batch."""
    cfg = PPOConfig.from_flat(robot="walker2d", num_worlds=4, minibatch_size=256, morph="uniform", max_episode_steps=10)
    cfg.validate()
    sampler = training.make_sampler(cfg)
    env = training.make_train_env(cfg, {"num_threads": 1, "max_episode_steps": 10}, sampler)
    collector = Collector(env, None, frames_per_batch=4 * 35, total_frames=-1)
    data = next(iter(collector))
    collector.shutdown()
    deltas = {tuple(d) for d in data["morph", "delta"].reshape(-1, 7).tolist()}
    # 35 steps of 10-step episodes: at least 4 bodies per world (the first, and one per reset)
    assert len(deltas) >= 16 and sampler.drawn >= 16
    done = data["next", "done"].squeeze(-1)
    for w in range(4):  # the body changes only across an episode boundary
        d = data["morph", "delta"][w]
        changes = (d[1:] != d[:-1]).any(-1)
        assert torch.equal(changes, changes & done[w, :-1])


@pytest.mark.slow  # minutes of the fast tier (#48): CI runs it in the slow tier
def test_uniform_training_through_the_recipe(tmp_path):
    out = str(tmp_path / "run")
    assert train_cli.main([*TINY, "--morph", "uniform", "--morph-eps", "0.03", "--out", out]) == 0
    policy = load_policy(os.path.join(out, "policy.pt"))
    assert policy.config["morph"]["mode"] == "uniform" and policy.config["morph"]["eps"] == 0.03
    ckpt = torch.load(os.path.join(out, "checkpoint.pt"), weights_only=True)
    assert ckpt["morph"]["drawn"] > 8 and ckpt["morph"]["archive"] is None
    assert ckpt["history"][-1]["morph/bodies_drawn"] == ckpt["morph"]["drawn"]


def test_vertex_training_through_the_recipe(tmp_path):
    """--morph-vertices 1: every body the training env received is a vertex of the box."""
    out = str(tmp_path / "run")
    argv = [*TINY, "--morph", "uniform", "--morph-vertices", "1", "--total-frames", "512", "--out", out]
    seen = []  # the bodies the batched env carries after each reset of the training worlds
    original = MultiBodyEnv._reset

    def spy(self, tensordict, **kwargs):
        out = original(self, tensordict, **kwargs)
        if self.batch_size[0] == 8:  # the 8 training worlds (the evaluations run 2)
            seen.append(torch.as_tensor(self.delta.copy()))
        return out

    try:
        MultiBodyEnv._reset = spy
        assert train_cli.main(argv) == 0
    finally:
        MultiBodyEnv._reset = original
    deltas = torch.cat([d.reshape(-1, 7) for d in seen])
    assert len(deltas) >= 8 and torch.allclose(deltas.abs(), torch.full_like(deltas, 0.05))
    ckpt = torch.load(os.path.join(out, "checkpoint.pt"), weights_only=True)
    assert ckpt["morph"]["at_vertices"] == ckpt["morph"]["drawn"] > 0
    assert load_policy(os.path.join(out, "policy.pt")).config["morph"]["vertices"] == 1


@pytest.mark.slow  # minutes of the fast tier (#48): CI runs it in the slow tier
def test_adversarial_training_fills_the_archive_and_resumes_it(tmp_path):
    out = str(tmp_path / "run")
    argv = [*TINY, *ADVERSARIAL, "--total-frames", "1024", "--out", out]  # 2 iterations of 512 frames
    assert train_cli.main(argv) == 0
    ckpt = torch.load(os.path.join(out, "checkpoint.pt"), weights_only=True)
    archive = ckpt["morph"]["archive"]["entries"]
    assert [e["iteration"] for e in archive] == [1, 2]  # one attack per iteration, its body kept
    assert all(np.abs(e["delta"]).max() <= 0.05 + 1e-12 for e in archive)
    assert archive[0]["delta"] != archive[1]["delta"]
    rows = ckpt["history"]
    assert rows[-1]["morph/archive_size"] == 2 and rows[-1]["morph/attack_return"] == archive[1]["fitness"]
    assert rows[-1]["morph/from_archive"] > 0  # share 1.0: resets after the first attack draw from it
    # resume: the archive and the sampler continue from the checkpoint, the schedule goes on
    assert train_cli.main(["--out", out, "--resume", "--total-frames", "1536"]) == 0
    resumed = torch.load(os.path.join(out, "checkpoint.pt"), weights_only=True)
    entries = resumed["morph"]["archive"]["entries"]
    assert entries[:2] == archive and [e["iteration"] for e in entries] == [1, 2, 3]
    # cumulative counts: the resumed collector's first reset alone draws 8 bodies more
    assert resumed["morph"]["drawn"] >= ckpt["morph"]["drawn"] + 8
    assert load_policy(os.path.join(out, "policy.pt")).config["morph"]["mode"] == "adversarial"


@pytest.mark.slow  # minutes of the fast tier (#48): CI runs it in the slow tier
def test_adversarial_attacks_can_start_from_the_archive(tmp_path, monkeypatch):
    """--morph-seed K: every attack after the first has the K archived bodies with the lowest
    attacked return in DE's initial population."""
    import torchrl_abs.training.adversary as attack  # where the in-training adversary finds run_attack

    seen, original = [], attack.run_attack

    def spy(cfg, *args, **kwargs):
        seen.append(cfg.init_bodies)
        inits.append(cfg.init)
        return original(cfg, *args, **kwargs)

    inits = []
    monkeypatch.setattr(attack, "run_attack", spy)
    out = str(tmp_path / "run")
    argv = [*TINY, *ADVERSARIAL, "--morph-seed", "2", "--morph-init", "vertices", "--total-frames", "1536"]
    assert train_cli.main([*argv, "--out", out]) == 0  # 3 attacks
    assert inits == ["vertices"] * 3
    entries = torch.load(os.path.join(out, "checkpoint.pt"), weights_only=True)["morph"]["archive"]["entries"]
    assert len(seen) == 3 and seen[0] == () and seen[1] == (tuple(entries[0]["delta"]),)
    first, second = sorted(entries[:2], key=lambda e: e["fitness"])
    assert seen[2] == (tuple(first["delta"]), tuple(second["delta"]))
    assert load_policy(os.path.join(out, "policy.pt")).config["morph"]["seed"] == 2


def test_archive_refreshes_a_body_found_again():
    archive = BodyArchive(4)
    archive.add([0.05, -0.05], fitness=300.0, iteration=1)
    archive.add([0.05, 0.05], fitness=500.0, iteration=1)
    archive.add([0.05, -0.05], fitness=200.0, iteration=2)  # the same vertex, found again
    assert [(e["delta"], e["fitness"], e["iteration"]) for e in archive.entries] == [
        ([0.05, 0.05], 500.0, 1),
        ([0.05, -0.05], 200.0, 2),
    ]


def test_sweep_vertices_runs_every_vertex_on_common_seeds():
    """box_vertices: the 2^D distinct sign patterns; sweep_vertices: each vertex's mean return is
    the one the Evaluator gives that body alone on the same seeds."""
    from torchrl_abs.evaluation import Evaluator
    from torchrl_abs.policies import load_policy as load

    signs = box_vertices(3)
    assert signs.shape == (8, 3) and len({tuple(r) for r in signs}) == 8 and set(np.unique(signs)) == {-1.0, 1.0}
    with pytest.raises(ValueError, match="2\\^13 vertices, more than the 4096"):
        box_vertices(13)
    evaluator = Evaluator("walker2d", load("walker2d"), eps=0.05, num_worlds=16, max_episode_steps=30)
    try:
        signs, returns = sweep_vertices(evaluator, 0.05, 2, seed=123)
        assert signs.shape == (128, 7) and returns.shape == (128,)
        for i in (0, 77, 127):
            alone = evaluator.evaluate(torch.as_tensor(0.05 * signs[i : i + 1]), 2, seeds=torch.tensor([[123, 124]]))
            assert returns[i] == pytest.approx(float(alone["return"].mean()), rel=1e-12)
    finally:
        evaluator.close()


@pytest.mark.slow  # minutes of the fast tier (#48): CI runs it in the slow tier
def test_vertex_sweep_training_keeps_the_worst_vertices(tmp_path, monkeypatch):
    """--morph-optimizer vertices: every sweep runs all 128 vertices of Walker2d's length box on its
    own seeds, and its --morph-top worst join the archive, worst last; resume continues the sweeps."""
    import torchrl_abs.training.adversary as robust  # where the adversary finds sweep_vertices

    sweeps, original = [], robust.sweep_vertices

    def spy(evaluator, eps, episodes, seed, progress=None):
        signs, returns = original(evaluator, eps, episodes, seed, progress)
        sweeps.append((seed, signs, returns))
        return signs, returns

    monkeypatch.setattr(robust, "sweep_vertices", spy)
    out = str(tmp_path / "run")
    argv = [*TINY, *ADVERSARIAL, "--morph-optimizer", "vertices", "--morph-top", "3", "--morph-archive", "8"]
    assert train_cli.main([*argv, "--total-frames", "1024", "--out", out]) == 0  # 2 sweeps
    ckpt = torch.load(os.path.join(out, "checkpoint.pt"), weights_only=True)
    entries = ckpt["morph"]["archive"]["entries"]
    assert [s[0] for s in sweeps] == [seeds.VERTEX_SWEEP_SEED + 1, seeds.VERTEX_SWEEP_SEED + 2]
    held = {}
    for iteration, (_, signs, returns) in enumerate(sweeps, start=1):
        worst = np.argsort(returns, kind="stable")[:3][::-1]
        for i in worst:  # a vertex found again moves to the newest place
            held.pop(tuple(0.05 * signs[i]), None)
            held[tuple(0.05 * signs[i])] = (float(returns[i]), iteration)
        row = next(r for r in ckpt["history"] if r["iteration"] == iteration)
        assert row["morph/attack_return"] == returns.min() and row["morph/vertex_mean"] == pytest.approx(returns.mean())
    assert [(tuple(e["delta"]), (e["fitness"], e["iteration"])) for e in entries] == list(held.items())[-8:]
    assert all(np.allclose(np.abs(e["delta"]), 0.05) for e in entries)
    assert ckpt["history"][-1]["morph/from_archive"] > 0
    assert train_cli.main(["--out", out, "--resume", "--total-frames", "1536"]) == 0
    assert [s[0] for s in sweeps][-1] == seeds.VERTEX_SWEEP_SEED + 3
    config = load_policy(os.path.join(out, "policy.pt")).config
    assert config["morph"]["optimizer"] == "vertices" and config["morph"]["top"] == 3


def test_mirror_puts_each_found_body_and_its_mirror_image_in_the_archive(tmp_path):
    """--morph-mirror true: after every attack the archive holds its body and that body with the
    right and left parts swapped (walker2d: torso, right thigh/leg/foot, left thigh/leg/foot)."""
    out = str(tmp_path / "run")
    argv = [*TINY, *ADVERSARIAL, "--morph-mirror", "true", "--total-frames", "1024", "--out", out]
    assert train_cli.main(argv) == 0
    entries = torch.load(os.path.join(out, "checkpoint.pt"), weights_only=True)["morph"]["archive"]["entries"]
    assert [e["iteration"] for e in entries] == [1, 1, 2, 2]
    for found, mirror in (entries[0:2], entries[2:4]):
        d = found["delta"]
        assert mirror["delta"] == [d[0], d[4], d[5], d[6], d[1], d[2], d[3]]
        assert mirror["fitness"] == found["fitness"] and mirror["delta"] != d
    assert load_policy(os.path.join(out, "policy.pt")).config["morph"]["mirror"] is True


def _attack_result(path, delta, attacked, robot="walker2d", attack="length"):
    """A minimal attack result.json (the fields --morph-init-body reads)."""
    os.makedirs(path, exist_ok=True)
    result = {"robot": robot, "attack": attack, "delta_best": delta, "attacked_reward": {"mean": attacked}}
    with open(os.path.join(path, "result.json"), "w") as f:
        json.dump(result, f)
    return str(path)


@pytest.mark.slow  # minutes of the fast tier (#48): CI runs it in the slow tier
def test_archive_can_start_from_known_bodies(tmp_path, monkeypatch, capsys):
    """--morph-init-body: bodies of earlier attacks start the archive (iteration -1), the first
    attack starts from them with --morph-seed, and the config records them (delta, fitness, file)."""
    import torchrl_abs.training.adversary as attack  # where the in-training adversary finds run_attack

    seen, original = [], attack.run_attack

    def spy(cfg, *args, **kwargs):
        seen.append(cfg.init_bodies)
        return original(cfg, *args, **kwargs)

    monkeypatch.setattr(attack, "run_attack", spy)
    weak = _attack_result(tmp_path / "weak", [0.01] * 7, 3000.0)
    strong = _attack_result(tmp_path / "strong", [-0.05, 0.05, 0.0, 0.02, -0.03, 0.04, 0.05], 400.0)
    out = str(tmp_path / "run")
    argv = [*TINY, *ADVERSARIAL, "--morph-seed", "2", "--total-frames", "512", "--out", out]
    assert train_cli.main([*argv, "--morph-init-body", weak, os.path.join(strong, "result.json")]) == 0
    entries = torch.load(os.path.join(out, "checkpoint.pt"), weights_only=True)["morph"]["archive"]["entries"]
    assert [e["iteration"] for e in entries] == [-1, -1, 1]
    assert entries[0]["delta"] == [0.01] * 7 and entries[1]["fitness"] == 400.0
    assert seen == [(tuple(entries[1]["delta"]), tuple(entries[0]["delta"]))]  # the strongest first
    recorded = load_policy(os.path.join(out, "policy.pt")).config["morph"]["init_bodies"]
    assert [b["source"] for b in recorded] == [os.path.join(weak, "result.json"), os.path.join(strong, "result.json")]
    # with --morph-mirror true each known body enters the archive with its mirror image
    mirrored_out = str(tmp_path / "mirrored")
    argv = [*TINY, *ADVERSARIAL, "--morph-mirror", "true", "--total-frames", "512", "--out", mirrored_out]
    assert train_cli.main([*argv, "--morph-init-body", strong]) == 0
    entries = torch.load(os.path.join(mirrored_out, "checkpoint.pt"), weights_only=True)["morph"]["archive"]["entries"]
    assert [e["iteration"] for e in entries] == [-1, -1, 1, 1]
    assert entries[1]["delta"] == [-0.05, -0.03, 0.04, 0.05, 0.05, 0.0, 0.02] and entries[1]["fitness"] == 400.0
    # bodies that do not fit the run are refused before anything is written
    wide = _attack_result(tmp_path / "wide", [0.08] * 7, 100.0)
    thick = _attack_result(tmp_path / "thick", [0.01] * 7, 100.0, attack="thickness")
    short = _attack_result(tmp_path / "short", [0.01] * 3, 100.0)
    for bad, message in (
        ([*ADVERSARIAL, "--morph-init-body", wide], "lies outside the morph_eps box (max |delta| 0.08 > 0.05)"),
        ([*ADVERSARIAL, "--morph-init-body", thick], "is a thickness attack on 'walker2d', not a length attack"),
        ([*ADVERSARIAL, "--morph-init-body", short], "body 0 must have 7 finite length deltas"),
        ([*ADVERSARIAL, "--morph-init-body", str(tmp_path)], "is not an attack's result.json"),
        (["--morph", "uniform", "--morph-init-body", weak], "start the archive of morph 'adversarial', not 'uniform'"),
    ):
        assert train_cli.main([*TINY, *bad, "--out", str(tmp_path / "x")]) == 2
        assert message in capsys.readouterr().err
        assert not os.path.exists(tmp_path / "x")


@pytest.mark.slow  # minutes of the fast tier (#48): CI runs it in the slow tier
def test_init_from_starts_from_another_runs_weights(tmp_path, capsys):
    src, out = str(tmp_path / "src"), str(tmp_path / "fine")
    assert train_cli.main([*TINY, "--total-frames", "512", "--out", src]) == 0
    # a near-zero learning rate: the fine-tuned weights are the source's (a fresh init is not)
    argv = [*TINY, "--total-frames", "512", "--morph", "uniform", "--lr", "1e-12", "--seed", "7"]
    assert train_cli.main([*argv, "--init-from", src, "--out", out]) == 0
    a = torch.load(os.path.join(src, "checkpoint.pt"), weights_only=True)
    b = torch.load(os.path.join(out, "checkpoint.pt"), weights_only=True)
    # the network and the log std (the normaliser's loc/var/count go on updating)
    weights = [k for k in a["actor"] if not k.endswith((".loc", ".var", ".count"))]
    assert sum(k.endswith("weight") for k in weights) == 3 and any(k.endswith("log_std") for k in weights)
    for k in weights:
        torch.testing.assert_close(b["actor"][k], a["actor"][k], atol=1e-6, rtol=0)
    for k in (k for k in a["critic"] if k.endswith("weight")):
        torch.testing.assert_close(b["critic"][k], a["critic"][k], atol=1e-6, rtol=0)
    count = next(k for k in a["actor"] if k.endswith(".count"))
    assert b["actor"][count] > a["actor"][count]  # the observation statistics continue
    assert b["frames"] == 512 and b["iteration"] == 1  # this run's own counters
    assert b["scaler"]["count"] > a["scaler"]["count"]  # the return statistics continue
    results = json.loads(open(os.path.join(out, "results.json")).read())
    recorded = {**results["init_from"], "path": os.path.abspath(results["init_from"]["path"])}  # as ./src
    assert recorded == {"path": src, "iteration": 1, "frames": 512, "morph": "none"}
    assert load_policy(os.path.join(out, "policy.pt")).config["init_from"] == src
    # a fresh run with another seed starts elsewhere
    fresh = str(tmp_path / "fresh")
    assert train_cli.main([*argv, "--out", fresh]) == 0
    c = torch.load(os.path.join(fresh, "checkpoint.pt"), weights_only=True)
    assert not torch.allclose(c["actor"][weights[0]], a["actor"][weights[0]])
    # a network or robot that does not match is refused before anything is written
    for bad, message in (
        (["--hidden", "32", "32"], "was trained with hidden [64, 64]; this run has [32, 32]"),
        (["--robot", "hopper"], "was trained with robot 'walker2d'; this run has 'hopper'"),
    ):
        assert train_cli.main([*TINY, *bad, "--init-from", src, "--out", str(tmp_path / "x")]) == 2
        assert message in capsys.readouterr().err
        assert not os.path.exists(tmp_path / "x")
    assert train_cli.main([*TINY, "--init-from", str(tmp_path / "none"), "--out", str(tmp_path / "x")]) == 2
    assert "is not a training run folder (no such folder)" in capsys.readouterr().err
    assert train_cli.main([*TINY, "--init-from", out, "--out", out]) == 2
    assert "this run's own folder" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--morph", "gaussian"], "argument --morph: invalid choice: 'gaussian'"),
        (["--morph", "uniform", "--morph-eps", "1.5"], "morph_eps must be in (0, 1)"),
        (["--morph", "uniform", "--morph-eps", "0"], "morph_eps must be in (0, 1)"),
        (["--morph-share", "1.2"], "morph_share must be in [0, 1]"),
        (["--morph", "uniform", "--morph-vertices", "-0.1"], "morph_vertices must be in [0, 1]"),
        (["--morph-vertices", "0.5"], "morph_vertices: with morph 'none' every body is the nominal one"),
        (["--morph-every", "0"], "morph_every must be an integer >= 1"),
        (["--morph-pop-size", "2"], "morph_pop_size must be an integer >= 4"),
        (["--morph-seed", "9"], "morph_seed must be an integer in [0, morph_pop_size 8]"),
        (["--morph-seed", "2", "--morph-optimizer", "cmaes"], "use morph_optimizer 'de'"),
        (["--morph-optimizer", "random"], "argument --morph-optimizer: invalid choice: 'random'"),
        (["--morph-attack", "mass"], "argument --morph-attack: invalid choice: 'mass'"),
        (["--morph", "uniform", "--env", "parallel", "--num-worlds", "32"], "needs env 'batched'"),
        (["--morph", "uniform", "--morph-mirror", "true"], "morph_mirror mirrors the archive of morph 'adversarial'"),
        (["--robot", "hopper", "--morph", "adversarial", "--morph-mirror", "true"], "has no right/left pairs"),
        (["--morph-init", "corners"], "argument --morph-init: invalid choice: 'corners'"),
        (["--morph-init", "vertices", "--morph-optimizer", "cmaes"], "use morph_optimizer 'de'"),
        (["--morph-top", "0"], "morph_top must be an integer >= 1"),
        (["--morph-top", "3"], "morph_top 3: de and cmaes add their best body only (1)"),
        (["--morph-optimizer", "vertices", "--morph-top", "129"], "morph_top must be at most the box's 2^7 = 128"),
        (["--morph-optimizer", "vertices", "--morph-seed", "2"], "use morph_optimizer 'de', not 'vertices'"),
    ],
)
def test_bad_morph_settings_are_rejected(argv, message, capsys, tmp_path):
    assert train_cli.main([*argv, "--out", str(tmp_path / "x")]) == 2
    assert message in capsys.readouterr().err
    assert not os.path.exists(tmp_path / "x")


# ---------------------------------------------------------------- recipes/robustness.py
TINY_PROTOCOL = ["--pop-size", "4", "--generations", "1", "--episodes", "2", "--repeats", "2"]
TINY_PROTOCOL += ["--clean-episodes", "3", "--body-episodes", "3", "--max-episode-steps", "40"]
TINY_PROTOCOL += ["--certify-bodies", "5", "--certify-episodes", "1", "--transfer-episodes", "2", "--no-pictures"]


@pytest.mark.slow  # 17 s of real attacks; the card's rules are checked fast with stubs below
def test_robustness_compares_policies_and_reuses_finished_attacks(tmp_path, capsys):
    from torchrl_abs.cli import robustness

    out = tmp_path / "cmp"
    argv = ["--policy", "vanilla=walker2d", "--policy", "v1=walker2d-v1", "--out", str(out), "--eps", "0.05", "0.1"]
    assert robustness.main([*argv, *TINY_PROTOCOL]) == 0
    summary = json.loads((out / "protocol.json").read_text())
    assert [(r["policy"], r["eps"]) for r in summary["rows"]] == [
        ("vanilla", 0.05),
        ("v1", 0.05),
        ("vanilla", 0.1),
        ("v1", 0.1),
    ]
    for r in summary["rows"]:  # each number is the one of its own attack or evaluation file
        result = json.loads((out / r["policy"] / f"length-eps{r['eps']:g}" / "result.json").read_text())
        assert r["attacked"] == result["attacked_reward"]["mean"] and r["random"] == result["random_reward"]["mean"]
        clean = json.loads((out / r["policy"] / "clean.json").read_text())
        assert r["clean"] == clean["return_mean"] and clean["episodes"] == 3
        on_ref = json.loads((out / r["policy"] / f"reference-body-length-eps{r['eps']:g}.json").read_text())
        reference = json.loads((out / "vanilla" / f"length-eps{r['eps']:g}" / "result.json").read_text())
        assert on_ref["body"]["delta"] == reference["delta_best"] and r["reference"] == on_ref["return_mean"]
        vertex = json.loads((out / r["policy"] / f"vertices-length-eps{r['eps']:g}.json").read_text())
        signs = np.array(vertex["signs"])
        assert vertex["vertices"] == 128 == len(vertex["vertex_returns"]) and set(signs.tolist()) <= {-1, 1}
        # the 8 worst of the enumeration run again, and the worst of those is chosen
        recheck = vertex["recheck"]
        assert sorted(e["selection_return"] for e in recheck) == sorted(vertex["vertex_returns"])[:8]
        chosen = min(recheck, key=lambda e: e["recheck_return"])
        assert chosen["signs"] == vertex["signs"] and chosen["selection_return"] == vertex["selection_return"]
        np.testing.assert_allclose(vertex["delta"], r["eps"] * signs)
        assert r["vertex"] == vertex["return_mean"] and r["vertex_falls"] == vertex["fall_rate"]
        # every body measured counts (vanilla's reference body is its own, on other episodes)
        bodies = {"own": r["attacked"], "reference": r["reference"], "vertex": r["vertex"]}
        assert r["worst"] == min(bodies.values()) and bodies[r["worst_body"]] == r["worst"]
        assert r["worst_share_of_clean"] == r["worst"] / r["clean"]
        # the card: the certificate over the box, the strongest body in plain Gymnasium, its table
        tag = f"length-eps{r['eps']:g}"
        cert = json.loads((out / r["policy"] / f"certificate-{tag}.json").read_text())
        assert cert["bodies"] == 5 == len(cert["returns"]) and cert["episodes"] == 1
        assert cert["clean_return"] == r["clean"] and r["certificate_keep_lower"] == cert["keep_share_lower"]
        transfer = json.loads((out / r["policy"] / f"transfer-{tag}.json").read_text())
        assert transfer["gym_id"] == "Walker2d-v5" and transfer["key"]["delta"] == r["worst_delta"]
        card = json.loads((out / r["policy"] / f"card-{tag}.json").read_text())
        assert card["strongest"]["return_mean"] == r["worst"] and card["strongest"]["delta"] == r["worst_delta"]
        assert card["certificate"]["returns"] == cert["returns"] and card["picture"] is None
        page = (out / r["policy"] / f"card-{tag}.md").read_text()
        assert "## Certificate over the box" in page and "right thigh" in page and "Walker2d-v5" in page
        assert (out / r["policy"] / f"card-{tag}.png").stat().st_size > 1000
    assert summary["cards"] == [f"{r['policy']}/card-length-eps{r['eps']:g}.md" for r in summary["rows"]]
    # the worst vertex's held-out return is the one of evaluate.py on that body and those seeds
    from torchrl_abs.evaluation import Evaluator, evaluate_policy
    from torchrl_abs.policies import load_policy

    row = summary["rows"][-1]
    vertex = json.loads((out / "v1" / "vertices-length-eps0.1.json").read_text())
    ev = Evaluator("walker2d", load_policy("walker2d-v1"), attack="length", eps=0.1, max_episode_steps=40)
    again = evaluate_policy(ev, 3, seed=20_000, delta=vertex["delta"])
    ev.close()
    assert again["return_mean"] == pytest.approx(row["vertex"], rel=1e-9)
    for name in ("table.md", "protocol.png"):
        assert (out / name).is_file()
    assert "| v1 | 0.1 |" in capsys.readouterr().out
    # a second run reuses every finished attack; another budget in the same folder is refused
    stamp = (out / "v1" / "length-eps0.1" / "result.json").stat().st_mtime_ns
    assert robustness.main([*argv, *TINY_PROTOCOL]) == 0
    assert (out / "v1" / "length-eps0.1" / "result.json").stat().st_mtime_ns == stamp
    assert robustness.main([*argv, *TINY_PROTOCOL, "--pop-size", "6"]) == 2
    assert "holds another attack than requested" in capsys.readouterr().err
    # a run of fewer policies or eps keeps the earlier rows of the same settings in the table
    assert robustness.main(["--policy", "vanilla=walker2d", "--out", str(out), "--eps", "0.1", *TINY_PROTOCOL]) == 0
    merged = json.loads((out / "protocol.json").read_text())
    assert [(r["policy"], r["eps"]) for r in merged["rows"]] == [(r["policy"], r["eps"]) for r in summary["rows"]]
    assert merged["kept_rows"] == [["vanilla", 0.05], ["v1", 0.05], ["v1", 0.1]]
    assert (
        merged["rows"] == summary["rows"] and "keeps the earlier rows of vanilla at eps 0.05" in capsys.readouterr().out
    )
    # a moved (or cloned) results folder is reused as it is: evaluations match by body, not path
    import shutil

    moved = tmp_path / "moved"
    shutil.copytree(out, moved)
    files = sorted(moved.glob("*/*.json"))
    before = {f: f.read_bytes() for f in files}
    moved_argv = [*argv[: argv.index("--out")], "--out", str(moved), *argv[argv.index("--out") + 2 :]]
    assert robustness.main([*moved_argv, *TINY_PROTOCOL]) == 0
    cards = {f for f in files if f.name.startswith("card-")}  # the cards are written again, the same
    assert len(files) == 22 and all(f.read_bytes() == before[f] for f in files if f not in cards)
    # --vertex-episodes 0: no vertex check, the table says so; rows of other settings are not kept
    assert (
        robustness.main(
            [*moved_argv[:2], "--out", str(moved), "--eps", "0.1", *TINY_PROTOCOL, "--vertex-episodes", "0"]
        )
        == 0
    )
    rows = json.loads((moved / "protocol.json").read_text())["rows"]
    assert [(r["policy"], r["eps"], r["vertex"]) for r in rows] == [("vanilla", 0.1, None)]
    assert "| n/a |" in (moved / "table.md").read_text()


def _stub_protocol(monkeypatch, reference_body: dict[str, float]):
    """recipes/robustness.py with every attack and evaluation replaced by fixed numbers: each
    policy's attack returns 436.4 on its body, the clean body 500, the reference's body
    ``reference_body[name]`` (the numbers of the finding: the reference policy's own body at 392.6
    on its --body-episodes)."""
    from torchrl_abs import study
    from torchrl_abs.cli import robustness
    from torchrl_abs.robustness import protocol

    def attack(cfg, folder, progress=False):
        name = os.path.basename(os.path.dirname(folder))
        os.makedirs(folder)  # the attack's run folder, inside the policy's
        reward = {"mean": 436.4, "ci95": [430.0, 440.0], "fall_rate": 0.1}
        return {
            "attacked_reward": reward,
            "random_reward": {"mean": 480.0, "ci95": [470.0, 490.0], "fall_rate": 0.0},
            "delta_best": [0.05 if name == "vanilla" else -0.05] * 7,
            "budget": {"strategy": "corners", "episodes": 40},
        }

    def evaluate(m, measure, name, policy, eps, file, episodes, body=None):
        assert (measure, file) in (("clean", "clean.json"), ("reference", f"reference-body-length-eps{eps:g}.json"))
        mean = 500.0 if body is None else reference_body[name]
        return {"return_mean": mean, "return_ci95": [mean - 5, mean + 5], "fall_rate": 0.2, "episodes": episodes}

    monkeypatch.setattr(study, "run_or_reuse", attack)  # where the study's members run
    monkeypatch.setattr(protocol, "evaluation", evaluate)
    return robustness


NO_CHECKS = ["--vertex-episodes", "0", "--certify-bodies", "0", "--transfer-episodes", "0", "--no-pictures"]


def test_the_cards_worst_is_the_lowest_of_every_body_it_measured(tmp_path, monkeypatch):
    """The reference policy's reference body is its own attack's body on --body-episodes more
    episodes: when that is lower (392.6 against the attack's 436.4), it is the worst."""
    robustness = _stub_protocol(monkeypatch, {"vanilla": 392.6, "v1": 450.0})
    out = tmp_path / "cards"
    argv = ["--policy", "vanilla=walker2d", "--policy", "v1=walker2d-v1", "--out", str(out), "--eps", "0.05"]
    assert robustness.main([*argv, *TINY_PROTOCOL, *NO_CHECKS]) == 0
    rows = {r["policy"]: r for r in json.loads((out / "protocol.json").read_text())["rows"]}
    vanilla, v1 = rows["vanilla"], rows["v1"]
    assert (vanilla["reference"], vanilla["worst"], vanilla["worst_body"]) == (392.6, 392.6, "reference")
    assert vanilla["worst_share_of_clean"] == 392.6 / 500 and vanilla["worst_delta"] == [0.05] * 7
    assert (v1["worst"], v1["worst_body"], v1["worst_delta"]) == (436.4, "own", [-0.05] * 7)  # its own is lower
    card = json.loads((out / "vanilla" / "card-length-eps0.05.json").read_text())
    assert card["strongest"]["return_mean"] == 392.6 and card["strongest"]["delta"] == [0.05] * 7
    assert card["strongest"]["source"] == "the fresh attack's body, on other episodes"
    assert card["reference"] == {
        "return_mean": 392.6,
        "fall_rate": 0.2,
        "episodes": 3,
        "policy": "vanilla",
        "own": True,
    }
    page = (out / "vanilla" / "card-length-eps0.05.md").read_text()
    assert "| the fresh attack's body again (3 episodes) | 392.6 | 78.5% |" in page
    assert "| **strongest body** (the fresh attack's body, on other episodes) | **392.6** | **78.5%** |" in page
    page = (out / "v1" / "card-length-eps0.05.md").read_text()
    assert "| the reference's adversarial body (vanilla's, 3 episodes) | 450 | 90.0% |" in page
    assert "| **strongest body** (the fresh attack's body) | **436.4** | **87.3%** |" in page
    assert "the lowest of the fresh attack's body and vanilla's adversarial body; no vertex check ran." in page


def test_the_card_says_only_what_ran(tmp_path, monkeypatch):
    """--vertex-episodes 0 --certify-bodies 0: no vertex check and no certificate on the page."""
    robustness = _stub_protocol(monkeypatch, {"vanilla": 470.0})
    out = tmp_path / "card"
    argv = ["--policy", "vanilla=walker2d", "--out", str(out), "--eps", "0.05", *TINY_PROTOCOL, *NO_CHECKS]
    assert robustness.main(argv) == 0
    card = json.loads((out / "vanilla" / "card-length-eps0.05.json").read_text())
    assert card["vertex"] is None and card["certificate"] is None and card["transfer"] is None
    page = (out / "vanilla" / "card-length-eps0.05.md").read_text()
    assert "vertex check ran" in page and "the vertex check" not in page and "worst vertex" not in page
    assert "ertificate" not in page and "Gymnasium" not in page
    said = "the lowest of the fresh attack's body, in the attack's evaluation and on 3 more episodes"
    assert f"{said}; no vertex check ran." in page
    # with the vertex check, the page names it
    from torchrl_abs.card import card_markdown

    card["vertex"] = {"return_mean": 300.0, "return_ci95": [290, 310], "fall_rate": 1.0, "vertices": 128, "signs": []}
    assert "| worst vertex of 128 | 300 | 60.0% | 100.0% |" in card_markdown(card)
    assert "on 3 more episodes and the worst of the box's 128 vertices." in card_markdown(card)


@pytest.mark.slow  # minutes of the fast tier (#48): CI runs it in the slow tier
def test_a_card_of_physical_families_and_latency(tmp_path):
    """The card on an attack of masses with their own bound and the action delay: every measure
    runs (the Gymnasium check with the delay), the strongest body's table names the families."""
    from torchrl_abs.cli import robustness

    out = tmp_path / "phys"
    argv = ["--policy", "vanilla=walker2d", "--out", str(out), "--attack", "mass=0.2,latency=2", "--eps", "0.05"]
    assert robustness.main([*argv, *TINY_PROTOCOL]) == 0
    tag = "mass=0.2,latency=2-eps0.05"
    card = json.loads((out / "vanilla" / f"card-{tag}.json").read_text())
    vertex = json.loads((out / "vanilla" / f"vertices-{tag}.json").read_text())
    assert vertex["vertices"] == 2**8  # 7 masses and the delay
    strongest = card["strongest"]
    assert set(strongest["delta_percent"]) == {n + " mass" for n in ("torso", "right thigh", "right leg",
        "right foot", "left thigh", "left leg", "left foot")}  # fmt: skip
    box = np.asarray(strongest["delta"])
    np.testing.assert_allclose(list(strongest["delta_percent"].values()), 100 * box[:7] * 0.2 / 0.05, atol=1e-3)
    assert (
        "| latency | action latency | 0 steps |" in strongest["table"] and "| mass | torso mass |" in strongest["table"]
    )
    assert card["picture"] is None and "body shapes" in card["picture_note"]
    transfer = json.loads((out / "vanilla" / f"transfer-{tag}.json").read_text())
    assert transfer["gym_id"] == "Walker2d-v5" and transfer["episodes"] == 2


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--policy", "walker2d"], "NAME=POLICY"),
        (["--policy", "a=walker2d", "--policy", "a=walker2d-v1"], "given twice"),
        (["--policy", "a=walker2d", "--policy", "b=ant"], "one robot"),
        (["--policy", "a=walker2d", "--eps", "1.5"], "eps"),
        (["--policy", "a=walker2d", "--clean-episodes", "0"], "clean-episodes must be >= 1"),
        (["--policy", "a=walker2d", "--vertex-episodes", "-1"], "vertex-episodes must be >= 0"),
        (["--policy", "a=walker2d", "--vertex-top", "0"], "vertex-top must be >= 1"),
        (["--policy", "a=walker2d", "--pop-size", "2"], "pop-size must be an integer in [4,"),
        (["--policy", "a=walker2d", "--certify-bodies", "-1"], "certify-bodies must be >= 0"),
        (["--policy", "a=walker2d", "--certify-episodes", "0"], "certify-episodes must be >= 1"),
        (["--policy", "a=walker2d", "--certify-threshold", "1.5"], "certify-threshold must be in (0, 1]"),
        (["--policy", "a=walker2d", "--strategy", "x"], "argument --strategy: invalid choice"),
    ],
)
def test_robustness_rejects_bad_settings_before_writing(argv, message, tmp_path, capsys):
    from torchrl_abs.cli import robustness

    assert robustness.main([*argv, "--out", str(tmp_path / "x")]) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_robustness_refuses_a_folder_that_is_not_its_own(tmp_path, capsys):
    from torchrl_abs.cli import robustness

    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "notes.txt").write_text("mine")
    assert robustness.main(["--policy", "a=walker2d", "--out", str(tmp_path / "other"), *TINY_PROTOCOL]) == 2
    assert "is not a run folder" in capsys.readouterr().err
    assert os.listdir(tmp_path / "other") == ["notes.txt"]


# ---------------------------------------------------------------- --observe-body
def test_env_appends_the_scaled_body_to_the_observation():
    plain = MultiBodyEnv("walker2d", num_worlds=2, attack="length", eps=0.1, seed=0)
    seen = MultiBodyEnv("walker2d", num_worlds=2, attack="length", eps=0.1, seed=0, body_obs_scale=0.05)
    assert seen.obs_dim == plain.obs_dim + 7 and seen.observation_spec["observation"].shape[-1] == 24
    delta = torch.tensor([[0.05] * 7, [-0.1, 0.0, 0.02, 0.0, 0.0, 0.0, 0.1]], dtype=torch.float64)
    a, b = plain.reset(plain.reset_with_delta(delta)), seen.reset(seen.reset_with_delta(delta))
    torch.testing.assert_close(b["observation"][:, :17], a["observation"])
    torch.testing.assert_close(b["observation"][:, 17:], (delta / 0.05).float())  # the scale, not the env's eps
    action = torch.zeros(2, 6)
    a, b = plain.step(a.set("action", action)), seen.step(b.set("action", action))
    torch.testing.assert_close(b["next", "observation"][:, :17], a["next", "observation"])
    torch.testing.assert_close(b["next", "observation"][:, 17:], (delta / 0.05).float())


def test_observe_body_training_and_the_checks_that_follow(tmp_path, capsys):
    from torchrl_abs.cli import attack, evaluate
    from torchrl_abs.evaluation import Evaluator

    out = str(tmp_path / "run")
    argv = [*TINY, "--total-frames", "1024", "--morph", "uniform", "--observe-body", "true", "--out", out]
    assert train_cli.main(argv) == 0
    path = os.path.join(out, "policy.pt")
    policy = load_policy(path)
    assert policy.policy_spec.body_observation == ("length", 0.05) and policy.policy_spec.obs_dim == 24
    # the body is an input: the same task observation with another body gives another action
    obs = torch.zeros(2, 24)
    obs[1, 17:] = 1.0
    det = load_policy(path, deterministic=True)
    actions = det(TensorDict({"observation": obs}, [2]))["action"]
    assert not torch.allclose(actions[0], actions[1])
    # evaluated and attacked in its own body-shape space, recorded in the summary
    js = tmp_path / "e.json"
    assert evaluate.main(["--policy", path, "--episodes", "2", "--max-episode-steps", "20", "--json", str(js)]) == 0
    assert json.loads(js.read_text())["policy_info"]["observes_body"] == ["length", 0.05]
    with pytest.raises(ValueError, match="observes its body's length deltas"):
        Evaluator("walker2d", policy, attack="thickness", num_worlds=2)
    capsys.readouterr()
    bad = tmp_path / "attack"
    assert attack.main(["--policy", path, "--attack", "thickness", "--no-render", "--out", str(bad)]) == 2
    assert "observes its body's length deltas" in capsys.readouterr().err and not bad.exists()
    assert attack.main(["--policy", path, "--env", "serial", "--worlds", "2", "--no-render", "--out", str(bad)]) == 2
    assert "observes its own body" in capsys.readouterr().err and not bad.exists()
    assert evaluate.main(["--policy", path, "--episodes", "2", "--env", "serial"]) == 2
    assert "observes its own body" in capsys.readouterr().err


def test_a_blind_run_fine_tunes_into_one_that_observes_its_body(tmp_path, capsys):
    """--init-from a run without --observe-body: the body inputs are added with no effect, so the
    widened policy acts as the source did, on any body, until training moves them."""
    src, out = str(tmp_path / "src"), str(tmp_path / "fine")
    assert train_cli.main([*TINY, "--total-frames", "512", "--out", src]) == 0
    argv = [*TINY, "--total-frames", "512", "--morph", "uniform", "--observe-body", "true", "--lr", "1e-12"]
    assert train_cli.main([*argv, "--init-from", src, "--out", out]) == 0
    a = torch.load(os.path.join(src, "checkpoint.pt"), weights_only=True)["actor"]
    b = torch.load(os.path.join(out, "checkpoint.pt"), weights_only=True)["actor"]
    first = next(k for k in a if k.endswith("net.0.weight"))
    assert a[first].shape == (64, 17) and b[first].shape == (64, 24)
    torch.testing.assert_close(b[first][:, :17], a[first], atol=1e-6, rtol=0)
    assert b[first][:, 17:].abs().max() < 1e-6  # the body columns start at zero
    blind = load_policy(os.path.join(src, "policy.pt"), deterministic=True)
    seeing = load_policy(os.path.join(out, "policy.pt"), deterministic=True)
    assert seeing.policy_spec.body_observation == ("length", 0.05)
    obs = torch.randn(5, 17)
    body = torch.rand(5, 7) * 2 - 1  # delta / eps of five bodies

    def act(policy, *parts):
        return policy(TensorDict({"observation": torch.cat(parts, -1)}, [5]))["action"]

    # the body has no effect yet; with the source's statistics (the run's went on updating), the
    # widened policy is the source
    torch.testing.assert_close(act(seeing, obs, body), act(seeing, obs, -body), atol=1e-5, rtol=0)
    seeing.load_state_dict(training.widen_inputs(blind.state_dict(), seeing.state_dict(), 7, "actor"))
    torch.testing.assert_close(act(seeing, obs, body), act(blind, obs), atol=1e-6, rtol=0)
    with pytest.raises(ValueError, match="only 3 body inputs more"):
        training.widen_inputs(blind.state_dict(), seeing.state_dict(), 3, "actor")
    # the reverse (a body-observing run into a blind one) is refused before anything is written
    bad = str(tmp_path / "blind")
    assert train_cli.main([*TINY, "--morph", "uniform", "--init-from", out, "--out", bad]) == 2
    assert "was trained with observe_body True; this run has False" in capsys.readouterr().err
    assert not os.path.exists(bad)


def test_observe_body_needs_randomised_bodies(tmp_path, capsys):
    assert train_cli.main(["--observe-body", "true", "--out", str(tmp_path / "x")]) == 2
    assert "observe_body: with morph 'none'" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("value", "message"),
    [
        (["mass", 0.05], "body_observation must be"),
        (["length", 2.0], "body_observation must be"),
        ("x", "[attack, eps]"),
    ],
)
def test_policy_files_with_a_bad_body_observation_are_refused(tmp_path, value, message):
    from torchrl_abs.policies import PolicySpec, make_actor, save_policy

    spec = PolicySpec(24, 6, (-1.0,) * 6, (1.0,) * 6, body_observation=("length", 0.05))
    path = save_policy(tmp_path / "p.pt", make_actor(spec), spec, robot="walker2d")
    assert load_policy(path).policy_spec.body_observation == ("length", 0.05)
    payload = torch.load(path, weights_only=True)
    payload["spec"]["body_observation"] = value
    torch.save(payload, path)
    with pytest.raises(ValueError, match=message.replace("[", r"\[")):
        load_policy(path)
    payload["spec"]["body_observation"] = None  # 24 entries are then not Walker2d's 17
    torch.save(payload, path)
    with pytest.raises(ValueError, match="whose observation has 17"):
        load_policy(path)


def test_adversarial_training_attacks_a_body_observing_policy(tmp_path):
    """The in-training attack shows the policy its bodies, as the training env does."""
    out = str(tmp_path / "run")
    argv = [*TINY, *ADVERSARIAL, "--observe-body", "true", "--total-frames", "1024", "--out", out]
    assert train_cli.main(argv) == 0
    ckpt = torch.load(os.path.join(out, "checkpoint.pt"), weights_only=True)
    assert [e["iteration"] for e in ckpt["morph"]["archive"]["entries"]] == [1, 2]
    assert load_policy(os.path.join(out, "policy.pt")).policy_spec.body_observation == ("length", 0.05)


def test_shipped_robust_policies_are_the_measured_runs():
    """walker2d-robust, -blind and -v1 are the files of the training runs the results page measured
    (observer-1, adversarial-4, adversarial-0), and the attack measured on the first robust policy
    names it as walker2d-robust-v1 with that file's digest."""
    from torchrl_abs.policies import policy_digest, shipped_policies

    shipped = shipped_policies()
    if "walker2d-robust" not in shipped:
        pytest.skip("no shipped robust policies")
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    runs = {
        "walker2d-robust": "ppo-walker2d-observer-1",
        "walker2d-robust-blind": "ppo-walker2d-adversarial-4",
        "walker2d-robust-v1": "ppo-walker2d-adversarial-0",
        "walker2d-adaptive": "adapt-walker2d-0",
    }
    if not os.path.isdir(os.path.join(root, "training", runs["walker2d-robust"])):
        pytest.skip("training/ is not part of this checkout")
    for name, run in runs.items():  # the run folder names its shipped file (not kept twice) and its digest
        with open(os.path.join(root, "training", run, "shipped.json")) as f:
            recorded = json.load(f)
        assert recorded["policy"] == name and recorded["sha256"] == policy_digest(shipped[name]), name
        assert not os.path.exists(os.path.join(root, "training", run, "policy.pt")), run
    assert load_policy("walker2d-robust").policy_spec.body_observation == ("length", 0.05)
    assert load_policy("walker2d-robust-blind").policy_spec.body_observation is None
    assert load_policy("walker2d-robust-v1").policy_spec.body_observation is None
    adaptive = load_policy("walker2d-adaptive")  # blind; its network is walker2d-robust's, frozen
    assert adaptive.policy_spec.body_observation is None and adaptive.results["teacher"] == "walker2d-robust"
    teacher = load_policy("walker2d-robust")
    assert all(torch.equal(v, adaptive.teacher.state_dict()[k]) for k, v in teacher.state_dict().items())
    attack = os.path.join(root, "results", "robust-walker2d", "adversarial", "length-eps0.05-from-vanilla")
    if os.path.isdir(attack):
        for name in ("config.json", "result.json"):
            recorded = json.load(open(os.path.join(attack, name)))
            assert recorded["policy"] == "walker2d-robust-v1"
            assert recorded["policy_sha256"] == policy_digest(shipped["walker2d-robust-v1"])
