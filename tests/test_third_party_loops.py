"""The oracle loops of tests/third_party_loops.py reproduce the third-party README's distances,
and the Playground loops' stepping (mj_step1 / callback / mj_step2) is bit for bit upstream's
``mujoco.set_mjcb_control`` version. Skips when the third-party files are absent
(``$TORCHRL_ABS_THIRD_PARTY``, default /work/shared/third_party)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
import third_party_loops as tpl
import yaml

NAMES = list(tpl.LOOPS)
PLAYGROUND = ["g1", "go1", "t1", "berkeley_humanoid"]


@pytest.fixture(scope="session")
def third_party():
    """The third-party folder (``$TORCHRL_ABS_THIRD_PARTY``, else ``shared/third_party`` beside the
    checkout); skips when it is absent."""
    root = tpl.third_party_root()
    if not root.is_dir():
        pytest.skip(
            f"the third-party policies are absent: {root} does not exist (set {tpl.THIRD_PARTY_ENV} "
            "to a folder laid out as /work/shared/third_party, see its README.md)"
        )
    return root


def _folder(root, name):
    missing = tpl.missing_files(name, root)
    if missing:
        pytest.skip(f"{root / tpl.FOLDERS[name]} lacks {', '.join(missing)}")
    return root / tpl.FOLDERS[name]


def _upright(qpos):
    """The z component of the base's up axis at every recorded state."""
    q = np.asarray(qpos)[:, 3:7]
    return 1.0 - 2.0 * (q[:, 1] ** 2 + q[:, 2] ** 2)


def _assert_walked_upright(result):
    z0 = result["qpos0"][2]
    assert result["min_base_z"] > 0.8 * z0, (result["min_base_z"], z0)
    assert _upright(result["qpos"]).min() > 0.8
    assert np.isfinite(result["obs"]).all() and np.isfinite(result["actions"]).all()


@pytest.mark.slow
@pytest.mark.parametrize("name", NAMES)
def test_20s_distance_matches_readme(third_party, name):
    """20 s at 0.5 m/s forward: within 5% of the README's distance, no fall (2-4 s each: slow with the
    six 20 s runs of tests/test_contract_oracles.py)."""
    result = tpl.LOOPS[name](_folder(third_party, name))
    expected = tpl.README_DISTANCES[name]
    assert result["distance"] == pytest.approx(expected, rel=0.05), (name, result["distance"], expected)
    _assert_walked_upright(result)
    steps = round(20.0 / result["control_dt"])
    assert result["obs"].shape[0] == result["actions"].shape[0] == result["qpos"].shape[0] == steps


@pytest.mark.parametrize("name", NAMES)
def test_2s_walks(third_party, name):
    """The fast variant: 2 s, it starts walking forward without falling; obs/actions fit the policy."""
    import onnxruntime as rt

    folder = _folder(third_party, name)
    result = tpl.LOOPS[name](folder, seconds=2.0)
    assert result["distance"] > 0.5
    _assert_walked_upright(result)
    assert result["obs"].dtype == np.float32 and result["actions"].dtype == np.float32
    assert result["obs"].shape[0] == result["actions"].shape[0] == result["qpos"].shape[0] == 100
    policy = next(folder.glob("*policy.onnx"))
    session = rt.InferenceSession(str(policy), providers=["CPUExecutionProvider"])
    assert [result["obs"].shape[1]] == session.get_inputs()[0].shape[1:]
    assert [result["actions"].shape[1]] == session.get_outputs()[0].shape[1:]
    assert result["qpos"].shape[1] == result["qpos0"].shape[0]


def test_unitree_rl_lab_history_is_term_major_oldest_first(third_party):
    """480 = 6 terms x 5 steps, each term's 5 steps contiguous, oldest first; the reset fills the
    history with the first value; per-element scales 0.2 (ang vel) and 0.05 (joint vel)."""
    result = tpl.run_unitree_rl_lab_g1(_folder(third_party, "unitree_rl_lab_g1"), seconds=0.2)
    obs, actions = result["obs"], result["actions"]
    sizes = [3, 3, 3, 29, 29, 29]
    offsets = np.cumsum([0] + [5 * s for s in sizes])

    def block(t, term):
        return obs[t, offsets[term] : offsets[term + 1]].reshape(5, sizes[term])

    for term in range(6):
        first = block(0, term)
        assert (first == first[-1]).all()  # reset: 5 copies of the first value
        for t in range(1, len(obs)):
            assert np.array_equal(block(t, term)[:-1], block(t - 1, term)[1:])  # shifts by one
    assert np.array_equal(block(0, 2)[-1], np.array([0.5, 0.0, 0.0], np.float32))
    assert (block(0, 5) == 0).all()
    for t in range(1, len(obs)):
        assert np.array_equal(block(t, 5)[-1], actions[t - 1])  # last raw action
    # joint_pos_rel is 0 in the default pose at the first step, gravity is (0, 0, -1).
    assert np.abs(block(0, 3)[-1]).max() < 1e-6
    assert np.allclose(block(0, 1)[-1], [0.0, 0.0, -1.0], atol=1e-6)


def test_deploy_yaml_loader_is_safe(third_party, tmp_path):
    """unitree_rl_lab's deploy.yaml loads with the safe loader that knows only the slice tag; any
    other Python tag is refused."""
    cfg = tpl.load_deploy_yaml(_folder(third_party, "unitree_rl_lab_g1") / "upstream_config/deploy.yaml")
    assert cfg["actions"]["JointPositionAction"]["joint_ids"] == slice(None, None, None)
    assert len(cfg["joint_ids_map"]) == 29 and cfg["step_dt"] == 0.02
    bad = tmp_path / "bad.yaml"
    bad.write_text("x: !!python/object/apply:os.getcwd []\n")
    with pytest.raises(yaml.constructor.ConstructorError):
        tpl.load_deploy_yaml(bad)


@pytest.mark.parametrize("robot", PLAYGROUND)
def test_playground_stepping_equals_mjcb_control(third_party, robot):
    """300 physics steps with upstream's ``mujoco.set_mjcb_control(policy.get_control)`` + mj_step
    and with the loop's mj_step1 / get_control / mj_step2: the same states, controls, observations
    and actions, bit for bit (T1 included, whose get_obs writes into data.qvel)."""
    folder = _folder(third_party, f"mujoco_playground_{robot}")
    steps = 300

    def run(use_callback):
        model, data, controller = tpl.playground_setup(folder, robot)
        states = []
        if use_callback:
            mujoco.set_mjcb_control(controller.get_control)
            try:
                for _ in range(steps):
                    mujoco.mj_step(model, data)
                    states.append(np.concatenate([data.qpos, data.qvel, data.ctrl, [data.time]]))
            finally:
                mujoco.set_mjcb_control(None)
        else:
            assert mujoco.get_mjcb_control() is None
            for _ in range(steps):
                tpl.playground_physics_step(model, data, controller)
                states.append(np.concatenate([data.qpos, data.qvel, data.ctrl, [data.time]]))
        return np.array(states), controller

    with_callback, c1 = run(True)
    stepped, c2 = run(False)
    assert len(c1.obs_log) == steps // c1._n_substeps and c1.calls_at[0] == c1._n_substeps
    assert c1.calls_at == c2.calls_at
    assert np.array_equal(with_callback, stepped)
    assert np.array_equal(np.array(c1.obs_log), np.array(c2.obs_log))
    assert np.array_equal(np.array(c1.action_log), np.array(c2.action_log))
    # The callback really drove the robot: its ctrl left the keyframe's.
    assert not np.array_equal(with_callback[-1, -1 - len(c1._default_angles) : -1], c1._default_angles)
