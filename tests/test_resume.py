"""The one resume of every run (torchrl_abs.checkpoint), the attack's result reader and its config's space."""

from __future__ import annotations

import json
import os
import pickle
import shutil
import signal

import pytest
import torch

from torchrl_abs.attack import AttackConfig, AttackResult
from torchrl_abs.checkpoint import ResumableRun, StopRequest
from torchrl_abs.io import expand_paths, note_asset_root, portable
from torchrl_abs.morphology import physics


def test_a_new_run_is_created_under_its_lock_and_resumed_from_its_checkpoint(tmp_path):
    out = tmp_path / "run"
    run = ResumableRun(out, "demo", "state.pt")
    with run.open(resume=False, config={"seed": 1}) as point:
        assert point is None and (out / ".lock").exists()
        assert json.loads((out / "config.json").read_text()) == {"seed": 1}
        with pytest.raises(ValueError, match="is in use by process"):  # a second worker on the folder
            with ResumableRun(out, "demo", "state.pt").open(resume=True):
                pass
    assert not (out / ".lock").exists()
    with run.open(resume=True) as point:  # stopped before its first checkpoint: it starts again
        assert point.config == {"seed": 1} and point.state is None and point.changes == []
        run.save({"step": 3, "changes": [{"iteration": 1, "setting": "x", "from": 1, "to": 2}]})
    with run.open(resume=True) as point:
        assert point.state["step"] == 3 and len(point.changes) == 1
        point.change("y", 0, 1, 3)
        assert point.changes[-1] == {"iteration": 3, "setting": "y", "from": 0, "to": 1}
        run.record_config({"seed": 2})
    assert json.loads((out / "config.json").read_text()) == {"seed": 2}
    with pytest.raises(ValueError, match="exists and is not empty"):
        with run.open(resume=False, config={}):
            pass


def test_a_resume_of_no_run_creates_nothing_and_another_kind_is_refused(tmp_path):
    missing = tmp_path / "missing"
    with pytest.raises(ValueError, match=r"not a resumable demo run \(no such folder\)"):
        with ResumableRun(missing, "demo").open(resume=True):
            pass
    assert not missing.exists()
    with ResumableRun(tmp_path / "other", "other").open(resume=False, config={}):
        pass
    with pytest.raises(ValueError, match="not a resumable demo run"):
        with ResumableRun(tmp_path / "other", "demo").open(resume=True):
            pass
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("mine")
    with pytest.raises(ValueError, match="is not a run folder"):
        with ResumableRun(mine, "demo").open(resume=False, config={}):
            pass
    assert sorted(os.listdir(mine)) == ["notes.txt"]


def test_a_run_without_a_folder_writes_nothing_and_cannot_resume(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    run = ResumableRun(None, "demo")
    with run.open(resume=False, config={"a": 1}) as point:
        run.save({"x": 1})
        run.record_config({"a": 2})
    assert point is None and run.root is None and os.listdir(tmp_path) == []
    with pytest.raises(ValueError, match="resume continues a run in its folder: give out"):
        with run.open(resume=True):
            pass


def test_a_corrupt_checkpoint_is_named(tmp_path):
    run = ResumableRun(tmp_path / "run", "demo")
    with run.open(resume=False, config={}):
        run.save({"step": 1})
    (tmp_path / "run" / "checkpoint.pt").write_bytes(b"\x00truncated")
    with pytest.raises(ValueError, match=r"checkpoint\.pt is corrupt or unreadable"):
        with run.open(resume=True):
            pass


def test_the_first_signal_is_a_request_and_the_second_interrupts():
    before = signal.getsignal(signal.SIGINT)
    with StopRequest() as stop:
        signal.raise_signal(signal.SIGINT)
        assert stop.requested
        with pytest.raises(KeyboardInterrupt):
            signal.raise_signal(signal.SIGINT)
    assert signal.getsignal(signal.SIGINT) is before


def _result(**changes) -> dict:
    fields = {
        "robot": "walker2d",
        "attack": "length",
        "eps": 0.05,
        "optimizer": "de",
        "parts": list("abcdefg"),
        "delta_best": [0.05, -0.05, 0.0, 0.01, -0.02, 0.05, 0.0],
        "clean_reward": {"mean": 10.0},
        "attacked_reward": {"mean": 5.0},
    }
    return {**fields, **changes}


def test_attack_result_load_reads_a_run_s_result(tmp_path):
    (tmp_path / "result.json").write_text(json.dumps(_result()))
    result = AttackResult.load(tmp_path)
    assert result.out == str(tmp_path) and result.attacked_reward == {"mean": 5.0}
    assert result.delta_best == _result()["delta_best"]  # as written
    assert result.delta.dtype == torch.float64 and result.delta.tolist() == result.delta_best
    assert result.selection is None  # a field the file lacks
    assert AttackResult.load(tmp_path / "result.json").delta_best == result.delta_best  # the file itself
    for bad, message in [("{", "JSONDecodeError"), (json.dumps(_result(delta_best=None)), "no delta_best")]:
        (tmp_path / "result.json").write_text(bad)
        with pytest.raises(ValueError, match=message):
            AttackResult.load(tmp_path)
    (tmp_path / "result.json").write_text("[]")
    with pytest.raises(ValueError, match="no delta_best"):
        AttackResult.load(tmp_path)
    with pytest.raises(ValueError, match="no such file"):
        AttackResult.load(tmp_path / "none")


def test_the_config_builds_its_space_once_and_keeps_it_out_of_its_record(monkeypatch):
    built = []
    real = physics.perturbation_space

    def counting(*args, **kw):
        built.append(args)
        return real(*args, **kw)

    monkeypatch.setattr(physics, "perturbation_space", counting)
    cfg = AttackConfig(robot="walker2d", init_bodies=((0.01,) * 7,), render=False).resolved()  # plan + bodies
    assert len(built) == 1 and cfg.space.dim == 7 and len(built) == 1
    assert cfg.replace(seed=3).space is cfg.space and cfg.replace(eps=0.1).space is not cfg.space
    assert "_space" not in cfg.to_dict() and AttackConfig.from_dict(cfg.to_dict()) == cfg
    copy = pickle.loads(pickle.dumps(cfg))
    assert copy == cfg and "_space" not in vars(copy)


# ---------------------------------------------------------------- portable run folders (#48)
def test_paths_under_an_asset_root_or_the_working_directory_are_recorded_portably(tmp_path):
    root, repo = tmp_path / "robots" / "h1", tmp_path / "repo"
    note_asset_root(root)
    recorded = portable(
        {"asset_root": str(root), "policy": f"onnx:{root}/deploy/p.onnx?output=a", "out": [str(repo / "runs/x")]},
        base=str(repo),
    )
    assert recorded == {
        "asset_root": "../robots/h1",
        "policy": "onnx:{asset_root}/deploy/p.onnx?output=a",
        "out": ["./runs/x"],
    }
    moved = expand_paths(recorded["policy"], str(tmp_path / "elsewhere"))
    assert moved == f"onnx:{tmp_path}/elsewhere/deploy/p.onnx?output=a"
    with pytest.raises(ValueError, match=r"policy: .* pass it with --asset-root"):
        expand_paths(recorded["policy"], None, what="policy")
    assert portable("/somewhere/else/policy.pt", base=str(repo)) == "/somewhere/else/policy.pt"  # left as it is
    assert portable(recorded, base=str(repo)) == recorded  # idempotent


def test_a_run_folder_names_its_files_so_that_a_copy_of_the_tree_reruns_it(policy_file, tmp_path, monkeypatch):
    """The run folder holds no absolute path of the tree it ran in, and --from-config reruns it in a
    copy of that tree, finding the policy there (the same file: its digest)."""
    from torchrl_abs.cli import attack

    tree = tmp_path / "clone"
    (tree / "policies").mkdir(parents=True)
    shutil.copy(policy_file, tree / "policies" / "walker.pt")
    monkeypatch.chdir(tree)
    tiny = ["--pop-size", "4", "--generations", "1", "--episodes", "2", "--repeats", "2", "--max-episode-steps", "30"]
    assert attack.main(["--policy", "policies/walker.pt", *tiny, "--no-render", "--out", "runs/a"]) == 0
    config = json.loads((tree / "runs/a/config.json").read_text())
    assert config["policy"] == "./policies/walker.pt"
    for path in (tree / "runs/a").iterdir():
        if path.suffix in (".json", ".md", ".csv"):
            assert str(tree) not in path.read_text(), path.name
    other = tmp_path / "other"
    shutil.copytree(tree, other)
    shutil.rmtree(tree)
    monkeypatch.chdir(other)
    assert attack.main(["--from-config", "runs/a", "--out", "runs/b"]) == 0
    a, b = (json.loads((other / f"runs/{n}/result.json").read_text()) for n in "ab")
    assert b["delta_best"] == a["delta_best"] and b["attacked_reward"] == a["attacked_reward"]
