"""One study runner (torchrl_abs.study) for the eps sweep, the diagnosis and the robustness protocol:
the same rules in all three, each checked on tiny real attacks (one behaviour per test), and the
runner's own pieces (the lock, the keyed cache) on their own."""

from __future__ import annotations

import json
import os
import shutil
from dataclasses import dataclass

import pytest

from torchrl_abs import study as study_module
from torchrl_abs.attack import AttackConfig
from torchrl_abs.attack import run as attack_run
from torchrl_abs.diagnosis import run_diagnosis
from torchrl_abs.io import LOCK_FILE
from torchrl_abs.robustness import RobustnessConfig, run_protocol
from torchrl_abs.study import Study
from torchrl_abs.sweep import run_sweep

#: a tiny attack: 20-step episodes, one generation of four bodies
TINY = dict(pop_size=4, generations=1, episodes=1, repeats=2, max_episode_steps=20)


def _sweep(out, eps, **attack) -> None:
    base = AttackConfig(robot="walker2d", worlds=8, **{**TINY, **attack})
    run_sweep(base, str(out), eps_values=[0.0, *eps], attacks=["length"], render=False)


def _diagnosis(out, eps, **attack) -> None:
    base = AttackConfig(robot="walker2d", worlds=8, **{**TINY, **attack})
    # a fall threshold no 20-step episode reaches: every strength of the ladder is tried
    run_diagnosis(base, str(out), families=["mass"], eps_values=list(eps), combined_eps=None, fall_threshold=1.0)


def _robustness(out, eps, **attack) -> None:
    measures = dict(clean_episodes=2, body_episodes=2, vertex_episodes=1, vertex_top=1, certify_bodies=3)
    measures |= dict(certify_episodes=1, transfer_episodes=0, pictures=False)
    config = RobustnessConfig(policies={"a": "walker2d"}, eps=tuple(eps), **{**TINY, **measures, **attack})
    run_protocol(config, out)


@dataclass(frozen=True)
class Kind:
    """A study, as the tests drive it: ``run(out, eps, **attack settings)``, the folder of its
    member at ``eps``, its summary file, and the eps its config.json records for ``eps``."""

    run: object
    member: str
    summary: str
    recorded_eps: object


STUDIES = {
    "sweep": Kind(_sweep, "length-eps{eps:g}", "sweep.csv", lambda eps: [0.0, *eps]),
    "diagnosis": Kind(_diagnosis, "mass-eps{eps:g}", "diagnosis.json", list),
    "robustness": Kind(_robustness, os.path.join("a", "length-eps{eps:g}"), "protocol.json", list),
}


@pytest.fixture(scope="module")
def first_calls(tmp_path_factory):
    """Each study's folder after a first call at eps 0.05 (copied by each test that uses it)."""
    folders = {}
    for name, kind in STUDIES.items():
        out = tmp_path_factory.mktemp("first") / name
        kind.run(out, (0.05,))
        folders[name] = out
    return folders


@pytest.fixture(params=list(STUDIES))
def study(request, first_calls, tmp_path, monkeypatch):
    """``(kind, out, attacks)``: a copy of the study's folder after its first call, and the list
    of the attacks run from now on (the folders ``run_attack`` writes)."""
    out = tmp_path / request.param
    shutil.copytree(first_calls[request.param], out)
    ran, original = [], attack_run.run_attack

    def counting(cfg, folder, **kwargs):
        ran.append(os.path.relpath(folder, out))
        return original(cfg, folder, **kwargs)

    monkeypatch.setattr(attack_run, "run_attack", counting)  # where run_or_reuse finds it
    return STUDIES[request.param], out, ran


def _files(out) -> dict[str, bytes]:
    return {os.path.relpath(os.path.join(d, f), out): open(os.path.join(d, f), "rb").read()
            for d, _, names in os.walk(out) for f in names}  # fmt: skip


@pytest.mark.slow  # minutes of the fast tier (#48): CI runs it in the slow tier
def test_a_rerun_with_other_study_settings_reuses_the_attacks_it_shares(study):
    kind, out, ran = study
    member = out / kind.member.format(eps=0.05)
    stamp = (member / "result.json").stat().st_mtime_ns
    kind.run(out, (0.05, 0.1))
    assert ran == [kind.member.format(eps=0.1)]  # only the new one
    assert (member / "result.json").stat().st_mtime_ns == stamp
    assert (out / kind.member.format(eps=0.1) / "result.json").is_file()


def test_finished_runs_are_checked_inside_the_lock_before_any_member_runs(study, monkeypatch):
    """Other attack settings than a finished member's: refused, naming the difference, before the
    new member (which comes first) runs, with the lock held; nothing in the folder changes."""
    kind, out, ran = study
    before = _files(out)
    held, check = [], study_module.check_finished_runs

    def checking(requests):
        held.append(os.path.exists(out / LOCK_FILE))
        return check(requests)

    monkeypatch.setattr(study_module, "check_finished_runs", checking)
    with pytest.raises(ValueError, match=r"holds another attack than requested.*generations: 1 -> 2"):
        kind.run(out, (0.02, 0.05), generations=2)
    assert held == [True] and ran == []
    assert not (out / kind.member.format(eps=0.02)).exists()
    assert _files(out) == before


def test_a_second_call_reuses_every_attack_and_every_measure(study):
    """The same call again: no attack runs, and every file of an attack or a measure (the keyed
    cache of the robustness protocol's evaluations, vertex check and certificate) is read back,
    byte for byte (each records the seconds it took: a measure made again would differ)."""
    kind, out, ran = study
    summaries = ("config.json", "run.json", kind.summary, "table.md", "protocol.png", "diagnosis.png", "sweep.png")
    before = {f: b for f, b in _files(out).items() if f not in summaries and "card-" not in f}
    assert len(before) >= 5
    kind.run(out, (0.05,))
    assert ran == []
    after = _files(out)
    assert {f: after[f] for f in before} == before


def test_config_json_is_the_settings_of_the_last_call_that_finished(study, monkeypatch):
    """Written when the folder is created, replaced when a later call finishes (with the summary it
    writes); a refused call and a failed one leave it as it was."""
    kind, out, ran = study
    config = out / "config.json"
    assert json.loads(config.read_text())["eps"] == kind.recorded_eps((0.05,))
    kind.run(out, (0.05, 0.1))
    assert json.loads(config.read_text())["eps"] == kind.recorded_eps((0.05, 0.1))
    assert os.path.getmtime(config) >= os.path.getmtime(out / kind.summary)  # written with the summary
    second = config.read_bytes()
    with pytest.raises(ValueError, match="holds another attack than requested"):
        kind.run(out, (0.05,), generations=2)
    assert config.read_bytes() == second

    def broken(cfg, folder, progress=False):
        raise RuntimeError("the disk is full")

    monkeypatch.setattr(study_module, "run_or_reuse", broken)
    with pytest.raises(RuntimeError, match="disk is full"):
        kind.run(out, (0.05,))
    assert config.read_bytes() == second
    assert ran == [kind.member.format(eps=0.1)]  # the one attack of the second call


# ---------------------------------------------------------------------------------------------- the runner itself
def test_the_keyed_cache_reuses_a_file_made_with_the_same_key(tmp_path):
    made = []

    def compute(value):
        def make():
            made.append(value)
            return {"value": value}

        return make

    s = Study(tmp_path / "s", "sweep")
    with s.open({"robot": "walker2d"}):
        assert s.cached("a/x.json", {"n": 1}, compute(1)) == ({"key": {"n": 1}, "value": 1}, False)
        assert s.cached("a/x.json", {"n": 1}, compute(2)) == ({"key": {"n": 1}, "value": 1}, True)
        assert s.cached("a/x.json", {"n": 2}, compute(3)) == ({"key": {"n": 2}, "value": 3}, False)
        # a file of its own format: its key read from its fields, the dict written as it is
        key_of = lambda data: data["value"]  # noqa: E731
        assert s.cached("a/y.json", 4, compute(4), key_of=key_of) == ({"value": 4}, False)
        assert s.cached("a/y.json", 4, compute(5), key_of=key_of) == ({"value": 4}, True)
    assert made == [1, 3, 4]
    assert json.loads((tmp_path / "s" / "a" / "x.json").read_text()) == {"key": {"n": 2}, "value": 3}


def test_the_study_works_in_its_folder_only_while_it_holds_the_lock(tmp_path):
    s = Study(tmp_path / "s", "sweep")
    with pytest.raises(RuntimeError, match=r"inside `with study\.open"):
        s.cached("x.json", 1, dict)
    with s.open({"robot": "walker2d"}):
        assert (tmp_path / "s" / LOCK_FILE).exists()
        with pytest.raises(RuntimeError, match="before open"):
            s.add("k", AttackConfig(render=False), "k")
        with pytest.raises(ValueError, match="is in use by"):  # a second holder is refused
            with Study(tmp_path / "s", "sweep").open({}):
                pass
    assert not (tmp_path / "s" / LOCK_FILE).exists()
    assert json.loads((tmp_path / "s" / "config.json").read_text()) == {"robot": "walker2d"}
    with pytest.raises(ValueError, match="holds a sweep run, not a diagnosis run"):  # another kind's folder
        with Study(tmp_path / "s", "diagnosis").open({}):
            pass
    (tmp_path / "file").write_text("mine")
    with pytest.raises(ValueError, match="file"):  # checked when the study is made
        Study(tmp_path / "file" / "s", "sweep")
