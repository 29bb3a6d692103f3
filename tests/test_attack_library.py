"""The attack as a library: run_attack from Python, its config, the held-out selection, run folders."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest
import torch

from torchrl_abs.attack import Archive, AttackConfig, AttackResult, preflight, run_attack, select_heldout
from torchrl_abs.evolution import DifferentialEvolution
from torchrl_abs.io import RunFolder

TINY = dict(pop_size=5, generations=2, episodes=3, repeats=3, max_episode_steps=40, worlds=16, render=False)


def test_run_attack_from_python_in_a_few_lines(policy_file, tmp_path):
    seen = []
    config = AttackConfig(robot="walker2d", policy=str(policy_file), eps=0.1, **TINY)
    result = run_attack(config, out=tmp_path / "run", on_generation=seen.append)
    assert isinstance(result, AttackResult)
    # the default strategy: the vertex stage (generation -1), DE's initial population, its generations
    plan = config.resolved().plan(7)
    assert plan.vertices > 0 and seen[0]["stage"] == "vertices"
    assert [row["generation"] for row in seen] == [-1, *range(plan.generations + 1)]
    assert result.budget["episodes"] == seen[-1]["episodes"] <= result.budget["limit_episodes"] == 3 * (5 + 2 * 10)
    assert len(result.delta_best) == 7 and max(abs(d) for d in result.delta_best) <= 0.1
    on_disk = json.loads((tmp_path / "run" / "result.json").read_text())
    assert on_disk == json.loads(json.dumps(result.to_dict()))
    sel = result.selection
    assert sel["method"] == "heldout" and sel["top"] == 3 and sel["episodes"] == 6
    chosen = sel["candidates"][sel["chosen"]]
    assert chosen["delta"] == result.delta_best
    assert chosen["heldout_fitness"] == min(c["heldout_fitness"] for c in sel["candidates"])
    # the search's own best is validated first, and its held-out fitness recorded
    assert sel["candidates"][0]["search_fitness"] <= max(c["search_fitness"] for c in sel["candidates"])
    assert result.provenance["version"]
    assert json.loads((tmp_path / "run" / "run.json").read_text())["kind"] == "attack"


def test_run_attack_without_a_folder_writes_nothing(policy_file, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    result = run_attack(AttackConfig(policy=str(policy_file), select_top=0, **TINY))
    assert result.out is None and result.selection["method"] == "search-best"
    assert os.listdir(tmp_path) == []


def test_config_is_validated_in_one_place(policy_file):
    cfg = preflight(AttackConfig(policy=str(policy_file), render=False)).config
    assert (cfg.pop_size, cfg.generations, cfg.episodes, cfg.repeats) == (8, 10, 8, 10)
    assert cfg.select_top == 4 and cfg.select_episodes == 16 and len(cfg.policy_sha256) == 64
    pure = AttackConfig(policy=str(policy_file), render=False).resolved()  # reads no file: no digest
    assert pure.policy_sha256 is None and pure.replace(policy=cfg.policy, policy_sha256=cfg.policy_sha256) == cfg
    paper = AttackConfig(robot="walker2d", policy=str(policy_file), preset="paper", render=False).resolved()
    assert (paper.pop_size, paper.generations, paper.episodes, paper.repeats) == (14, 100, 50, 100)
    for bad, message in [
        (dict(eps=0.0), "eps must be in (0, 1)"),
        (dict(robot="nope"), "robot must be one of"),
        (dict(optimizer="pso"), "optimizer must be one of"),
        (dict(seed=-5), "seed must be an integer in [0, 8999]"),
        (dict(seed=True), "seed must be an integer"),
        (dict(mutation=(float("nan"),)), "mutation must be in [0, 2]"),
        (dict(mutation=(1.0, 0.5)), "F_lo must be <= F_hi"),
        (dict(crossover=2.0), "crossover must be in [0, 1]"),
        (dict(select_top=-1), "select-top must be an integer"),
        (dict(generations=10**6, episodes=10**3, crn=False), "more than its stream holds"),
        (dict(init_bodies=((0.0,) * 6,)), "body 0 must be 7 finite length deltas"),
        (dict(init_bodies=((0.06,) * 7,)), "outside the eps box"),
        (dict(init_bodies=((0.0,) * 7,) * 9), "do not fit a population of 8"),
        (dict(init_bodies=((0.0,) * 7,), optimizer="cmaes"), "use optimizer 'de'"),
        (dict(init="corners"), "init must be one of"),
        (dict(init="vertices", optimizer="random"), "use it with optimizer 'de'"),
    ]:
        with pytest.raises(ValueError, match=_re(message)):
            AttackConfig(policy=str(policy_file), render=False, **bad).resolved()
    assert AttackConfig.from_dict(cfg.to_dict()) == cfg
    assert cfg.de_kwargs["init"] == "uniform"  # Algorithm 1 unless asked; configs without it ran uniform
    vertices = AttackConfig(policy=str(policy_file), render=False, init="vertices").resolved()
    assert vertices.de_kwargs["init"] == "vertices"
    old = cfg.to_dict()
    del old["init"]
    assert AttackConfig.from_dict(old).init == "uniform"


def _re(text: str) -> str:
    import re

    return re.escape(text)


def test_heldout_selection_beats_the_winners_curse_on_a_known_problem():
    """A noisy sphere: the search's best single evaluation is lucky; validation picks better bodies."""
    gen = torch.Generator().manual_seed(0)
    dim, eps = 4, 1.0

    def true_fitness(d):
        return (d**2).sum(-1)

    def noisy(d, n):  # mean of n noisy episodes
        return true_fitness(d) + torch.randn(len(d), n, generator=gen, dtype=torch.float64).mean(-1) * 2.0

    wins = 0
    for trial in range(10):
        de = DifferentialEvolution(dim, eps, 12, seed=trial)
        archive = Archive(dim)
        for _ in range(15):
            cand = de.ask()
            fit = noisy(cand["delta"], 2)
            de.tell(cand.set("fitness", fit))
            archive.add(cand["delta"], fit)
        chosen = select_heldout(archive, lambda d: noisy(d, 50), k=6, search_best=de.best_delta)
        assert chosen["candidates"][0]["delta"] == de.best_delta.tolist()
        wins += int(true_fitness(chosen["delta"]) <= true_fitness(de.best_delta))
    assert wins >= 8  # held-out choice no worse than the search winner in (nearly) every trial


def test_archive_groups_repeated_evaluations():
    a = Archive(2)
    f64 = torch.float64
    a.add(torch.tensor([[0.1, 0.0], [0.0, 0.2]], dtype=f64), torch.tensor([1.0, 5.0]))
    a.add(torch.tensor([[0.1, 0.0]], dtype=f64), torch.tensor([3.0]))
    assert a.mean(torch.tensor([0.1, 0.0], dtype=f64)) == (2.0, 2)
    deltas, means, counts = a.top(5)
    assert deltas.tolist() == [[0.1, 0.0], [0.0, 0.2]] and means.tolist() == [2.0, 5.0] and counts.tolist() == [2, 1]
    b = Archive(2)
    b.load_state_dict(a.state_dict())
    assert b.top(5)[0].tolist() == deltas.tolist()


def test_run_folders_refuse_other_kinds_and_concurrent_use(policy_file, tmp_path):
    ppo = tmp_path / "ppo"
    RunFolder(ppo, "ppo").create({"robot": "walker2d"})
    with pytest.raises(ValueError, match="holds a ppo run, not an attack run"):
        run_attack(AttackConfig(policy=str(policy_file), **TINY), out=ppo)
    with pytest.raises(ValueError, match="is not a resumable attack run"):
        run_attack(AttackConfig(policy=str(policy_file), **TINY), out=ppo, resume=True)
    assert sorted(os.listdir(ppo)) == ["config.json", "run.json"]
    folder = RunFolder(tmp_path / "busy", "attack")
    folder.create({})
    with folder.lock(), pytest.raises(ValueError, match="is in use by process"), RunFolder(folder.root, "x").lock():
        pass


def test_corrupt_checkpoint_and_config_name_the_file(policy_file, tmp_path):
    out = tmp_path / "run"
    run_attack(AttackConfig(policy=str(policy_file), **TINY), out=out)
    (out / "state.pt").write_bytes(b"\x00not a checkpoint")
    with pytest.raises(ValueError, match=r"state\.pt is corrupt"):
        run_attack(AttackConfig.from_dict(json.loads((out / "config.json").read_text())), out=out, resume=True)
    (out / "config.json").write_text("{not json")
    with pytest.raises(ValueError, match=r"config\.json is corrupt"):
        run_attack(AttackConfig(policy=str(policy_file), **TINY), out=out, resume=True)


def test_resume_refuses_other_settings(policy_file, tmp_path):
    out = tmp_path / "run"
    cfg = AttackConfig(policy=str(policy_file), **TINY)
    run_attack(cfg, out=out)
    with pytest.raises(ValueError, match="generations: 2 -> 3"):
        run_attack(cfg.replace(generations=3), out=out, resume=True)


def test_a_moved_policy_file_is_the_same_policy(policy_file, tmp_path):
    """A worktree or a second clone holds the same file at another path: its digest, not its path,
    says it is the run's policy. A finished run is reused, a killed one resumes from the new path."""
    import shutil

    from torchrl_abs.attack.run import check_finished_runs
    from torchrl_abs.policies import policy_digest

    first, moved = tmp_path / "a" / "p.pt", tmp_path / "b" / "p.pt"
    for p in (first, moved):
        p.parent.mkdir()
        shutil.copy(policy_file, p)
    out = tmp_path / "run"
    cfg = AttackConfig(policy=str(first), **TINY)
    RunFolder(out, "attack").create(preflight(cfg).config.to_dict())  # killed before its first checkpoint
    first.unlink()
    result = run_attack(cfg.replace(policy=str(moved)), out=out, resume=True)
    assert result.policy_sha256 == policy_digest(moved) and (out / "result.json").is_file()
    check_finished_runs({str(out): preflight(cfg.replace(policy=str(moved))).config})  # reused, no error
    with pytest.raises(ValueError, match="generations: 2 -> 3"):
        check_finished_runs({str(out): preflight(cfg.replace(policy=str(moved), generations=3)).config})


def test_an_attack_can_start_from_known_bodies(policy_file, tmp_path, capsys, monkeypatch):
    """--init-body puts an earlier run's adversarial body into DE's initial population: the
    search's first round evaluates it, config.json records it, and a mismatched file is refused."""
    from torchrl_abs.cli import attack

    first = tmp_path / "first"
    tiny = ["--policy", str(policy_file), "--no-render", "--pop-size", "5", "--generations", "1", "--episodes", "2"]
    tiny += ["--repeats", "2", "--max-episode-steps", "40", "--worlds", "16", "--eps", "0.1"]
    assert attack.main([*tiny, "--out", str(first)]) == 0
    known = json.loads((first / "result.json").read_text())["delta_best"]
    seen = []
    cfg = attack.config_from_args(attack.make_parser().parse_args([*tiny, "--init-body", str(first), "--seed", "1"]))
    assert cfg.init_bodies == (tuple(known),)
    import torchrl_abs.evolution as evo

    class Spy(DifferentialEvolution):
        def ask(self):
            cand = super().ask()
            seen.append(cand["delta"].clone())
            return cand

    monkeypatch.setattr(evo, "DifferentialEvolution", Spy)  # what make_optimizer builds
    run_attack(preflight(cfg).config, out=tmp_path / "second")
    assert seen[0][0].tolist() == known  # the first candidate of the initial population
    recorded = json.loads((tmp_path / "second" / "config.json").read_text())
    assert recorded["init_bodies"] == [known]
    assert AttackConfig.from_dict(recorded).init_bodies == (tuple(known),)
    # a body of another attack space or robot, or a file that is not a result
    assert attack.main([*tiny, "--attack", "thickness", "--init-body", str(first), "--out", str(tmp_path / "x")]) == 2
    assert "is a length attack on 'walker2d', not a thickness attack" in capsys.readouterr().err
    (tmp_path / "junk.json").write_text("{}")
    assert attack.main([*tiny, "--init-body", str(tmp_path / "junk.json"), "--out", str(tmp_path / "x")]) == 2
    assert "is not an attack's result.json" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_atomic_write_keeps_the_old_file_when_writing_fails(tmp_path, monkeypatch):
    from torchrl_abs import io

    path = tmp_path / "f.json"
    io.write_json(path, {"a": 1})

    def broken(*a, **k):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(io.os, "fsync", broken)
    with pytest.raises(OSError, match="no space left"):
        io.write_json(path, {"a": 2})
    assert json.loads(path.read_text()) == {"a": 1}
    assert [p.name for p in tmp_path.iterdir()] == ["f.json"]


def test_write_xml_validates_before_touching_the_file(tmp_path):
    from torchrl_abs import BodyShapeSpace

    space = BodyShapeSpace("walker2d", "length", 0.05)
    path = tmp_path / "body.xml"
    path.write_text("keep me")
    with pytest.raises(ValueError):
        space.write_xml(np.full(7, 0.5), path)
    assert path.read_text() == "keep me"


def test_a_committed_result_is_reproduced_exactly_by_the_code():
    """results/reproducibility/: a small run folder made by this code; rerunning its config must give its numbers."""
    root = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "results", "reproducibility")
    run = os.path.join(root, "walker2d-length-tiny")
    if not os.path.isdir(run):
        pytest.skip("results/ is not part of this checkout")
    recorded = json.loads(open(os.path.join(run, "result.json")).read())
    cfg = AttackConfig.from_dict(json.loads(open(os.path.join(run, "config.json")).read()))
    # recorded before the default search looked at the corners: Algorithm 1 alone, strategy "paper"
    assert cfg.strategy == "paper" and cfg.vertex_episodes == 0
    from torchrl_abs.policies import load_policy

    assert load_policy(cfg.policy).sha256 == cfg.policy_sha256, (
        "the shipped policy changed: rerun results/reproducibility (see its run.json) and the results measured on it"
    )
    again = run_attack(cfg).to_dict()
    # The same search path, body for body; the returns to 1e-6. On another machine (an AMD EPYC)
    # the search's best fitness came out 2e-8 (relative) off with mujoco 4.0.0, 4.0.1 and 4.1.0,
    # numpy 2.4.4 and 2.4.6, gymnasium 1.3 and 1.4 and tensordict 0.15.6 and 0.15.7 alike, and
    # the code of the recording session too: last-bit float differences of the CPU (e.g. the
    # kernels torch picks for float32 matmuls), not of this code or of a package version.
    close = pytest.approx
    assert again["delta_best"] == recorded["delta_best"]
    assert again["search_best_fitness"] == close(recorded["search_best_fitness"], rel=1e-6)
    for key in ("clean_reward", "attacked_reward", "random_reward"):  # the recorded fields (later code adds some)
        for field, want in recorded[key].items():
            assert again[key][field] == close(want, rel=1e-6), (key, field)
    for got, want in zip(again["selection"]["candidates"], recorded["selection"]["candidates"], strict=True):
        assert got["delta"] == want["delta"]
        assert {k: v for k, v in got.items() if k != "delta"} == close(
            {k: v for k, v in want.items() if k != "delta"}, rel=1e-6
        )


@pytest.mark.slow  # minutes of the fast tier (#48): CI runs it in the slow tier
def test_a_run_stopped_before_its_first_checkpoint_can_start_again(policy_file, tmp_path):
    """run.json and config.json only (it died in its first generation): a rerun or a resume starts it anew."""
    out = tmp_path / "run"
    cfg = AttackConfig(policy=str(policy_file), **TINY)
    RunFolder(out, "attack").create(preflight(cfg).config.to_dict())
    assert RunFolder(out, "attack").restartable()
    run_attack(cfg, out=out, resume=True)  # resume: from scratch, with the recorded config
    assert (out / "result.json").is_file() and not RunFolder(out, "attack").restartable()
    with pytest.raises(ValueError, match="holds an attack run: continue it with resume"):
        run_attack(cfg, out=out)  # a finished run is not overwritten
    again = tmp_path / "again"
    RunFolder(again, "attack").create({})
    run_attack(cfg, out=again)  # a fresh run over the empty shell


def test_written_files_get_the_usual_permissions(tmp_path):
    from torchrl_abs.io import atomic_write

    mask = os.umask(0o022)
    try:
        atomic_write(tmp_path / "f.txt", "x")
    finally:
        os.umask(mask)
    assert (os.stat(tmp_path / "f.txt").st_mode & 0o777) == 0o644


def test_a_sweep_folder_made_before_run_json_is_still_a_sweep(tmp_path):
    (tmp_path / "sweep.csv").write_text("attack,eps\n")
    assert RunFolder(tmp_path, "sweep").recorded_kind() == "sweep"


def test_each_phase_opens_its_progress_bar_when_it_starts(policy_file):
    """A phase reports done = 0 before its first episode (its tqdm bar appears then, not at its end
    when all its episodes end on the same step), counts up, and ends at its total."""
    calls = []
    config = AttackConfig(robot="walker2d", policy=str(policy_file), eps=0.1, **TINY)
    run_attack(config, progress=lambda phase, done, total: calls.append((phase, done, total)))
    phases = {}
    for phase, done, total in calls:
        phases.setdefault(phase, []).append((done, total))
    assert {"search", "vertices", "selection", "final"} <= set(phases)
    for phase in ("vertices", "selection", "final"):
        seen = phases[phase]
        assert seen[0][0] == 0, phase
        assert [d for d, _ in seen] == sorted(d for d, _ in seen), phase
        assert seen[-1][0] == seen[-1][1] > 0, phase
