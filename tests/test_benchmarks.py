"""The benchmarks' own helpers (the timed runs themselves are not tests: they live in benchmarks/)."""

from __future__ import annotations

import os
import runpy

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


@pytest.fixture(scope="module")
def attack_speed():
    return runpy.run_path(os.path.join(ROOT, "benchmarks", "attack_speed.py"), run_name="benchmark_test")


def test_ours_set_gives_each_attack_config_field_its_type(attack_speed):
    parse = attack_speed["parse_overrides"]
    assert parse([]) == {}
    got = parse(["init=vertices", "crossover=0.9", "bounds=clip", "seed=3"])
    assert got == {"init": "vertices", "crossover": 0.9, "bounds": "clip", "seed": 3}
    assert isinstance(got["seed"], int) and isinstance(got["crossover"], float)
    assert parse(["select-episodes=5"]) == {"select_episodes": 5}  # dashes read as underscores; int | None: int


@pytest.mark.parametrize(
    ("item", "message"),
    [
        ("init", "expected KEY=VALUE"),
        ("no_such_field=1", "expected KEY=VALUE with KEY an AttackConfig field"),
        ("pop_size=8", "pop_size is set by its own flag"),
        ("seed=three", "seed must be int, got 'three'"),
        ("render=maybe", "render must be true or false, got 'maybe'"),
        ("init=vertex", "init must be one of"),
        ("mutation=0.5", "cannot be set from the command line"),
    ],
)
def test_ours_set_refuses_bad_settings_by_name(attack_speed, item, message):
    with pytest.raises(SystemExit, match=message):
        attack_speed["parse_overrides"]([item])
