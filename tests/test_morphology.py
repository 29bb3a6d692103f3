"""Body-shape model: delta -> edited MjSpec -> compiled MjModel, checked against MuJoCo itself."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from torchrl_abs import ATTACKS, BodyShapeSpace, Robot, body_model, get_robot, register_robot, robot_names
from torchrl_abs.morphology.geometry import closest_point_on_segment, lowest_point
from torchrl_abs.robots import simulated_robots

ROBOTS = simulated_robots()  # every robot the package ships
GEOMETRY_FIELDS = [
    "geom_size",
    "geom_pos",
    "geom_quat",
    "geom_rbound",
    "body_pos",
    "body_quat",
    "body_mass",
    "body_inertia",
    "body_ipos",
    "body_iquat",
    "jnt_pos",
    "jnt_axis",
    "jnt_range",
    "qpos0",
    "site_pos",
]


def _unmodified(robot: str) -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_path(get_robot(robot).resolve_xml_path())


def _kinematics(model: mujoco.MjModel) -> mujoco.MjData:
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    return data


@pytest.mark.parametrize("robot", ROBOTS)
@pytest.mark.parametrize("attack", ATTACKS)
def test_zero_delta_equals_unmodified_xml(robot, attack):
    space = BodyShapeSpace(robot, attack, eps=0.1)
    model = space.apply(np.zeros(space.dim))
    reference = _unmodified(robot)
    for field in GEOMETRY_FIELDS:
        np.testing.assert_array_equal(getattr(model, field), getattr(reference, field), err_msg=field)


@pytest.mark.parametrize("robot", ROBOTS)
@pytest.mark.parametrize("attack", ATTACKS)
def test_sizes_are_exactly_scaled(robot, attack):
    space = BodyShapeSpace(robot, attack, eps=0.1)
    rng = np.random.default_rng(0)
    reference = _unmodified(robot)
    for delta in space.sample(3, rng):
        model = space.apply(delta)
        np.testing.assert_allclose(space.measure(model), (1 + delta) * space.nominal, rtol=1e-12, atol=0)
        touched = {p.geom_id for p in space.parts}
        for g in range(model.ngeom):
            if g in touched:
                continue
            np.testing.assert_array_equal(model.geom_size[g], reference.geom_size[g])
        if attack == "length":  # radii untouched
            np.testing.assert_array_equal(model.geom_size[:, 0], reference.geom_size[:, 0])
        if attack == "thickness":  # lengths untouched
            np.testing.assert_array_equal(model.geom_size[:, 1], reference.geom_size[:, 1])


def test_parts_follow_the_paper_tables():
    assert BodyShapeSpace("walker2d", "length").names == [
        "torso",
        "right thigh",
        "right leg",
        "right foot",
        "left thigh",
        "left leg",
        "left foot",
    ]
    ant_len, ant_thick = BodyShapeSpace("ant", "length"), BodyShapeSpace("ant", "thickness")
    assert (ant_len.dim, ant_thick.dim) == (12, 13)  # the torso is a sphere: thickness only
    assert ant_thick.names[0] == "torso" and ant_len.names[-1] == "right back foot"
    hum_len, hum_thick = BodyShapeSpace("humanoid", "length"), BodyShapeSpace("humanoid", "thickness")
    assert (hum_len.dim, hum_thick.dim) == (12, 17)
    assert {"head", "right foot", "left hand"} <= set(hum_thick.names) - set(hum_len.names)
    both = BodyShapeSpace("walker2d", "both")
    assert both.dim == 14 and both.names[0] == "torso length" and both.names[7] == "torso thickness"


def _segment_world(model, data, geom_id):
    center, axis = data.geom_xpos[geom_id], data.geom_xmat[geom_id].reshape(3, 3)[:, 2]
    half = model.geom_size[geom_id, 1]
    return center - half * axis, center + half * axis


def _joint_offsets(space: BodyShapeSpace, model: mujoco.MjModel) -> dict[int, np.ndarray]:
    """Per rotational joint of a child body: its anchor minus the nearest point of the nearest
    length segment of the parent body, in the parent's frame (world positions from mj_kinematics)."""
    data = _kinematics(model)
    out = {}
    length_geoms = [p.geom_id for p in space.body.length_parts]
    for j in range(model.njnt):
        if int(model.jnt_type[j]) not in (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_BALL)):
            continue
        parent = model.body_parentid[model.jnt_bodyid[j]]
        candidates = [g for g in length_geoms if model.geom_bodyid[g] == parent]
        if not candidates:
            continue
        anchor = data.xanchor[j]
        best = min(
            (closest_point_on_segment(anchor, *_segment_world(model, data, g)) for g in candidates),
            key=lambda p: np.linalg.norm(anchor - p),
        )
        out[j] = data.xmat[parent].reshape(3, 3).T @ (anchor - best)
    return out


@pytest.mark.parametrize("robot", ROBOTS)
def test_joints_stay_attached_after_length_change(robot):
    space = BodyShapeSpace(robot, "length", eps=0.1)
    nominal = _joint_offsets(space, space.body.model)
    assert nominal, "the robot has joints hanging off length parts"
    for delta in space.sample(3, np.random.default_rng(1)):
        perturbed = _joint_offsets(space, space.apply(delta))
        assert perturbed.keys() == nominal.keys()
        for j in nominal:
            np.testing.assert_allclose(perturbed[j], nominal[j], atol=1e-12)


def test_length_moves_the_far_end_only():
    space = BodyShapeSpace("walker2d", "length", eps=0.1)
    delta = np.zeros(7)
    delta[1] = 0.1  # right thigh
    model, reference = space.apply(delta), space.body.model
    d, d0 = _kinematics(model), _kinematics(reference)
    hip = model.joint("thigh_joint").id
    knee = model.joint("leg_joint").id
    # hip stays at the torso's bottom end; the knee moves down by 10% of the 0.45 m thigh,
    # before the root shift that keeps the feet on the floor raises everything by 0.045 m.
    rise = d.xpos[1, 2] - d0.xpos[1, 2]
    np.testing.assert_allclose(rise, 0.045, atol=1e-12)
    np.testing.assert_allclose(d.xanchor[hip] - d0.xanchor[hip], [0, 0, rise], atol=1e-12)
    np.testing.assert_allclose(d.xanchor[knee] - d0.xanchor[knee], [0, 0, rise - 0.045], atol=1e-12)
    left_knee = model.joint("leg_left_joint").id
    np.testing.assert_allclose(d.xanchor[left_knee] - d0.xanchor[left_knee], [0, 0, rise], atol=1e-12)


def _geom_volume(model, g):
    r, h = model.geom_size[g, 0], model.geom_size[g, 1]
    gtype = int(model.geom_type[g])
    if gtype == mujoco.mjtGeom.mjGEOM_SPHERE:
        return 4 / 3 * np.pi * r**3
    if gtype == mujoco.mjtGeom.mjGEOM_CAPSULE:
        return np.pi * r**2 * 2 * h + 4 / 3 * np.pi * r**3
    if gtype == mujoco.mjtGeom.mjGEOM_CYLINDER:
        return np.pi * r**2 * 2 * h
    raise AssertionError(gtype)


@pytest.mark.parametrize("robot", ["walker2d", "ant", "humanoid"])
@pytest.mark.parametrize("attack", ["length", "thickness"])
def test_mass_is_density_times_volume(robot, attack):
    density = {"walker2d": 1000.0, "ant": 5.0, "humanoid": 1000.0}[robot]
    space = BodyShapeSpace(robot, attack, eps=0.1)
    model = space.apply(space.sample(1, np.random.default_rng(2))[0])
    expected = np.zeros(model.nbody)
    for g in range(model.ngeom):
        if model.geom_bodyid[g] != 0:
            expected[model.geom_bodyid[g]] += density * _geom_volume(model, g)
    np.testing.assert_allclose(model.body_mass, expected, rtol=1e-10)


def test_thicker_and_longer_legs_are_heavier():
    thick = BodyShapeSpace("walker2d", "thickness", eps=0.1)
    length = BodyShapeSpace("walker2d", "length", eps=0.1)
    ref = thick.body.model
    leg = ref.body("leg").id
    i = thick.names.index("right leg")
    for sign in (1, -1):
        delta = np.zeros(7)
        delta[i] = 0.1 * sign
        m_thick, m_long = thick.apply(delta), length.apply(delta)
        assert np.sign(m_thick.body_mass[leg] - ref.body_mass[leg]) == sign
        assert np.sign(m_long.body_mass[leg] - ref.body_mass[leg]) == sign
        g = ref.geom("leg_geom").id
        ratio = _geom_volume(m_long, g) / _geom_volume(ref, g)
        np.testing.assert_allclose(m_long.body_mass[leg] / ref.body_mass[leg], ratio, rtol=1e-12)
        assert m_thick.body_inertia[leg, 0] != ref.body_inertia[leg, 0]


@pytest.mark.parametrize("robot", ROBOTS)
@pytest.mark.parametrize("attack", ATTACKS)
def test_initial_clearance_is_kept(robot, attack):
    space = BodyShapeSpace(robot, attack, eps=0.1)
    nominal = lowest_point(space.body.model, _kinematics(space.body.model))
    assert nominal >= -1e-9
    for delta in space.sample(4, np.random.default_rng(3)):
        model = space.apply(delta)
        np.testing.assert_allclose(lowest_point(model, _kinematics(model)), nominal, atol=1e-12)


def test_clearance_can_be_turned_off():
    space = BodyShapeSpace("walker2d", "length", eps=0.1, keep_clearance=False)
    model = space.apply(np.full(7, 0.1))  # every part 10% longer: the feet go into the floor
    assert lowest_point(model, _kinematics(model)) < space.body.nominal_clearance - 0.05


def test_walker2d_rootz_keeps_meaning_absolute_height():
    space = BodyShapeSpace("walker2d", "length", eps=0.1)
    built = space.build(np.full(7, 0.1))
    model = built.model
    data = _kinematics(model)
    rootz = model.joint("rootz")
    assert built.root_shift > 0.1
    np.testing.assert_allclose(model.qpos0[rootz.qposadr[0]], data.xpos[model.body("torso").id, 2], atol=1e-12)


@pytest.mark.parametrize("robot", ROBOTS)
def test_exported_xml_reloads_bit_for_bit(robot, tmp_path):
    space = BodyShapeSpace(robot, "both", eps=0.1)
    delta = space.sample(1, np.random.default_rng(4))[0]
    model = space.apply(delta)
    path = space.write_xml(delta, tmp_path / "body.xml")
    reloaded = mujoco.MjModel.from_xml_path(str(path))
    for field in GEOMETRY_FIELDS:
        np.testing.assert_array_equal(getattr(reloaded, field), getattr(model, field), err_msg=field)


@pytest.mark.parametrize(
    ("gym_id", "robot"), [("Walker2d-v5", "walker2d"), ("Ant-v5", "ant"), ("Humanoid-v5", "humanoid")]
)
def test_gymnasium_loads_the_exported_body(gym_id, robot, tmp_path):
    gymnasium = pytest.importorskip("gymnasium")
    space = BodyShapeSpace(robot, "length", eps=0.05)
    delta = space.sample(1, np.random.default_rng(5))[0]
    path = space.write_xml(delta, tmp_path / "body.xml")
    env = gymnasium.make(gym_id, xml_file=str(path))
    try:
        env.reset(seed=0)
        gym_model = env.unwrapped.model
        ours = space.apply(delta)
        for field in GEOMETRY_FIELDS:
            np.testing.assert_array_equal(getattr(gym_model, field), getattr(ours, field), err_msg=field)
    finally:
        env.close()


def test_perturbations_never_accumulate():
    space = BodyShapeSpace("walker2d", "length", eps=0.1)
    delta = np.full(7, 0.1)
    first = space.measure(space.apply(delta))
    for _ in range(3):
        space.apply(delta)
    np.testing.assert_array_equal(space.measure(space.apply(delta)), first)
    np.testing.assert_array_equal(space.measure(space.apply(np.zeros(7))), space.nominal)


def test_sample_is_in_the_box_and_seeded():
    space = BodyShapeSpace("ant", "length", eps=0.05)
    a, b = space.sample(100, 7), space.sample(100, 7)
    np.testing.assert_array_equal(a, b)
    assert a.shape == (100, 12) and np.abs(a).max() <= 0.05
    space.validate(a, batch=True)


def test_table_rows():
    space = BodyShapeSpace("walker2d", "length", eps=0.05)
    rows = space.table(np.linspace(-0.05, 0.05, 7))
    assert rows[0]["part"] == "torso" and rows[0]["delta_percent"] == pytest.approx(-5.0)
    assert rows[-1]["perturbed"] == pytest.approx(0.2 * 1.05)


# ---------------------------------------------------------------------- errors
@pytest.mark.parametrize(
    ("delta", "match"),
    [
        (np.zeros(6), r"delta must have shape \(7,\)"),
        (np.zeros((2, 7)), r"delta must have shape \(7,\)"),
        (np.r_[np.nan, np.zeros(6)], "finite"),
        (np.r_[np.inf, np.zeros(6)], "finite"),
        (np.r_[-1.0, np.zeros(6)], "> -1"),
        (np.r_[0.06, np.zeros(6)], r"eps = 0.05"),
        ("abc", "array of numbers"),
    ],
)
def test_bad_delta_is_rejected(delta, match):
    space = BodyShapeSpace("walker2d", "length", eps=0.05)
    with pytest.raises(ValueError, match=match):
        space.apply(delta)


def test_minus_one_is_rejected_even_with_large_eps():
    space = BodyShapeSpace("walker2d", "length", eps=0.99)
    with pytest.raises(ValueError, match="> -1"):
        space.validate(np.r_[-1.5, np.zeros(6)])


def test_batch_shape_is_checked():
    space = BodyShapeSpace("walker2d", "length", eps=0.05)
    with pytest.raises(ValueError, match=r"\(N, 7\)"):
        space.validate(np.zeros(7), batch=True)


@pytest.mark.parametrize("eps", [0, -0.1, 1.0, 2, float("nan"), "0.1", True])
def test_bad_eps_is_rejected(eps):
    with pytest.raises(ValueError, match=r"eps must be a number in \(0, 1\)"):
        BodyShapeSpace("walker2d", "length", eps=eps)


def test_unknown_robot_and_attack_are_rejected():
    with pytest.raises(ValueError, match=r"robot must be one of \['walker2d', 'ant', 'humanoid', 'dmc-walker'"):
        BodyShapeSpace("quadcopter")
    with pytest.raises(ValueError, match=r"attack must be one of \['length', 'thickness', 'both'\]"):
        BodyShapeSpace("walker2d", attack="mass")


def test_register_a_new_robot_by_naming_its_mjcf(tmp_path):
    xml = """
    <mujoco>
      <worldbody>
        <geom name="floor" type="plane" size="5 5 .1"/>
        <body name="pole" pos="0 0 0.1">
          <joint name="slide" type="slide" axis="1 0 0"/>
          <geom name="base" type="sphere" size="0.1"/>
          <body name="arm" pos="0 0 0.1">
            <joint name="hinge" type="hinge" axis="0 1 0"/>
            <geom name="arm_geom" type="cylinder" fromto="0 0 0 0 0 0.5" size="0.02"/>
            <site name="tip" pos="0 0 0.5"/>
          </body>
        </body>
      </worldbody>
    </mujoco>"""
    path = tmp_path / "toy.xml"
    path.write_text(xml)
    robot = register_robot(Robot(name="toy-test", xml_path=str(path), part_names={"arm_geom": "arm"}))
    assert "toy-test" in robot_names()
    with pytest.raises(ValueError, match="already registered"):
        register_robot(robot)
    space = BodyShapeSpace("toy-test", "length", eps=0.2)
    assert space.names == ["arm"] and space.nominal == pytest.approx([0.5])
    model = space.apply([0.2])
    data = _kinematics(model)
    np.testing.assert_allclose(data.site_xpos[model.site("tip").id, 2], 0.2 + 0.6, atol=1e-12)
    assert BodyShapeSpace("toy-test", "thickness", eps=0.2).names == ["base", "arm"]
    assert body_model("toy-test").nominal_clearance == pytest.approx(0.0)


def test_robot_without_parts_is_rejected(tmp_path):
    path = tmp_path / "boxes.xml"
    path.write_text(
        '<mujoco><worldbody><body><joint type="free"/><geom type="box" size=".1 .1 .1"/></body></worldbody></mujoco>'
    )
    with pytest.raises(ValueError, match="no capsule, cylinder or sphere part"):  # refused at registration
        register_robot(Robot(name="boxes-test", xml_path=str(path)), overwrite=True)
    register_robot(Robot(name="boxes-test", xml_path=str(path)), overwrite=True, validate=False)
    with pytest.raises(ValueError, match="no capsule, cylinder or sphere part"):  # and where it is used
        BodyShapeSpace("boxes-test")


def test_missing_mjcf_is_reported(tmp_path):
    with pytest.raises(ValueError, match=r"MJCF file of robot 'missing-test' not found: .*nope\.xml"):
        register_robot(Robot(name="missing-test", xml_path=str(tmp_path / "nope.xml")), overwrite=True)
    register_robot(Robot(name="missing-test", xml_path=str(tmp_path / "nope.xml")), overwrite=True, validate=False)
    with pytest.raises(FileNotFoundError, match=r"nope\.xml"):
        BodyShapeSpace("missing-test")


def test_healthy_window_is_fixed_by_default_and_can_follow_the_body():
    built = BodyShapeSpace("walker2d", "length", eps=0.1).build(np.full(7, 0.1))
    assert built.healthy_z_range((0.8, 2.0)) == (0.8, 2.0)
    lo, hi = built.healthy_z_range((0.8, 2.0), follow_body=True)
    assert lo == pytest.approx(0.8 + built.root_shift) and hi == pytest.approx(2.0 + built.root_shift)
