"""The sim2sim diagnosis: per family, attacks of growing strength until the policy falls."""

from __future__ import annotations

import json

import pytest

from torchrl_abs import diagnosis, study
from torchrl_abs.attack import AttackConfig
from torchrl_abs.cli import diagnose as diagnose_cli

TINY = dict(pop_size=4, generations=1, episodes=1, repeats=2, max_episode_steps=120, select_top=0)


def test_each_family_stops_at_the_first_strength_that_fells_the_policy(tmp_path, monkeypatch):
    """The ladder's stopping rule and the table, on attack results whose fall rates are given."""
    falls = {("mass", 0.1): 0.2, ("mass", 0.3): 0.6, ("friction", 0.1): 0.0, ("friction", 0.3): 0.4}
    falls |= {("latency=1", 0.05): 0.5, ("latency=3", 0.05): 1.0, ("mass,friction,latency=1", 0.05): 0.9}
    ran = []

    def fake(cfg, folder, progress=False):
        ran.append((cfg.attack, cfg.eps))
        f = falls[cfg.attack, cfg.eps]
        hit = {"mean": 100.0 * (1 - f), "ci95": [0.0, 1.0], "fall_rate": f}
        rows = [{"part": "torso mass", "delta_percent": -5.0}, {"part": "action latency", "delta_percent": None}]
        return {
            "clean_reward": {"mean": 100.0, "ci95": [99.0, 101.0], "fall_rate": 0.0},
            "attacked_reward": hit,
            "parameters": rows,
        }

    monkeypatch.setattr(study, "run_or_reuse", fake)  # where the study's members run
    report = diagnosis.run_diagnosis(
        AttackConfig(**TINY), str(tmp_path / "d"), families=["mass", "friction", "latency"], eps_values=[0.3, 0.1],
        latencies=[3, 1], combined_eps=0.05, fall_threshold=0.5,
    )  # fmt: skip
    # mass fells at 0.3 (not at 0.1), friction never (both tried), latency at its first delay
    assert ran == [("mass", 0.1), ("mass", 0.3), ("friction", 0.1), ("friction", 0.3), ("latency=1", 0.05),
                   ("mass,friction,latency=1", 0.05)]  # fmt: skip
    rows = {r["family"]: r for r in report["rows"]}
    assert rows["mass"]["felled_at"] == 0.3 and rows["mass"]["fall_rate"] == 0.6
    assert rows["friction"]["felled_at"] is None and rows["friction"]["largest_tried"] == 0.3
    assert rows["latency"]["felled_at"] == 1 and rows["latency"]["unit"] == "control steps"
    assert report["combined"]["fall_rate"] == 0.9 and report["combined"]["strongest"][0]["part"] == "torso mass"
    table = (tmp_path / "d" / "table.md").read_text()
    assert "| mass | 0.3 | 60% | 40.0 (40.0%) | — |" in table
    assert "| friction | not felled up to 0.3 | 40% |" in table and "| latency | 1 step | 50% |" in table
    assert "All families at once (`mass,friction,latency=1`, eps 0.05)" in table
    assert json.loads((tmp_path / "d" / "diagnosis.json").read_text())["rows"][0]["tried"][0]["strength"] == 0.1
    assert (tmp_path / "d" / "diagnosis.png").stat().st_size > 1000

    # felled at the first strength tried: the smallest strength that fells it is at most that one
    ran.clear()
    again = diagnosis.run_diagnosis(
        AttackConfig(**TINY), str(tmp_path / "d"), families=["mass"], eps_values=[0.3], combined_eps=None,
    )  # fmt: skip
    assert ran == [("mass", 0.3)] and again["rows"][0]["at_most"]
    assert "| mass | ≤ 0.3 | 60% |" in (tmp_path / "d" / "table.md").read_text()
    # the folder's settings are the last call's, which the report is of
    assert json.loads((tmp_path / "d" / "config.json").read_text())["eps"] == [0.3]


def test_unitree_rows_name_what_upstream_training_randomised():
    assert diagnosis.TRAINING_RANGES["h1"]["friction"] == "friction coefficient 0.1-1.25"
    assert "base mass -1 to +3 kg" in diagnosis.TRAINING_RANGES["g1"]["mass"]


@pytest.mark.slow  # minutes of the fast tier (#48): CI runs it in the slow tier
def test_the_command_line_runs_real_attacks_and_reuses_them(tmp_path, capsys):
    out = tmp_path / "walker"
    argv = ["--families", "mass", "latency", "--eps", "0.1", "--latencies", "2", "--out", str(out)]
    argv += ["--pop-size", "4", "--generations", "1", "--episodes", "1", "--repeats", "2", "--max-episode-steps", "40"]
    assert diagnose_cli.main(argv) == 0
    report = json.loads((out / "diagnosis.json").read_text())
    for row in report["rows"]:  # each number is its own attack's
        (tried,) = row["tried"]
        result = json.loads((out / tried["folder"] / "result.json").read_text())
        assert tried["fall_rate"] == result["attacked_reward"]["fall_rate"]
        assert tried["return_mean"] == result["attacked_reward"]["mean"]
    assert report["rows"][1]["tried"][0]["attack"] == "latency=2" and report["combined"]["attack"] == "mass,latency=2"
    stamp = (out / "mass-eps0.1" / "result.json").stat().st_mtime_ns
    assert diagnose_cli.main(argv) == 0  # a second run reuses every attack
    assert (out / "mass-eps0.1" / "result.json").stat().st_mtime_ns == stamp
    assert "families fell it" in capsys.readouterr().out
    # another budget would reuse attacks of this one: refused before the folder's settings change
    settings = (out / "config.json").read_text()
    assert diagnose_cli.main([*argv, "--eps", "0.1", "0.2", "--episodes", "2"]) == 2
    assert "holds another attack than requested" in capsys.readouterr().err
    assert (out / "config.json").read_text() == settings


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--families", "gravity"], "attack must be names of"),
        (["--families", "mass", "--eps", "1.5"], "eps values must be in (0, 1)"),
        (["--families", "latency", "--latencies", "0"], "latencies must be delays in [1, 100]"),
        (["--fall-threshold", "0"], "fall_threshold must be in (0, 1]"),
        (["--combined-eps", "2"], "combined_eps must be in (0, 1)"),
        (["--attack", "mass"], "the diagnosis's own options"),
    ],
)
def test_bad_settings_are_refused_before_anything_is_written(argv, message, tmp_path, capsys):
    out = tmp_path / "x"
    assert diagnose_cli.main([*argv, "--out", str(out)]) == 2
    assert message in capsys.readouterr().err
    assert not out.exists()
