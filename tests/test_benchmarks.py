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


# ---------------------------------------------------------------------------------------------- unitree_throughput
THIRD_PARTY = os.environ.get("TORCHRL_ABS_THIRD_PARTY") or os.path.join(os.path.dirname(ROOT), "shared", "third_party")


@pytest.fixture(scope="module")
def unitree_throughput():
    return runpy.run_path(os.path.join(ROOT, "benchmarks", "unitree_throughput.py"), run_name="benchmark_test")


def test_contracts_are_read_against_their_third_party_folders(unitree_throughput, tmp_path):
    from torchrl_abs.robots.contract import SHIPPED_CONTRACTS

    folders = unitree_throughput["CONTRACT_FOLDERS"]
    assert set(folders) == set(SHIPPED_CONTRACTS)
    for rel in folders.values():
        (tmp_path / rel).mkdir(parents=True, exist_ok=True)
    parse = unitree_throughput["parse_contracts"]
    got = parse(["all"], str(tmp_path))
    assert [n for n, _ in got] == list(SHIPPED_CONTRACTS)
    assert dict(got)["playground-go1"] == os.path.join(str(tmp_path), "mujoco_playground/go1")
    mine = tmp_path / "mine"
    mine.mkdir()
    assert parse([f"playground-t1:{mine}"], None) == [("playground-t1", str(mine))]  # FOLDER: no root needed


@pytest.mark.parametrize(
    ("item", "root", "message"),
    [
        ("no-such-robot", "ROOT", "not a shipped contract"),
        ("playground-go1", None, "give its folder"),
        ("playground-go1:/no/such/folder", None, "no folder /no/such/folder"),
    ],
)
def test_contracts_refuse_what_cannot_be_read(unitree_throughput, tmp_path, item, root, message):
    with pytest.raises(SystemExit, match=message):
        unitree_throughput["parse_contracts"]([item], str(tmp_path) if root else None)


def test_the_physics_limit_servos_are_the_pd_law_on_the_contracts_actuators(unitree_throughput):
    """The torque-PD replay: each policy-order joint's servo on its own actuator (a permuted table),
    the motor's ctrlrange (the torque's clamp) moved to the servo's forcerange."""
    from types import SimpleNamespace

    import mujoco
    import numpy as np

    xml = """<mujoco><worldbody><body><joint name="a" type="hinge"/><geom size="0.1" mass="1"/>
      <body pos="0 0 -0.3"><joint name="b" type="hinge"/><geom size="0.1" mass="1"/></body></body></worldbody>
      <actuator><motor joint="a" ctrlrange="-3 3"/><motor joint="b"/></actuator></mujoco>"""
    m = mujoco.MjModel.from_xml_string(xml)
    contract = SimpleNamespace(actuation="torque_pd")
    task = SimpleNamespace(kp=(20.0, 50.0), kd=(1.0, 2.0), _effort=None, contract=contract)
    act = np.array([1, 0])  # policy joint 0 drives actuator 1 (joint b), joint 1 actuator 0 (joint a)
    (servo,) = unitree_throughput["_servos"](task, [m], act)
    d = mujoco.MjData(servo)
    d.qpos[:], d.qvel[:] = (0.2, -0.1), (0.5, 1.0)
    target = np.array([0.3, 0.1])  # policy order
    d.ctrl[act] = target
    mujoco.mj_forward(servo, d)
    q, dq = d.qpos[act], d.qvel[act]
    tau = (target - q) * np.array(task.kp) - dq * np.array(task.kd)
    tau[1] = np.clip(tau[1], -3, 3)  # actuator 0's ctrlrange
    np.testing.assert_allclose(d.actuator_force[act], tau, rtol=1e-12, atol=1e-12)
    position = SimpleNamespace(kp=(), kd=(), contract=SimpleNamespace(actuation="position"))
    assert unitree_throughput["_servos"](position, [m])[0] is m  # position actuators replay as they are


def test_a_contract_robot_runs_through_the_benchmark(unitree_throughput, tmp_path):
    import json

    folder = os.path.join(THIRD_PARTY, "mujoco_playground", "go1")
    if not os.path.isdir(folder):
        pytest.skip(f"the third-party policies are absent: no {folder} (set TORCHRL_ABS_THIRD_PARTY)")
    out = tmp_path / "ut.json"
    argv = ["--contracts", f"playground-go1:{folder}", "--worlds", "8", "--seconds", "0.2", "--repeats", "1"]
    assert unitree_throughput["main"]([*argv, "--json", str(out)]) == 0
    got = json.loads(out.read_text())
    assert got["robots"] == {}  # no Unitree robot without --asset-root
    row = got["contracts"]["playground-go1"]["8"]
    assert row["actuation"] == "position" and row["batched"] > 0 and row["physics_limit"] > 0
    assert 0 < row["policy_share"] < 1 and len(row["batched_over_limit"]) == 3
