"""Physical-mismatch families (issue #34): each edit checked against MuJoCo's compiled fields."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from torchrl_abs.morphology import BodyShapeSpace
from torchrl_abs.morphology.physics import PHYSICS_FAMILIES, ZERO_NOMINAL_REFERENCE, PhysicsSpace

ROBOTS = ("walker2d", "ant", "humanoid", "hopper", "halfcheetah", "dmc-walker")


def _fields(model: mujoco.MjModel) -> dict[str, np.ndarray]:
    return {
        name: np.array(getattr(model, name))
        for name in (
            "body_mass",
            "body_inertia",
            "body_ipos",
            "geom_friction",
            "geom_size",
            "dof_damping",
            "dof_armature",
            "dof_frictionloss",
            "actuator_gear",
            "actuator_gainprm",
            "actuator_biasprm",
        )
    }


@pytest.mark.parametrize("robot", ROBOTS)
@pytest.mark.parametrize("family", PHYSICS_FAMILIES)
def test_each_family_changes_its_compiled_fields_and_nothing_else(robot, family):
    space = PhysicsSpace(robot, family, eps=0.1)
    nominal = _fields(space.apply(np.zeros(space.dim)))
    delta = space.sample(1, rng=3)[0]
    model = space.apply(delta)
    got = _fields(model)
    want = np.array([p.value(float(x)) for p, x in zip(space.parameters, delta, strict=True)])
    np.testing.assert_allclose(space.measure(model), want, rtol=1e-12, atol=1e-15)
    changed = {
        "mass": {"body_mass", "body_inertia"},
        "com": {"body_ipos"},
        "friction": {"geom_friction"},
        "damping": {"dof_damping"},
        "armature": {"dof_armature"},
        "frictionloss": {"dof_frictionloss"},
        "actuator": {"actuator_gear", "actuator_gainprm", "actuator_biasprm"},
    }[family]
    for name, value in got.items():
        if family == "com" and name in ("body_mass", "body_inertia"):  # made explicit: the compiled values
            np.testing.assert_allclose(value, nominal[name], rtol=1e-12)
        elif name == "body_ipos" and family == "mass":  # the geoms' centre, computed again: rounding only
            np.testing.assert_allclose(value, nominal[name], rtol=0, atol=1e-15)
        elif name not in changed:
            np.testing.assert_array_equal(value, nominal[name], err_msg=f"{family} changed {name}")
    if family == "com":  # each centre moved along its axis only
        for p, x in zip(space.parameters, delta, strict=True):
            shift = got["body_ipos"][p.index] - nominal["body_ipos"][p.index]
            np.testing.assert_allclose(shift, p.value(float(x)) * np.asarray(p.axis), atol=1e-12)
    if family == "mass":  # the inertia scales with the mass (same shape), the centre of mass stays
        for p, x in zip(space.parameters, delta, strict=True):
            np.testing.assert_allclose(
                got["body_inertia"][p.index], nominal["body_inertia"][p.index] * (1 + x), rtol=1e-12
            )


@pytest.mark.parametrize("family", PHYSICS_FAMILIES)
def test_zero_delta_is_the_nominal_model_bit_for_bit(family):
    space = PhysicsSpace("walker2d", family, eps=0.05)
    nominal = BodyShapeSpace("walker2d", "length", 0.05).apply(np.zeros(7))
    for name, value in _fields(space.apply(np.zeros(space.dim))).items():
        np.testing.assert_array_equal(value, getattr(nominal, name), err_msg=name)


@pytest.mark.parametrize("attack", ["length,mass=0.2,com,friction,latency=2", "damping,armature,frictionloss,actuator"])
def test_a_composite_zero_delta_is_the_nominal_model_bit_for_bit(attack):
    from torchrl_abs.morphology.physics import perturbation_space

    space = perturbation_space("walker2d", attack, 0.05)
    nominal = BodyShapeSpace("walker2d", "length", 0.05).apply(np.zeros(7))
    model = space.apply(np.zeros(space.dim))
    for name in dir(nominal):  # every array of the compiled model
        value = getattr(nominal, name)
        if not name.startswith("_") and isinstance(value, np.ndarray):
            np.testing.assert_array_equal(getattr(model, name), value, err_msg=name)
    assert space.latency_steps(np.zeros(space.dim)) == 0


@pytest.mark.parametrize("family", PHYSICS_FAMILIES)
def test_the_exported_mjcf_reloads_to_the_same_fields(family, tmp_path):
    space = PhysicsSpace("walker2d", family, eps=0.1)
    delta = space.sample(1, rng=1)[0]
    model = space.apply(delta)
    path = tmp_path / "body.xml"
    path.write_text(space.to_xml(delta))
    again = mujoco.MjModel.from_xml_path(str(path))
    for name, value in _fields(model).items():
        np.testing.assert_allclose(getattr(again, name), value, rtol=1e-9, atol=1e-12, err_msg=name)


def test_a_zero_nominal_joint_parameter_uses_its_reference():
    """Gymnasium's Walker2d has no dry friction: frictionloss is reference x |delta|, both signs."""
    space = PhysicsSpace("walker2d", "frictionloss", eps=0.1)
    assert np.all(space.nominal == 0)
    model = space.apply(np.array([0.1, -0.1, 0.05, 0.0, 0.0, 0.0]))
    ref = ZERO_NOMINAL_REFERENCE["frictionloss"]
    np.testing.assert_allclose(space.measure(model), [ref * 0.1, ref * 0.1, ref * 0.05, 0, 0, 0])


def test_parameters_are_named_for_the_report():
    mass = PhysicsSpace("walker2d", "mass")
    assert mass.names[:2] == ["torso mass", "right thigh mass"] and mass.dim == 7
    friction = PhysicsSpace("walker2d", "friction")
    assert friction.names == ["floor friction", "right foot friction", "left foot friction"]
    assert PhysicsSpace("walker2d", "damping").names[0] == "thigh joint damping"
    com = PhysicsSpace("walker2d", "com")
    assert com.names[1] == "right thigh centre of mass"
    assert com.parameters[1].axis == pytest.approx((0, 0, -1))  # the thigh's far end is below the hip
    row = mass.table([0.1] + [0.0] * 6)[0]
    assert (
        row["part"] == "torso mass"
        and row["family"] == "mass"
        and row["perturbed"] == pytest.approx(row["nominal"] * 1.1)
    )


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (("walker2d", "latency", 0.1), "family must be one of"),
        (("walker2d", "mass", 0.0), "eps must be a number in"),
        (("walker2d", "mass", True), "eps must be a number in"),
        (("nope", "mass", 0.1), "robot must be one of"),
    ],
)
def test_bad_settings_are_named(args, message):
    with pytest.raises(ValueError, match=message):
        PhysicsSpace(*args)


def test_deltas_outside_the_box_are_refused():
    space = PhysicsSpace("walker2d", "mass", eps=0.05)
    with pytest.raises(ValueError, match=r"eps = 0\.05"):
        space.apply([0.06] + [0.0] * 6)
    with pytest.raises(ValueError, match=r"shape \(7,\)"):
        space.apply([0.0] * 6)


def test_a_composite_space_edits_the_shape_first_then_each_family_on_that_body():
    from torchrl_abs.morphology.physics import PerturbationSpace, perturbation_space

    space = perturbation_space("walker2d", "length,mass,friction", 0.05)
    assert isinstance(space, PerturbationSpace) and space.dim == 7 + 7 + 3
    assert space.names[1] == "right thigh length" and space.names[7] == "torso mass"
    assert space.families[:8] == ["length"] * 7 + ["mass"]
    delta = space.sample(1, rng=4)[0]
    shape, mass, friction = space.split(delta)
    shaped = BodyShapeSpace("walker2d", "length", 0.05).build(shape)
    model = space.apply(delta)
    np.testing.assert_array_equal(model.geom_size, shaped.model.geom_size)  # the shape's own edit
    masses = PhysicsSpace("walker2d", "mass", 0.05)
    for p, x in zip(masses.parameters, mass, strict=True):  # x (1 + delta) of the longer part's own mass
        assert model.body_mass[p.index] == pytest.approx(shaped.model.body_mass[p.index] * (1 + x), rel=1e-12)
    np.testing.assert_allclose(
        PhysicsSpace("walker2d", "friction", 0.05).measure(model),
        [p.value(x) for p, x in zip(PhysicsSpace("walker2d", "friction", 0.05).parameters, friction, strict=True)],
    )
    rows = space.table(delta)
    assert [r["family"] for r in rows[6:9]] == ["length", "mass", "mass"] and rows[7]["part"] == "torso mass"
    assert perturbation_space("walker2d", "length", 0.05).__class__ is BodyShapeSpace
    assert perturbation_space("walker2d", "mass", 0.05).__class__ is PhysicsSpace


@pytest.mark.parametrize(
    ("attack", "message"),
    [
        ("length,latency", "latency names its largest delay"),
        ("length,gravity", "attack must be names of"),
        ("mass,mass", "each family once"),
        ("length,thickness", "one shape kind"),
    ],
)
def test_composite_names_are_checked(attack, message):
    from torchrl_abs.morphology.physics import perturbation_space

    with pytest.raises(ValueError, match=message):
        perturbation_space("walker2d", attack, 0.05)


def test_an_attack_searches_a_physics_family_and_a_composite(tmp_path):
    """The attack runs on any attack name: its table and exported body carry the families."""
    import mujoco as mj

    from torchrl_abs.attack import AttackConfig, run_attack

    tiny = dict(generations=1, episodes=2, repeats=1, pop_size=4, max_episode_steps=60, render=False, select_top=0)
    result = run_attack(AttackConfig(attack="mass", eps=0.2, **tiny), out=tmp_path / "mass")
    assert result.attack == "mass" and len(result.delta_best) == 7
    table = (tmp_path / "mass" / "table.md").read_text()
    assert "| torso mass |" in table
    composite = run_attack(AttackConfig(attack="length,actuator", eps=0.05, **tiny), out=tmp_path / "both")
    assert len(composite.delta_best) == 7 + 6
    exported = mj.MjModel.from_xml_path(str(tmp_path / "both" / "adversarial_body.xml"))
    space = PhysicsSpace("walker2d", "actuator", 0.05)
    want = [p.value(x) for p, x in zip(space.parameters, composite.delta_best[7:], strict=True)]
    np.testing.assert_allclose(space.measure(exported), want, rtol=1e-12)
    assert "| thigh joint strength |" in (tmp_path / "both" / "table.md").read_text()


def test_a_software_pd_robots_actuator_family_is_its_kp_and_kd(unitree_root):
    """On the Unitree H1 (its task computes PD torques), actuator delta = the task's kp and kd x
    (1 + delta): the episode of the edited model is the one of the nominal model with those gains."""
    import torch

    from torchrl_abs.envs import MultiBodyEnv
    from torchrl_abs.policies.adapters import load_torchscript
    from torchrl_abs.robots import get_task
    from torchrl_abs.robots.unitree import register_unitree, unitree_paths

    register_unitree(unitree_root, "h1")
    space = PhysicsSpace("h1", "actuator", 0.2)
    assert space.names[0].endswith("PD gains")
    delta = np.random.default_rng(3).uniform(-0.2, 0.2, space.dim)
    task = get_task("h1")
    gains = dict(
        kp=tuple(np.float32(task.kp) * np.float32(1 + delta)), kd=tuple(np.float32(task.kd) * np.float32(1 + delta))
    )
    policy = load_torchscript(unitree_paths(unitree_root, "h1")["policy"], exact=True)
    returns = []
    runs = [(delta, {}), (np.zeros(space.dim), gains), (np.zeros(space.dim), {})]  # the last: nominal
    for body, overrides in runs:
        env = MultiBodyEnv("h1", 1, attack="actuator", eps=0.2, reset_noise_scale=0.0, **overrides)
        body = torch.as_tensor(body)[None]
        policy.reset(torch.arange(1), 1)
        td, total = env.reset(env.reset_with_delta(body)), 0.0
        for _ in range(60):
            td["action"] = policy.actions(td["observation"], None)
            td = env.step(td)
            total += float(td["next", "reward"])
            td = td["next"]
        returns.append(total)
    assert returns[0] == pytest.approx(returns[1], rel=1e-4, abs=1e-5)
    assert returns[0] != pytest.approx(returns[2], rel=1e-3)  # the gains change the episode
    nominal = PhysicsSpace("h1", "actuator", 0.2).apply(np.zeros(space.dim))
    edited = space.apply(delta)
    np.testing.assert_allclose(edited.actuator_gear[:, 0], nominal.actuator_gear[:, 0] * (1 + delta))
