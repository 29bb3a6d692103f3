"""The mesh-link body model (torchrl_abs.morphology.links): chains stay connected, meshes scale only
where asked, and the mass/inertia rule matches MuJoCo's own inertia of the scaled mesh."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from torchrl_abs.morphology import BodyShapeSpace
from torchrl_abs.morphology.base import clearance
from torchrl_abs.morphology.links import LinkBodyModel, scale_inertial
from torchrl_abs.robots import Link, Robot

# an irregular convex solid (its inertia is not diagonal in the mesh frame)
_VERTS = (
    "0 0 0  0.06 0.01 0  0.01 0.05 0.005  0.05 0.04 -0.01  0 0.01 -0.3  0.07 0 -0.32  0.02 0.06 -0.28  0.05 0.05 -0.31"
)

# a two-legged toy robot of mesh links: each thigh uses the same mesh (visual and collision)
_TOY = f"""
<mujoco model="toy">
  <asset><mesh name="leg" vertex="{_VERTS}"/></asset>
  <worldbody>
    <geom name="floor" type="plane" size="5 5 .1"/>
    <body name="pelvis" pos="0 0 1">
      <freejoint/>
      <inertial pos="0 0 0" mass="5" diaginertia="0.1 0.1 0.1"/>
      <geom type="box" size=".1 .15 .05" contype="0" conaffinity="0"/>
      <body name="l_thigh" pos="0 .1 -.05">
        <joint name="l_hip" axis="0 1 0"/>
        <inertial pos="0.03 0.02 -0.15" quat="0.98 0.1 0.05 0.1" mass="2" diaginertia="0.02 0.018 0.004"/>
        <geom type="mesh" mesh="leg" contype="0" conaffinity="0" group="1"/>
        <geom type="mesh" mesh="leg"/>
        <site name="l_mid" pos="0 0 -0.15"/>
        <body name="l_shin" pos="0 0 -0.3">
          <joint name="l_knee" axis="0 1 0"/>
          <inertial pos="0 0 -0.15" mass="1" diaginertia="0.01 0.01 0.001"/>
          <geom type="box" size=".03 .03 .15" pos="0 0 -.15"/>
        </body>
      </body>
      <body name="r_thigh" pos="0 -.1 -.05">
        <joint name="r_hip" axis="0 1 0"/>
        <inertial pos="0.03 0.02 -0.15" mass="2" diaginertia="0.02 0.018 0.004"/>
        <geom type="mesh" mesh="leg"/>
        <body name="r_shin" pos="0 0 -0.3">
          <joint name="r_knee" axis="0 1 0"/>
          <inertial pos="0 0 -0.15" mass="1" diaginertia="0.01 0.01 0.001"/>
          <geom type="box" size=".03 .03 .15" pos="0 0 -.15"/>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator><motor joint="l_hip"/><motor joint="l_knee"/><motor joint="r_hip"/><motor joint="r_knee"/></actuator>
</mujoco>
"""

LINKS = (
    Link("l_thigh", "left thigh"),
    Link("l_shin", "left shin", length=False, axis="z"),
    Link("r_thigh", "right thigh"),
    Link("r_shin", "right shin", length=False, axis="z"),
)


@pytest.fixture
def toy(tmp_path):
    path = tmp_path / "toy.xml"
    path.write_text(_TOY)
    return Robot(name="toy-links", xml_path=str(path), links=LINKS)


def _full(model, b):
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, model.body_iquat[b])
    R = R.reshape(3, 3)
    return R @ np.diag(model.body_inertia[b]) @ R.T


def _joint_world(model, joint):
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    mujoco.mj_comPos(model, data)
    return data.xanchor[model.joint(joint).id].copy()


def test_parts_lengths_and_thickness(toy):
    body = LinkBodyModel(toy)
    assert [p.name for p in body.parts] == ["left thigh", "left shin", "right thigh", "right shin"]
    assert [p.name for p in body.length_parts] == ["left thigh", "right thigh"]
    assert [p.length for p in body.length_parts] == pytest.approx([0.3, 0.3])
    verts = np.array(_VERTS.split(), float).reshape(-1, 3)
    assert body.parts[0].thickness == pytest.approx(np.max(np.linalg.norm(verts[:, :2], axis=1)))
    assert body.parts[0].geom_ids == (2, 3)  # visual and collision mesh (0 is the floor, 1 the pelvis)


def test_zero_delta_is_the_nominal_model(toy):
    body = LinkBodyModel(toy)
    built = body.build(np.zeros(2), np.zeros(4))
    ref = mujoco.MjModel.from_xml_path(toy.xml_path)
    assert built.root_shift == 0.0
    for f in ("body_pos", "body_mass", "body_inertia", "body_ipos", "geom_pos", "geom_size"):
        np.testing.assert_array_equal(getattr(built.model, f), getattr(ref, f), err_msg=f)
    # the shared mesh: a copy for the left thigh, the original for the right, with the same vertices
    m = built.model
    assert m.nmesh == 2 and len({m.geom_dataid[g] for g in (2, 3, 5)}) == 2
    for g in (2, 5):
        k = m.geom_dataid[g]
        np.testing.assert_array_equal(
            m.mesh_vert[m.mesh_vertadr[k] : m.mesh_vertadr[k] + m.mesh_vertnum[k]], ref.mesh_vert[: ref.mesh_vertnum[0]]
        )


def test_every_body_has_the_same_data_layout(toy):
    """mujoco.batch takes one model per world only if all give mjData the same layout."""
    import mujoco.batch

    body = LinkBodyModel(toy)
    rng = np.random.default_rng(0)
    models = [body.build(rng.uniform(-0.1, 0.1, 2), rng.uniform(-0.1, 0.1, 4)).model for _ in range(3)]
    datas = [mujoco.MjData(m) for m in models]
    fields = [f for f in dir(datas[0]) if isinstance(getattr(datas[0], f, None), np.ndarray)]
    assert fields and all(getattr(d, f).shape == getattr(datas[0], f).shape for d in datas for f in fields)
    assert len({m.body_pos.tobytes() for m in models}) == 3  # three different bodies ...
    batch = mujoco.batch.Batch(body.model, 3, nthread=1)
    batch.set_models(models)
    batch.reset()  # each world from its own model's initial state
    batch.step(nstep=2)
    for i, (m, d) in enumerate(zip(models, datas, strict=True)):  # ... each stepped as its own model steps it
        mujoco.mj_step(m, d, nstep=2)
        np.testing.assert_array_equal(batch.get_data(i).qpos, d.qpos)
        np.testing.assert_array_equal(batch.get_data(i).qvel, d.qvel)


def test_length_moves_the_chain_and_scales_only_that_link(toy):
    body = LinkBodyModel(toy)
    ref = body.model
    built = body.build(np.array([0.1, 0.0]), None, keep_clearance=False)
    m = built.model
    hip, knee = _joint_world(m, "l_hip"), _joint_world(m, "l_knee")
    assert np.linalg.norm(knee - hip) == pytest.approx(0.33)  # the chain stays connected at the new length
    assert body.measure(m)[0] == pytest.approx([0.33, 0.3])
    np.testing.assert_allclose(m.site_pos[0], [0, 0, -0.165])  # a site halfway moves with the link
    # the left thigh's meshes (visual and collision) share its scaled mesh; the right thigh's is untouched
    left, right = m.geom_dataid[2], m.geom_dataid[5]
    assert m.geom_dataid[3] == left and left != right
    np.testing.assert_array_equal(
        m.mesh_vert[m.mesh_vertadr[right] : m.mesh_vertadr[right] + m.mesh_vertnum[right]],
        ref.mesh_vert[ref.mesh_vertadr[0] : ref.mesh_vertadr[0] + ref.mesh_vertnum[0]],
    )
    for name in ("r_thigh", "r_shin", "pelvis", "l_shin"):
        b = m.body(name).id
        assert m.body_mass[b] == ref.body_mass[b] and np.array_equal(m.body_ipos[b], ref.body_ipos[b]), name
    b = m.body("l_thigh").id
    assert m.body_mass[b] == pytest.approx(2 * 1.1)
    np.testing.assert_allclose(m.body_ipos[b], [0.03, 0.02, -0.165])


def test_thickness_scales_across_the_axis_only(toy):
    body = LinkBodyModel(toy)
    built = body.build(None, np.array([0.0, 0.1, 0.0, 0.0]), keep_clearance=False)
    m, ref = built.model, body.model
    b = m.body("l_shin").id
    np.testing.assert_allclose(m.geom_size[m.body_geomadr[b]], [0.033, 0.033, 0.15])
    assert m.body_mass[b] == pytest.approx(1.21)
    assert body.measure(m)[1] == pytest.approx(np.array([p.thickness for p in body.parts]) * [1, 1.1, 1, 1])
    np.testing.assert_array_equal(m.body_pos, ref.body_pos)  # nothing moves along the axis


def test_feet_keep_their_clearance(toy):
    body = LinkBodyModel(toy)
    for d in ([0.1, 0.1], [-0.1, 0.05]):
        built = body.build(np.array(d), None)
        assert built.root_shift == pytest.approx(0.3 * max(d), abs=1e-9)  # the longer leg's foot, raised
        assert clearance(built.model) == pytest.approx(body.nominal_clearance, abs=1e-12)


def test_inertia_rule_matches_mujoco_mesh_inertia():
    """A mesh compiled with inertia from its geometry, then with the mesh scaled: MuJoCo's mass,
    centre of mass and inertia of the scaled mesh are the rule applied to the nominal ones."""
    S = np.array([1.07, 0.95, 0.91])
    anchor = np.array([0.01, -0.02, 0.03])

    def compile_(scale, pos):
        xml = f"""<mujoco><asset><mesh name="m" vertex="{_VERTS}" scale="{" ".join(map(str, scale))}"/></asset>
        <worldbody><body name="b"><joint axis="0 1 0"/><geom type="mesh" mesh="m" pos="{" ".join(map(str, pos))}"/>
        </body></worldbody></mujoco>"""
        return mujoco.MjModel.from_xml_string(xml)

    nominal, scaled = compile_(np.ones(3), np.zeros(3)), compile_(S, anchor + S * (0 - anchor))
    mass, ipos, iquat, inertia = scale_inertial(
        nominal.body_mass[1], nominal.body_ipos[1], nominal.body_iquat[1], nominal.body_inertia[1], anchor, S
    )
    assert mass == pytest.approx(scaled.body_mass[1], rel=1e-10)
    np.testing.assert_allclose(ipos, scaled.body_ipos[1], rtol=0, atol=1e-12)
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, iquat)
    R = R.reshape(3, 3)
    np.testing.assert_allclose(R @ np.diag(inertia) @ R.T, _full(scaled, 1), rtol=0, atol=1e-9 * np.max(inertia))
    assert not np.allclose(_full(nominal, 1), _full(scaled, 1), rtol=1e-3)  # the scale changed it


def test_explicit_inertial_follows_the_rule(toy):
    body = LinkBodyModel(toy)
    built = body.build(np.array([0.05, 0]), np.array([-0.04, 0, 0, 0]), keep_clearance=False)
    b = body.model.body("l_thigh").id
    ref = body.model
    mass, ipos, iquat, inertia = scale_inertial(
        ref.body_mass[b], ref.body_ipos[b], ref.body_iquat[b], ref.body_inertia[b], np.zeros(3), [0.96, 0.96, 1.05]
    )
    m = built.model
    assert m.body_mass[b] == pytest.approx(mass) and mass == pytest.approx(2 * 0.96**2 * 1.05)
    np.testing.assert_allclose(m.body_ipos[b], ipos, atol=1e-15)
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, iquat)
    np.testing.assert_allclose(_full(m, b), R.reshape(3, 3) @ np.diag(inertia) @ R.reshape(3, 3).T, atol=1e-12)


def test_body_shape_space_over_links(toy):
    space = BodyShapeSpace(toy, "both", eps=0.05)
    parts = ("left thigh", "left shin", "right thigh", "right shin")
    assert space.names == ["left thigh length", "right thigh length"] + [f"{p} thickness" for p in parts]
    model = space.apply(np.full(space.dim, 0.05))
    assert space.measure(model) == pytest.approx(space.nominal * 1.05)


@pytest.mark.parametrize(
    "links, message",
    [
        ((Link("nope", "x"),), "links name bodies the MJCF does not have: \\['nope'\\]"),
        ((Link("pelvis", "pelvis"),), "the link has 2 children"),
        ((Link("l_shin", "shin"),), "a length needs the child body"),
        ((Link("l_shin", "shin", length=False),), "the thickness needs an axis"),
    ],
)
def test_link_errors_name_the_link(toy, links, message):
    with pytest.raises(ValueError, match=message):
        LinkBodyModel(Robot(name="toy-links", xml_path=toy.xml_path, links=links))


def _tilted(tmp_path, extra=""):
    """The toy with its left knee 0.1 m ahead of the hip: the left thigh's axis is tilted in its frame."""
    xml = _TOY.replace('<body name="l_shin" pos="0 0 -0.3">', f'{extra}<body name="l_shin" pos="0.1 0 -0.3">')
    path = tmp_path / "tilted.xml"
    path.write_text(xml)
    return Robot(name="toy-tilted", xml_path=str(path), links=LINKS)


def test_a_tilted_link_scales_along_its_own_axis(tmp_path):
    """The G1's thigh case: length along the hip-to-knee direction, thickness across it, the meshes'
    vertices under the same affine map, and every body in the same layout for mujoco.batch."""
    import mujoco.batch

    body = LinkBodyModel(_tilted(tmp_path))
    ref = body.model
    L = np.hypot(0.1, 0.3)
    u = np.array([0.1, 0.0, -0.3]) / L
    assert body.length_parts[0].length == pytest.approx(L)
    s_a, s_t = 1.08, 0.95
    built = body.build(np.array([s_a - 1, 0.0]), np.array([s_t - 1, 0.0, 0.0, 0.0]), keep_clearance=False)
    m = built.model
    S = s_t * np.eye(3) + (s_a - s_t) * np.outer(u, u)
    hip, knee = _joint_world(m, "l_hip"), _joint_world(m, "l_knee")
    assert np.linalg.norm(knee - hip) == pytest.approx(s_a * L)
    np.testing.assert_allclose((knee - hip) / np.linalg.norm(knee - hip), u, atol=1e-12)  # the same direction
    np.testing.assert_allclose(m.site_pos[0], S @ np.array([0, 0, -0.15]), atol=1e-12)
    lengths, thick = body.measure(m)
    assert lengths[0] == pytest.approx(s_a * L) and thick[0] == pytest.approx(s_t * body.parts[0].thickness)
    b = m.body("l_thigh").id
    # the mesh: MuJoCo's compiled vertices (in the body's frame) are the map of the nominal ones
    from torchrl_abs.morphology.links import _mesh_points

    for g in (2, 3):
        np.testing.assert_allclose(_mesh_points(m, g), _mesh_points(ref, g) @ S.T, atol=1e-6)  # float32 vertices
    mass, ipos, iquat, inertia = scale_inertial(
        ref.body_mass[b], ref.body_ipos[b], ref.body_iquat[b], ref.body_inertia[b], np.zeros(3), S
    )
    assert m.body_mass[b] == pytest.approx(2 * s_a * s_t**2) and mass == pytest.approx(m.body_mass[b])
    np.testing.assert_allclose(m.body_ipos[b], ipos, atol=1e-15)
    np.testing.assert_allclose(ipos, S @ ref.body_ipos[b], atol=1e-15)
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, iquat)
    np.testing.assert_allclose(_full(m, b), R.reshape(3, 3) @ np.diag(inertia) @ R.reshape(3, 3).T, atol=1e-12)
    for f in ("nbvh", "nbvhstatic", "nmeshvert", "nmeshface", "nmeshgraph"):
        assert getattr(m, f) == getattr(ref, f), f
    batch = mujoco.batch.Batch(ref, 2, nthread=1)
    batch.set_models([ref, m])
    batch.step(nstep=2)
    # zero delta: the MJCF as MuJoCo compiles it
    plain = mujoco.MjModel.from_xml_path(body.xml_path)
    for f in ("body_pos", "body_mass", "body_inertia", "geom_pos", "geom_quat"):
        np.testing.assert_array_equal(getattr(body.build(np.zeros(2), np.zeros(4)).model, f), getattr(plain, f))


def test_the_general_inertia_rule_matches_mujoco_mesh_inertia():
    """scale_inertial with a full S (a tilted axis) against MuJoCo's inertia of the mapped mesh."""
    u = np.array([0.3, -0.2, -0.9])
    u /= np.linalg.norm(u)
    S = 0.94 * np.eye(3) + (1.09 - 0.94) * np.outer(u, u)
    verts = np.array(_VERTS.split(), float).reshape(-1, 3)

    def compile_(points):
        flat = " ".join(repr(float(x)) for x in points.ravel())
        xml = f"""<mujoco><asset><mesh name="m" vertex="{flat}"/></asset>
        <worldbody><body name="b"><joint axis="0 1 0"/><geom type="mesh" mesh="m"/></body></worldbody></mujoco>"""
        return mujoco.MjModel.from_xml_string(xml)

    nominal, mapped = compile_(verts), compile_(verts @ S.T)
    mass, ipos, iquat, inertia = scale_inertial(
        nominal.body_mass[1], nominal.body_ipos[1], nominal.body_iquat[1], nominal.body_inertia[1], np.zeros(3), S
    )
    # MuJoCo keeps vertices in float32: the mapped mesh's volume is exact to ~1e-7
    assert mass == pytest.approx(mapped.body_mass[1], rel=1e-6)
    np.testing.assert_allclose(ipos, mapped.body_ipos[1], rtol=0, atol=1e-8)
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, iquat)
    R = R.reshape(3, 3)
    np.testing.assert_allclose(R @ np.diag(inertia) @ R.T, _full(mapped, 1), rtol=0, atol=1e-6 * np.max(inertia))
    assert not np.allclose(_full(nominal, 1), _full(mapped, 1), rtol=1e-3)  # the map changed it


def test_a_tilted_link_with_a_box_is_refused(tmp_path):
    robot = _tilted(tmp_path, extra='<geom type="box" size=".02 .02 .1" pos="0 0 -.1"/>')
    with pytest.raises(ValueError, match=r"link 'l_thigh': geom \d+ is a mjGEOM_BOX on a link whose axis .* tilted"):
        LinkBodyModel(robot)


def test_round_primitives_on_a_link(tmp_path):
    """The H1-2's collision shapes: a cylinder along the link's axis stretches with its length and
    thickens with its thickness; one across the axis keeps its round section (thickness only)."""
    along = '<geom type="cylinder" size=".02 .1" pos="0 0 -.15"/>'
    across = '<geom type="cylinder" size=".03 .01" pos="0 .05 0" quat="0.707107 0.707107 0 0"/>'
    xml = _TOY.replace('<site name="l_mid" pos="0 0 -0.15"/>', f'<site name="l_mid" pos="0 0 -0.15"/>{along}{across}')
    path = tmp_path / "round.xml"
    path.write_text(xml)
    body = LinkBodyModel(Robot(name="toy-round", xml_path=str(path), links=LINKS))
    g_along, g_across = 4, 5  # after the pelvis box (1) and the thigh's two meshes
    m = body.build(np.array([0.1, 0.0]), np.array([-0.05, 0, 0, 0]), keep_clearance=False).model
    np.testing.assert_allclose(m.geom_size[g_along, :2], [0.02 * 0.95, 0.1 * 1.1])
    np.testing.assert_allclose(m.geom_pos[g_along], [0, 0, -0.15 * 1.1])
    np.testing.assert_allclose(m.geom_size[g_across, :2], [0.03 * 0.95, 0.01 * 0.95])
    np.testing.assert_allclose(m.geom_pos[g_across], [0, 0.05 * 0.95, 0], atol=1e-15)


_MISSING = """
<mujoco model="half-missing">
  <compiler meshdir="meshes/"/>
  <asset><mesh name="here" file="here.obj"/><mesh name="gone" file="gone.stl"/></asset>
  <worldbody>
    <geom name="floor" type="plane" size="5 5 .1"/>
    <body name="torso" pos="0 0 1">
      <freejoint/>
      <inertial pos="0 0 0" mass="5" diaginertia="0.1 0.1 0.1"/>
      <geom type="mesh" mesh="gone" contype="0" conaffinity="0"/>
      <geom type="mesh" mesh="gone"/>
      <body name="leg" pos="0 0 -.2">
        <joint name="hip" axis="0 1 0"/>
        <inertial pos="0 0 -.15" mass="1" diaginertia="0.01 0.01 0.001"/>
        <geom type="mesh" mesh="here"/>
        <body name="foot" pos="0 0 -.3"><joint name="ankle" axis="0 1 0"/><geom type="box" size=".05 .02 .01"/></body>
      </body>
    </body>
  </worldbody>
  <actuator><motor joint="hip"/></actuator>
</mujoco>
"""


def _missing_robot(tmp_path, **kw):
    (tmp_path / "meshes").mkdir()
    verts = np.array(_VERTS.split(), float).reshape(-1, 3)
    (tmp_path / "meshes" / "here.obj").write_text("".join(f"v {x} {y} {z}\n" for x, y, z in verts))
    (tmp_path / "robot.xml").write_text(_MISSING)
    return Robot(name="half-missing", xml_path=str(tmp_path / "robot.xml"), links=(Link("leg", "leg"),), **kw)


def test_a_missing_mesh_file_is_named(tmp_path):
    from torchrl_abs.robots import register_robot

    robot = _missing_robot(tmp_path)
    gone = str(tmp_path / "meshes" / "gone.stl")
    with pytest.raises(ValueError, match=rf"1 mesh file missing: {gone} \(absent; mesh 'gone', 2 geoms of torso\)"):
        register_robot(robot)
    (tmp_path / "meshes" / "gone.stl").write_bytes(b"")  # an empty file (a snapshot's placeholder) is missing too
    with pytest.raises(ValueError, match=r"\(empty; mesh 'gone'.*missing_meshes='drop'"):
        LinkBodyModel(robot)
    (tmp_path / "gone").mkdir()
    with pytest.raises(ValueError, match=r"missing_meshes must be one of \['error', 'drop'\], got 'skip'"):
        register_robot(_missing_robot(tmp_path / "gone", missing_meshes="skip"))


def test_the_stand_in_drops_the_geoms_of_a_missing_mesh(tmp_path):
    robot = _missing_robot(tmp_path, missing_meshes="drop")
    body = LinkBodyModel(robot)
    m = body.model
    assert m.nmesh == 1 and m.body_geomnum[m.body("torso").id] == 0  # both torso geoms gone, with their mesh
    assert m.body_mass[m.body("torso").id] == 5.0  # its explicit inertial kept
    assert robot.stand_ins() == [
        {"stand_in": "drop", "mesh": "gone", "file": "gone.stl", "geoms_dropped": 2, "bodies": ["torso"]}
    ]
    (tmp_path / "complete").mkdir()
    assert _missing_robot(tmp_path / "complete").stand_ins() == []  # no stand-in asked for: none recorded
    # a body whose mass came from the lost mesh cannot be stood in for
    xml = _MISSING.replace('<inertial pos="0 0 0" mass="5" diaginertia="0.1 0.1 0.1"/>', "")
    (tmp_path / "robot.xml").write_text(xml)
    with pytest.raises(ValueError, match="body 'torso' takes its mass from mesh 'gone'"):
        robot.load_spec()


# ------------------------------------------------------------------ a length that ends at the foot
def _foot_leg(n: str, x: float, y: float, foot: str) -> str:
    """A quadruped's leg whose calf holds its foot sphere (no child body), a site on the foot."""
    return f"""
      <body name="{n}_thigh" pos="{x} {y} 0"><joint name="{n}_hip" axis="0 1 0"/>
        <inertial pos="0 0 -.1" mass="1" diaginertia=".005 .005 .001"/>
        <geom type="capsule" size=".015 .1" pos="0 0 -.1" contype="0" conaffinity="0"/>
        <body name="{n}_calf" pos="0 0 -.2"><joint name="{n}_knee" axis="0 1 0"/>
          <inertial pos=".01 0 -.1" quat="0.98 0.1 0.05 0.1" mass=".2" diaginertia=".002 .0018 .0005"/>
          <geom name="{n}_rod" type="capsule" size=".01 .09" pos="{0.5 * float(foot.split()[0])} 0 -.1"
                zaxis="{foot}" contype="0" conaffinity="0"/>
          <geom name="{n}_foot" type="sphere" size=".02" pos="{foot}"/>
          <site name="{n}_sole" pos="{foot}"/>
        </body>
      </body>"""


def _foot_quadruped(tmp_path, foot: str = "0 0 -.2") -> str:
    legs = "".join(
        _foot_leg(n, x, y, foot)
        for n, x, y in (("FL", 0.2, 0.1), ("FR", 0.2, -0.1), ("RL", -0.2, 0.1), ("RR", -0.2, -0.1))
    )
    path = tmp_path / "quadruped.xml"
    path.write_text(f"""
<mujoco model="foot-quadruped">
  <worldbody>
    <geom name="floor" type="plane" size="5 5 .1"/>
    <body name="trunk" pos="0 0 .5">
      <freejoint/>
      <inertial pos="0 0 0" mass="5" diaginertia=".02 .06 .07"/>
      <geom type="box" size=".2 .05 .05" contype="0" conaffinity="0"/>{legs}
    </body>
  </worldbody>
</mujoco>""")
    return str(path)


def _calf_links(end_of):
    out = []
    for n in ("FL", "FR", "RL", "RR"):
        out += [Link(f"{n}_thigh", f"{n} thigh"), Link(f"{n}_calf", f"{n} calf", end=end_of(n))]
    return tuple(out)


@pytest.mark.parametrize("foot", ["0 0 -.2", ".06 0 -.19"])
@pytest.mark.parametrize("end", ["site", "geom"])
def test_a_calf_length_ends_at_its_foot(tmp_path, foot, end):
    """A calf with no child body, its length up to its foot (a site, or the foot sphere's centre): a +d
    calf moves the foot sphere and the site on it along the calf's axis by d times its length, keeps
    the foot's radius, stretches the calf's rod and scales its inertial; the root keeps the clearance."""
    path = _foot_quadruped(tmp_path, foot)
    links = _calf_links(lambda n: f"{n}_sole" if end == "site" else f"{n}_foot")
    body = LinkBodyModel(Robot(name="toy-feet", xml_path=path, links=links))
    ref = body.model
    knee_to_foot = np.array([float(v) for v in foot.split()])
    L = float(np.linalg.norm(knee_to_foot))
    assert [p.name for p in body.length_parts] == [lk.name for lk in links]  # 8 lengths
    np.testing.assert_allclose(body.measure(ref)[0], [0.2, L] * 4, rtol=1e-12)
    u = knee_to_foot / L
    for d in (0.05, -0.05, 0.2):
        delta = np.zeros(8)
        delta[1::2] = d  # every calf, the thighs as they are
        built = body.build(delta)
        m = built.model
        lengths, thick = body.measure(m)
        np.testing.assert_allclose(lengths, [0.2, L * (1 + d)] * 4, rtol=1e-12)
        np.testing.assert_allclose(thick, body.measure(ref)[1], rtol=1e-12)  # a length change keeps the sections
        S = (1 + d) * np.outer(u, u) + (np.eye(3) - np.outer(u, u))
        for n in ("FL", "FR", "RL", "RR"):
            calf, foot_g, site, rod = (
                m.body(f"{n}_calf").id,
                m.geom(f"{n}_foot").id,
                m.site(f"{n}_sole").id,
                m.geom(f"{n}_rod").id,
            )
            knee = m.jnt_pos[m.body_jntadr[calf]]
            # the foot's centre: d x the calf's length further along the calf's axis, the site with it
            np.testing.assert_allclose(m.geom_pos[foot_g] - knee, (1 + d) * knee_to_foot, atol=1e-14)
            np.testing.assert_allclose(m.site_pos[site], m.geom_pos[foot_g], atol=1e-14)
            assert np.linalg.norm(m.geom_pos[foot_g] - ref.geom_pos[foot_g]) == pytest.approx(abs(d) * L, abs=1e-14)
            assert m.geom_size[foot_g, 0] == ref.geom_size[foot_g, 0]  # the sphere keeps its radius
            # the rod (along the calf) stretches as a thigh's geoms do: its half-length takes 1 + d
            assert m.geom_size[rod, 1] == pytest.approx(ref.geom_size[rod, 1] * (1 + d), rel=1e-12)
            assert m.geom_size[rod, 0] == pytest.approx(ref.geom_size[rod, 0], rel=1e-12)
            # the inertial as links.py scales a length: m (1 + d), the centre of mass under S
            assert m.body_mass[calf] == pytest.approx(ref.body_mass[calf] * (1 + d), rel=1e-12)
            np.testing.assert_allclose(m.body_ipos[calf], S @ ref.body_ipos[calf], atol=1e-14)
            thigh = m.body(f"{n}_thigh").id
            assert m.body_mass[thigh] == ref.body_mass[thigh]
        # the root follows: the lowest point (the feet) keeps its nominal clearance
        assert clearance(m) == pytest.approx(body.nominal_clearance, abs=1e-12)
        assert built.root_shift == pytest.approx(d * L * -u[2], abs=1e-12)  # the feet reach d L |u_z| lower
        data = mujoco.MjData(m)
        mujoco.mj_kinematics(m, data)
        g = m.geom("FL_foot").id
        assert data.geom_xpos[g, 2] - 0.02 == pytest.approx(body.nominal_clearance, abs=1e-12)
    # a thickness change scales the foot's radius, as for a thickness-only calf
    built = body.build(np.zeros(8), np.where(np.arange(8) % 2 == 1, 0.1, 0.0), keep_clearance=False)
    assert built.model.geom_size[built.model.geom("FL_foot").id, 0] == pytest.approx(0.022)


def test_a_foot_end_that_is_wrong_is_named(tmp_path):
    path = _foot_quadruped(tmp_path)
    links = _calf_links(lambda n: "nope" if n == "FL" else f"{n}_sole")
    with pytest.raises(
        ValueError,
        match=r"link 'FL_calf': end 'nope' is neither a site nor a geom of the link's body "
        r"\(its sites: FL_sole; its geoms: FL_rod, FL_foot\)",
    ):
        LinkBodyModel(Robot(name="toy-feet", xml_path=path, links=links))
    links = _calf_links(lambda n: "FR_sole" if n == "FL" else f"{n}_sole")  # another leg's site
    with pytest.raises(ValueError, match=r"link 'FL_calf': end 'FR_sole' is neither"):
        LinkBodyModel(Robot(name="toy-feet", xml_path=path, links=links))
    for kw in (dict(child="x"), dict(length=False, axis="z")):
        with pytest.raises(ValueError, match=r"end='FL_sole' ends the link's length at its foot"):
            Link("FL_calf", "calf", end="FL_sole", **kw)
    # without an end, a childless link has no length to read
    with pytest.raises(ValueError, match=r"0 children: .* Link\(end=\.\.\.\)"):
        LinkBodyModel(Robot(name="toy-feet", xml_path=path, links=(Link("FL_calf", "calf"),)))
