"""The worlds back ends: the C step loop against the Python-thread loop it replaces.

Both call the same MuJoCo functions on the same models and data in the same order per world,
so they must agree bit for bit (atol 0); the Gymnasium oracle tests in test_envs run on the
default back end (the C loop where a compiler exists).
"""

from __future__ import annotations

import warnings

import mujoco
import numpy as np
import pytest

from torchrl_abs.envs import _native
from torchrl_abs.envs.worlds import CLOCK_START, ThreadWorlds
from torchrl_abs.morphology import BodyShapeSpace


def _native_or_skip():
    if _native.load() is None:
        pytest.skip("no C compiler here: the worlds step on Python threads")


@pytest.mark.parametrize(("robot", "post", "stage"), [("humanoid", True, 0), ("walker2d", False, 2)])
def test_c_step_loop_matches_python_threads_bit_for_bit(robot, post, stage):
    _native_or_skip()
    space = BodyShapeSpace(robot, "length", eps=0.1)
    B = 9
    models = space.apply_batch(space.sample(B, 0))
    fields = ("cfrc_ext", "cinert", "qfrc_actuator") if post else ("xpos",)
    pools = [ThreadWorlds(models[0], B, fields, post_constraint=post, num_threads=3, native=n) for n in (True, False)]
    assert [p.native for p in pools] == [True, False]
    rng = np.random.default_rng(0)
    m = models[0]
    qpos = np.tile(m.qpos0, (B, 1)) + rng.uniform(-0.05, 0.05, (B, m.nq))
    qvel = rng.uniform(-0.1, 0.1, (B, m.nv))
    qvel[4] = 1e12  # world 4 diverges: MuJoCo resets it, both loops must flag it
    for p in pools:
        for w in range(1, B):  # every world its own body (world 0 keeps the first)
            p.set_model(w, models[w])
        p.reset(np.arange(B), qpos, qvel)
    for t in range(40):
        ctrl = rng.uniform(-0.4, 0.4, (B, m.nu))
        worlds = rng.choice(B, size=5, replace=False) if t % 3 == 1 else None  # partial steps too
        for p in pools:
            p.step(ctrl, 4, worlds=worlds, stage=stage)
        if t == 20:  # a partial reset in the middle
            for p in pools:
                p.reset(np.array([2, 4]), qpos[[2, 4]], np.zeros((2, m.nv)))
        a, b = pools
        for f in a.fields:
            np.testing.assert_array_equal(a.state[f], b.state[f], err_msg=f"{f} at step {t}")
        np.testing.assert_array_equal(a.unstable, b.unstable)
        np.testing.assert_array_equal(a._clock, b._clock)
        if t == 0:
            assert a.unstable[4] and a.unstable.sum() == 1
    # the live MjData agree too, and the clocks advanced by the steps taken
    for w in range(B):
        np.testing.assert_array_equal(a.get_data(w).qacc, b.get_data(w).qacc)
    assert (a._clock > CLOCK_START).all()


def test_c_step_loop_checks_the_control_shape():
    _native_or_skip()
    m = BodyShapeSpace("walker2d", "length", eps=0.1).build(np.zeros(7)).model
    pool = ThreadWorlds(m, 3, native=True)
    with pytest.raises(ValueError, match="ctrl must have shape"):
        pool.step(np.zeros((2, m.nu)), 1)


def test_c_step_loop_is_built_into_the_cache_and_falls_back_without_a_compiler(tmp_path, monkeypatch):
    _native_or_skip()
    monkeypatch.setenv("TORCHRL_ABS_CACHE", str(tmp_path / "cache"))
    _native.load.cache_clear()
    try:
        assert _native.load() is not None
        built = list((tmp_path / "cache").iterdir())
        assert len(built) == 1 and built[0].name.startswith("step-") and built[0].suffix == ".so"
        mtime = built[0].stat().st_mtime_ns
        _native.load.cache_clear()
        assert _native.load() is not None and built[0].stat().st_mtime_ns == mtime  # reused, not rebuilt

        _native.load.cache_clear()
        monkeypatch.setenv("CC", "no-such-compiler-here")
        with pytest.warns(UserWarning, match="no C compiler"):
            assert _native.load() is None
        m = mujoco.MjModel.from_xml_string(
            "<mujoco><worldbody><body><freejoint/><geom size='.1'/></body></worldbody></mujoco>"
        )
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            assert not ThreadWorlds(m, 2).native  # the default falls back quietly to threads
            with pytest.raises(RuntimeError, match="native=True"):
                ThreadWorlds(m, 2, native=True)

        _native.load.cache_clear()
        monkeypatch.setenv("CC", "false")  # a compiler that fails
        monkeypatch.setenv("TORCHRL_ABS_CACHE", str(tmp_path / "cache2"))
        with pytest.warns(UserWarning, match="unavailable"):
            assert _native.load() is None
        assert list((tmp_path / "cache2").iterdir()) == []  # no half-written file left

        _native.load.cache_clear()
        monkeypatch.delenv("CC")
        monkeypatch.setenv("TORCHRL_ABS_NATIVE", "0")
        assert _native.load() is None
    finally:
        _native.load.cache_clear()


# ---------------------------------------------------------------- the MjData arena
def _box_pile(memory: str, boxes: int = 8) -> mujoco.MjModel:
    """Boxes on a floor and a motor: each contact and constraint takes arena memory."""
    bodies = "".join(
        f'<body pos="{0.3 * i} 0 0.1"><freejoint/><geom type="box" size=".1 .1 .1"/></body>' for i in range(boxes)
    )
    return mujoco.MjModel.from_xml_string(
        f'<mujoco><size memory="{memory}"/><worldbody><geom type="plane" size="5 5 .1"/>{bodies}'
        '<body><joint name="s" type="slide"/><geom size=".01" pos="9 9 9"/></body></worldbody>'
        '<actuator><motor joint="s"/></actuator></mujoco>'
    )


BACKENDS = [{"backend": "batch"}, {"backend": "threads", "native": True}, {"backend": "threads", "native": False}]


@pytest.mark.parametrize("backend", BACKENDS, ids=["batch", "native", "python"])
@pytest.mark.parametrize("boxes", [4, 8], ids=["constraints-full", "contacts-full"])
def test_a_world_out_of_arena_memory_stops_the_run(backend, boxes):
    from torchrl_abs.envs.worlds import ArenaOverflowError, make_worlds

    if backend.get("native"):
        _native_or_skip()
    ample, tight = _box_pile("1M", boxes), _box_pile("12K", boxes)
    for model, overflows in ((ample, False), (tight, True)):
        worlds = make_worlds(model, 4, num_threads=2, **backend)
        qpos, qvel = np.tile(model.qpos0, (4, 1)), np.zeros((4, model.nv))

        def run(worlds=worlds, qpos=qpos, qvel=qvel, model=model):
            worlds.reset(np.arange(4), qpos, qvel)
            for _ in range(20):
                worlds.step(np.zeros((4, model.nu)), 5)

        if not overflows:  # the same scene with room: no error, the boxes rest on the floor
            run()
            assert np.all(np.abs(worlds.state["qpos"][:, 2] - 0.1) < 0.01)
            continue
        with pytest.raises(ArenaOverflowError, match=r"ran out of MuJoCo arena memory \(12288 bytes per world\)"):
            run()
        worlds.close()


def test_a_full_stack_in_the_batch_is_an_arena_overflow():
    """A solver stack overflow stops the batch's simulation (mujoco.batch.SimulationError)."""
    from torchrl_abs.envs.worlds import ArenaOverflowError, BatchWorlds

    bodies = "".join(
        f'<body pos="{0.05 * i} 0 {1 + 0.3 * i}"><freejoint/><geom type="box" size=".1 .1 .1"/></body>'
        for i in range(30)
    )
    model = mujoco.MjModel.from_xml_string(
        f'<mujoco><size memory="20K"/><worldbody><geom type="plane" size="5 5 .1"/>{bodies}'
        '<body><joint name="s" type="slide"/><geom size=".01" pos="9 9 9"/></body></worldbody>'
        '<actuator><motor joint="s"/></actuator></mujoco>'
    )
    worlds = BatchWorlds(model, 4, num_threads=2)
    worlds.reset(np.arange(4), np.tile(model.qpos0, (4, 1)), np.zeros((4, model.nv)))
    with pytest.raises(ArenaOverflowError, match="arena memory"):
        for _ in range(300):
            worlds.step(np.zeros((4, model.nu)), 5)


@pytest.mark.parametrize("robot", ["walker2d", "hopper", "halfcheetah", "dmc-walker", "ant", "humanoid"])
def test_builtin_robots_use_a_small_fraction_of_their_arena(robot):
    """The built-in robots' worlds get 1 MiB of arena instead of MuJoCo's 6-15 MB default: a body
    at the edge of a 10% attack flailing with random full-scale controls until it lies on the floor
    (the most contacts these tasks see) uses a small part of it."""
    from torchrl_abs.morphology import body_model
    from torchrl_abs.robots.builtin import BUILTIN_ARENA_BYTES

    space = BodyShapeSpace(robot, "both", eps=0.1)
    model = space.apply(np.full(space.dim, 0.1))
    default = mujoco.MjSpec.from_file(body_model(robot).xml_path).compile().narena
    assert model.narena == BUILTIN_ARENA_BYTES < default / 5  # MuJoCo: 6 MB (HalfCheetah) to 15 MB
    data, rng, contacts = mujoco.MjData(model), np.random.default_rng(0), 0
    for _ in range(400):
        data.ctrl[:] = rng.uniform(model.actuator_ctrlrange[:, 0], model.actuator_ctrlrange[:, 1])
        mujoco.mj_step(model, data, 5)
        contacts = max(contacts, data.ncon)
    assert contacts > 0  # it touched the floor
    assert data.maxuse_arena < BUILTIN_ARENA_BYTES / 8, data.maxuse_arena
    assert data.warning[mujoco.mjtWarning.mjWARN_CONTACTFULL].number == 0


@pytest.mark.parametrize("kind", ["python", "ctypes"])
def test_other_warnings_reach_the_hook_installed_before(kind):
    """The overflow watch hands MuJoCo's other warnings to the user's own hook (dm_control installs
    a ctypes one) and puts it back after each call."""
    import ctypes

    from torchrl_abs.envs.worlds import BatchWorlds

    seen = []
    hook = (
        seen.append if kind == "python" else ctypes.CFUNCTYPE(None, ctypes.c_char_p)(lambda m: seen.append(m.decode()))
    )
    before = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(hook)
    try:
        model = _box_pile("1M", 1)
        worlds = BatchWorlds(model, 2, num_threads=2)
        worlds.reset(np.arange(2), np.tile(model.qpos0, (2, 1)), np.full((2, model.nv), 1e12))  # unstable
        assert any("QVEL" in m for m in seen)
        assert mujoco.get_mju_user_warning() is hook
    finally:
        mujoco.set_mju_user_warning(before)


@pytest.mark.slow  # every recipe end to end in a subprocess (the fast tier stays under 4 min)
def test_recipes_route_mujoco_warnings_to_logging_not_into_the_working_folder(tmp_path):
    """MuJoCo's default warning handler prints and appends to MUJOCO_LOG.TXT in the working
    folder; the recipes (and Gymnasium workers) route it to logging instead."""
    import subprocess
    import sys

    code = (
        "import mujoco, numpy as np\n"
        "from torchrl_abs.envs.worlds import route_mujoco_warnings\n"
        "import sys\n"
        "if sys.argv[1] == 'routed': route_mujoco_warnings()\n"
        'm = mujoco.MjModel.from_xml_string(\'<mujoco><worldbody><body><freejoint/><geom size=".1"/></body>'
        "</worldbody></mujoco>')\n"
        "d = mujoco.MjData(m); d.qvel[:] = 1e12; mujoco.mj_step(m, d)\n"
    )
    for mode in ("default", "routed"):
        cwd = tmp_path / mode
        cwd.mkdir()
        out = subprocess.run([sys.executable, "-c", code, mode], cwd=cwd, capture_output=True, text=True, timeout=120)
        assert out.returncode == 0, out.stderr
        logged = (cwd / "MUJOCO_LOG.TXT").exists()
        if mode == "default":  # what the hook replaces (if MuJoCo stops writing it, this test says so)
            assert logged
        else:
            assert not logged and "MuJoCo: Nan, Inf or huge value in QVEL" in out.stderr


# ---------------------------------------------------------------- the torque PD law in the step
#: a free-floating torso on two legs: three hinges (hip, knee, hip) driven by motors, on a floor
PD_XML = """
<mujoco>
  <option timestep="0.002"/>
  <worldbody>
    <geom type="plane" size="5 5 .1"/>
    <body name="torso" pos="0 0 0.55">
      <freejoint/>
      <geom type="box" size=".15 .1 .05" mass="{mass}"/>
      <body pos=".1 0 -.05">
        <joint name="hip_a" type="hinge" axis="0 1 0" range="-1 1"/>
        <geom type="capsule" fromto="0 0 0 0 0 -.25" size=".03"/>
        <body pos="0 0 -.25">
          <joint name="knee" type="hinge" axis="0 1 0" range="-2 0"/>
          <geom type="capsule" fromto="0 0 0 0 0 -.22" size=".025"/>
        </body>
      </body>
      <body pos="-.1 0 -.05">
        <joint name="hip_b" type="hinge" axis="0 1 0"/>
        <geom type="capsule" fromto="0 0 0 0 0 -.45" size=".03"/>
      </body>
    </body>
  </worldbody>
  <actuator>{motors}</actuator>
</mujoco>
"""
PD_JOINTS = ("hip_a", "knee", "hip_b")


def _pd_model(order=PD_JOINTS, mass=2.0) -> mujoco.MjModel:
    motors = "".join(f'<motor joint="{j}" ctrlrange="-80 80" ctrllimited="true"/>' for j in order)
    return mujoco.MjModel.from_xml_string(PD_XML.format(mass=mass, motors=motors))


def _pd_pools(model, B, **kwargs):
    from torchrl_abs.envs.worlds import BatchWorlds

    pools = {"batch": BatchWorlds(model, B, num_threads=2)}
    pools["python"] = ThreadWorlds(model, B, num_threads=2, native=False, **kwargs)
    if _native.load() is not None:
        pools["native"] = ThreadWorlds(model, B, num_threads=2, native=True, **kwargs)
    return pools


def _pd_start(model, B, seed=0):
    rng = np.random.default_rng(seed)
    qpos = np.tile(model.qpos0, (B, 1))
    qpos[:, 7:] += rng.uniform(-0.3, 0.3, (B, model.nq - 7))
    return qpos, rng.uniform(-0.5, 0.5, (B, model.nv)), rng


@pytest.mark.parametrize("clip", [False, True], ids=["no-clip", "effort"])
def test_the_pd_law_of_every_back_end_is_the_python_reference_bit_for_bit(clip):
    """ThreadWorlds in C, on Python threads and BatchWorlds step the law as a plain MuJoCo loop that
    computes legged_gym's float32 expression in numpy before every mj_step (arbitrary joint ->
    actuator map, per-world bodies, partial steps)."""
    from torchrl_abs.robots.pd import PDLaw

    order = ("knee", "hip_b", "hip_a")  # actuator k drives joint order[k]
    model, heavy = _pd_model(order), _pd_model(order, mass=3.5)
    joints = [model.joint(j) for j in PD_JOINTS]
    qadr = np.array([j.qposadr[0] for j in joints])
    vadr = np.array([j.dofadr[0] for j in joints])
    act = np.array([order.index(j) for j in PD_JOINTS])
    kp = np.array([60.0, 45.5, 70.25], dtype=np.float32)
    kd = np.array([1.5, 1.1, 2.3], dtype=np.float32)
    effort = np.array([25.0, np.inf, 9.5]) if clip else None
    law = PDLaw(kp=kp, kd=kd, qpos_adr=qadr, qvel_adr=vadr, actuator_ids=act, effort=effort)
    B = 6
    qpos, qvel, rng = _pd_start(model, B)
    pools = _pd_pools(model, B)
    for p in pools.values():
        p.set_model(3, heavy)
        p.reset(np.arange(B), qpos, qvel)
        p.set_pd(law)
    ref = [mujoco.MjData(heavy if w == 3 else model) for w in range(B)]
    for w, d in enumerate(ref):
        d.qpos[:], d.qvel[:], d.time = qpos[w], qvel[w], CLOCK_START
        mujoco.mj_forward(heavy if w == 3 else model, d)
    clipped = False
    for t in range(25):
        target = rng.uniform(-0.8, 0.8, (B, 3)).astype(np.float32)
        worlds = np.array([0, 2, 3, 5]) if t % 4 == 1 else None
        for p in pools.values():
            p.step_pd(target, 5, worlds=worlds)
        for w in range(B) if worlds is None else worlds:
            m, d = (heavy if w == 3 else model), ref[w]
            for _ in range(5):
                tau = (target[w] - d.qpos[qadr]) * kp + (np.zeros_like(kd) - d.qvel[vadr]) * kd
                if clip:
                    clipped |= bool((np.abs(tau) > effort).any())
                    tau = np.clip(tau, -effort, effort)
                d.ctrl[act] = tau
                mujoco.mj_step(m, d)
        for name, p in pools.items():
            for w in range(B):
                np.testing.assert_array_equal(p.state["qpos"][w], ref[w].qpos, err_msg=f"{name} qpos, world {w}")
                np.testing.assert_array_equal(p.state["qvel"][w], ref[w].qvel, err_msg=f"{name} qvel, world {w}")
            assert not p.unstable.any(), name
    for name, p in pools.items():
        for w in range(B):
            np.testing.assert_array_equal(p.get_data(w).ctrl, ref[w].ctrl, err_msg=f"{name} ctrl")
            np.testing.assert_array_equal(p.get_data(w).qacc, ref[w].qacc, err_msg=f"{name} qacc")
        np.testing.assert_array_equal(p._clock, pools["batch"]._clock, err_msg=name)
    assert clipped == clip  # the bound did bind
    assert np.abs(ref[0].qpos[7:] - qpos[0, 7:]).max() > 0.1  # the joints moved: not a trivial run


def test_the_pd_law_and_its_step_name_the_wrong_parameter():
    from torchrl_abs.robots.pd import PDLaw

    model = _pd_model()
    good = dict(kp=[1.0, 2.0, 3.0], kd=[0.1, 0.2, 0.3], qpos_adr=[7, 8, 9], qvel_adr=[6, 7, 8], actuator_ids=[0, 1, 2])
    bad = {
        "kd": ({"kd": [0.1, 0.2]}, "kd must have shape \\(3,\\)"),
        "kp": ({"kp": [[1.0, 2.0, 3.0]]}, "kp must be a 1-D array"),
        "qvel_adr": ({"qvel_adr": [6.0, 7.0, 8.0]}, "qvel_adr must be non-negative integers"),
        "qpos_adr": ({"qpos_adr": [7, 8]}, "qpos_adr must have shape \\(3,\\)"),
        "actuator_ids": ({"actuator_ids": [0, 0, 2]}, "actuator_ids must be distinct"),
        "effort": ({"effort": [1.0, 0.0, 1.0]}, "effort must be > 0"),
        "effort shape": ({"effort": [1.0, 1.0]}, "effort must have shape \\(3,\\)"),
        "kp finite": ({"kp": [1.0, np.nan, 1.0]}, "kp must be finite"),
    }
    for change, message in bad.values():
        with pytest.raises(ValueError, match=message):
            PDLaw(**{**good, **change})
    for p in _pd_pools(model, 2).values():
        with pytest.raises(RuntimeError, match="call set_pd"):
            p.step_pd(np.zeros((2, 3)), 1)
        with pytest.raises(ValueError, match="qpos_adr must be < the model's nq = 10"):
            p.set_pd(PDLaw(**{**good, "qpos_adr": [7, 8, 10]}))
        with pytest.raises(ValueError, match="actuator_ids must be < the model's nu = 3"):
            p.set_pd(PDLaw(**{**good, "actuator_ids": [0, 1, 3]}))
        with pytest.raises(TypeError, match="law must be a PDLaw"):
            p.set_pd(good)
        p.set_pd(PDLaw(**good))
        with pytest.raises(ValueError, match="target must have shape \\(2, 3\\)"):
            p.step_pd(np.zeros((2, 2)), 1)
        with pytest.raises(ValueError, match="target must have shape \\(2, 3\\)"):
            p.step_pd(np.zeros(3), 1)


def _old_pd_step(task, worlds, target, active):
    """PDTask's step before the law moved into the worlds: the law in numpy, one step call per physics step."""
    s = worlds.state
    for _ in range(task.decimation):
        tau = (target - s["qpos"][:, 7:]) * task._kp + (task._zero - s["qvel"][:, 6:]) * task._kd
        worlds.step(tau, 1, worlds=active)


def test_pd_task_steps_as_its_old_per_physics_step_loop_bit_for_bit():
    """PDTask.settle / advance through step_pd, on each back end, against the loop it replaced."""
    from torchrl_abs.robots.tasks import PDTask

    model = _pd_model()
    task = PDTask(kp=(60.0, 45.5, 70.25), kd=(1.5, 1.1, 2.3), default_angles=(0.1, -0.4, 0.2), decimation=4)
    task.check_model(model)
    B = 5
    qpos, qvel, rng = _pd_start(model, B, seed=1)
    news, olds = _pd_pools(model, B), _pd_pools(model, B)
    for name in news:
        new, old = news[name], olds[name]
        for p in (new, old):
            p.reset(np.arange(B), qpos, qvel)
        task.settle(new, np.arange(B))
        _old_pd_step(task, old, np.broadcast_to(task._default, (B, 3)), np.arange(B))
        for t in range(30):
            action = rng.normal(0, 1.0, (B, 3))
            active = np.array([1, 2, 4]) if t % 3 == 2 else None
            task.advance(new, action, active)
            _old_pd_step(task, old, action.astype(np.float32) * task.action_scale + task._default, active)
            if t == 15:  # a reset and settle of some worlds in the middle
                for p in (new, old):
                    p.reset(np.array([0, 3]), qpos[[0, 3]], qvel[[0, 3]])
                task.settle(new, np.array([0, 3]))
                _old_pd_step(task, old, np.broadcast_to(task._default, (B, 3)), np.array([0, 3]))
            for f in ("qpos", "qvel"):
                np.testing.assert_array_equal(new.state[f], old.state[f], err_msg=f"{name} {f} at step {t}")
            np.testing.assert_array_equal(new.unstable, old.unstable, err_msg=name)
            np.testing.assert_allclose(new._clock, old._clock, rtol=0, atol=1e-9)  # n dt added at once, or n times
        assert isinstance(new.pd, type(task.pd_law())) and new.pd is task._law


def test_pd_tasks_get_the_c_loop_from_the_auto_back_end():
    from torchrl_abs.envs.worlds import BatchWorlds, make_worlds

    model = _pd_model()
    assert isinstance(make_worlds(model, 2), BatchWorlds)  # not a PD task: as before
    assert isinstance(make_worlds(model, 2, native_pd=True, backend="batch"), BatchWorlds)  # asked for
    pd = make_worlds(model, 2, native_pd=True)
    if _native.load() is None:
        assert isinstance(pd, BatchWorlds)
    else:
        assert isinstance(pd, ThreadWorlds) and pd.native
    assert isinstance(make_worlds(model, 2, native_pd=True, native=False), BatchWorlds)


@pytest.mark.parametrize("robot", ["h1", "h1-2"])
def test_unitree_robots_on_the_c_pd_loop_are_upstreams_deploy_loop_bit_for_bit(robot, unitree_root):
    """The batched env's default back end for a PD task (the C loop where it compiles) against
    upstream's own deploy loop (tests/test_unitree.py checks the batch back end the same way)."""
    import torch
    from upstream_deploy import upstream_loop

    from torchrl_abs.envs import MultiBodyEnv
    from torchrl_abs.policies.adapters import load_torchscript
    from torchrl_abs.robots.unitree import register_unitree, unitree_paths

    _native_or_skip()
    register_unitree(unitree_root, robot)
    paths = unitree_paths(unitree_root, robot)
    steps = 60
    reference = upstream_loop(paths, steps)
    env = MultiBodyEnv(robot, num_worlds=2, reset_noise_scale=0.0)
    assert isinstance(env.worlds, ThreadWorlds) and env.worlds.native
    policy = load_torchscript(paths["policy"], exact=True)
    policy.reset(torch.arange(2), 2)
    td = env.reset()
    for k in range(steps):
        obs, qpos = td["observation"].numpy(), env.worlds.state["qpos"]
        for w in range(2):
            np.testing.assert_array_equal(obs[w], reference[k][0], err_msg=f"{robot} observation, step {k}")
            np.testing.assert_array_equal(qpos[w], reference[k][1], err_msg=f"{robot} qpos, step {k}")
        td["action"] = policy.actions(td["observation"], None)
        td = env.step(td)["next"]
    env.close()
