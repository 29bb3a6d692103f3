"""The legs' links found from the kinematic tree (torchrl_abs.robots.legs): Unitree's hand-written links
reproduced, sensible thighs and shins for the six third-party robots (each a body-shape space that
compiles at +-5%), and the logic on small inline robots that the fast suite always runs."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest

from torchrl_abs.robots import Link, Robot
from torchrl_abs.robots.legs import find_leg_links, find_legs

THIRD_PARTY = Path(__file__).resolve().parents[1].parent / "shared" / "third_party"


def _leg(
    prefix: str,
    y: float,
    names=("hip", "thigh", "shin", "foot"),
    joints=("hip_roll", "hip_pitch", "knee", "ankle"),
    thigh_pos="0 0 -.05",
    hip_pos=None,
) -> str:
    h, t, s, f = (f"{prefix}_{n}" for n in names)
    jr, jp, jk, ja = (f"{prefix}_{j}" for j in joints)
    inertial = '<inertial pos="0 0 -.2" mass="1" diaginertia=".01 .01 .001"/>'
    return f"""
      <body name="{h}" pos="{hip_pos or f"0 {y} -.05"}"><joint name="{jr}" axis="1 0 0"/>{inertial}
        <geom type="sphere" size=".03" contype="0" conaffinity="0"/>
        <body name="{t}" pos="{thigh_pos}"><joint name="{jp}" axis="0 1 0"/>{inertial}
          <geom type="capsule" size=".04 .15" pos="0 0 -.2"/>
          <body name="{s}" pos="0 0 -.4"><joint name="{jk}" axis="0 1 0"/>{inertial}
            <geom type="capsule" size=".035 .15" pos="0 0 -.2"/>
            <body name="{f}" pos="0 0 -.4"><joint name="{ja}" axis="0 1 0"/>{inertial}
              <geom type="box" size=".1 .04 .02" pos=".03 0 -.03"/>
            </body>
          </body>
        </body>
      </body>"""


def _biped(left=None, right=None, extra="") -> str:
    """A humanoid's lower half and arms: the hands are leaves with collision geoms, far above the floor."""
    arm = (
        '<body name="{p}_hand" pos="0 {y} 0"><joint name="{p}_shoulder" axis="0 1 0"/>'
        '<inertial pos="0 0 -.2" mass=".5" diaginertia=".01 .01 .001"/>'
        '<geom type="sphere" size=".04" pos="0 0 -.3"/></body>'
    )
    return f"""
<mujoco model="biped">
  <worldbody>
    <geom name="floor" type="plane" size="5 5 .1"/>
    <body name="pelvis" pos="0 0 1">
      <freejoint/>
      <inertial pos="0 0 0" mass="5" diaginertia=".1 .1 .1"/>
      <geom type="box" size=".1 .15 .05"/>
      {left or _leg("l", 0.1)}
      {right or _leg("r", -0.1)}
      <body name="torso" pos="0 0 .2"><joint name="waist" axis="0 0 1"/>
        <inertial pos="0 0 .1" mass="5" diaginertia=".1 .1 .1"/><geom type="box" size=".1 .1 .1" pos="0 0 .1"/>
        {arm.format(p="l", y=0.25)}{arm.format(p="r", y=-0.25)}
      </body>
      {extra}
    </body>
  </worldbody>
</mujoco>"""


def _quadruped(site: str | None = None) -> str:
    """A Go1 in miniature: capsule links (visual only, one slanted), the feet spheres inside the calves;
    ``site``: each calf has a site there too (the Go1's foot sites, ``"0 0 -.213"``, at the foot's centre)."""
    legs = []
    for n, x, y in (("FR", 0.19, -1), ("FL", 0.19, 1), ("RR", -0.19, -1), ("RL", -0.19, 1)):
        legs.append(f"""
      <body name="{n}_hip" pos="{x} {0.05 * y} 0"><joint name="{n}_hip_joint" axis="1 0 0"/>
        <inertial pos="0 0 0" mass=".7" diaginertia=".001 .001 .001"/>
        <geom type="cylinder" size=".04 .02" quat="1 1 0 0" contype="0" conaffinity="0"/>
        <body name="{n}_thigh" pos="0 {0.08 * y} 0"><joint name="{n}_thigh_joint" axis="0 1 0"/>
          <inertial pos="-.005 0 -.03" mass="1" diaginertia=".005 .005 .001"/>
          <geom type="capsule" size=".015 .08" pos="-.02 0 -.08" contype="0" conaffinity="0"/>
          <geom type="capsule" size=".015 .05" pos="-.01 0 -.05" zaxis=".1961 0 .9806" contype="0" conaffinity="0"/>
          <body name="{n}_calf" pos="0 0 -.213"><joint name="{n}_calf_joint" axis="0 1 0"/>
            <inertial pos=".005 0 -.1" mass=".2" diaginertia=".001 .001 .0001"/>
            <geom type="capsule" size=".01 .065" pos=".01 0 -.065" contype="0" conaffinity="0"/>
            <geom name="{n}" type="sphere" size=".023" pos="0 0 -.213"/>{
            ""
            if site is None
            else f'''
            <site name="{n}" pos="{site}"/>'''
        }
          </body>
        </body>
      </body>""")
    return f"""
<mujoco model="quadruped">
  <worldbody>
    <geom name="floor" type="plane" size="5 5 .1"/>
    <body name="trunk" pos="0 0 .45">
      <freejoint/>
      <inertial pos="0 0 0" mass="5" diaginertia=".02 .06 .07"/>
      <geom type="box" size=".19 .05 .05" contype="0" conaffinity="0"/>
      {"".join(legs)}
    </body>
  </worldbody>
</mujoco>"""


def _write(tmp_path, text, name="robot.xml") -> str:
    path = tmp_path / name
    path.write_text(text)
    return str(path)


BIPED_LINKS = (
    Link("l_thigh", "left thigh"),
    Link("l_shin", "left shin"),
    Link("r_thigh", "right thigh"),
    Link("r_shin", "right shin"),
)


def test_a_bipeds_thighs_and_shins(tmp_path):
    path = _write(tmp_path, _biped())
    assert find_leg_links(path) == BIPED_LINKS
    # the same from a spec, a model and a Robot
    assert find_leg_links(mujoco.MjSpec.from_file(path)) == BIPED_LINKS
    assert find_leg_links(mujoco.MjModel.from_xml_path(path)) == BIPED_LINKS
    assert find_leg_links(Robot(name="toy-biped", xml_path=path)) == BIPED_LINKS
    legs = find_legs(path)
    assert [(lg.side, lg.foot, lg.why) for lg in legs] == [
        ("left", "l_foot", "joint name 'l_knee'"),
        ("right", "r_foot", "joint name 'r_knee'"),
    ]
    assert [lg.thigh_length for lg in legs] == pytest.approx([0.4, 0.4]) and legs[0].shin_length == pytest.approx(0.4)
    assert legs[0].chain == ("l_hip", "l_thigh", "l_shin", "l_foot")


def test_without_knee_names_the_geometry_decides(tmp_path):
    """Joints and bodies with no knee's name: the knee is the joint between the two longest segments."""
    names, joints = ("a", "b", "c", "d"), ("j1", "j2", "j3", "j4")
    text = _biped(_leg("l", 0.1, names, joints), _leg("r", -0.1, names, joints))
    legs = find_legs(_write(tmp_path, text))
    assert [(lg.thigh, lg.shin) for lg in legs] == [("l_b", "l_c"), ("r_b", "r_c")]
    assert legs[0].why.startswith("geometry")
    # a hip link as long as the thigh: three equal segments, no decision
    long_hip = _biped(*(_leg(p, y, names, joints, thigh_pos="0 0 -.4") for p, y in (("l", 0.1), ("r", -0.1))))
    with pytest.raises(ValueError, match=r"left leg has no joint named like a knee .* two longest segments are not"):
        find_leg_links(_write(tmp_path, long_hip, "long.xml"))


def test_a_quadrupeds_thighs_and_calves(tmp_path):
    links = find_leg_links(_write(tmp_path, _quadruped()))
    expected = []
    for n, side in (("FL", "front left"), ("FR", "front right"), ("RL", "back left"), ("RR", "back right")):
        # the calf holds its foot: thickness only, along the axis to the foot
        expected += [Link(f"{n}_thigh", f"{side} thigh"), Link(f"{n}_calf", f"{side} calf", length=False, axis="z")]
    assert links == tuple(expected)


def test_overrides_per_leg_and_per_side(tmp_path):
    path = _write(tmp_path, _biped())
    links = find_leg_links(path, thigh="*_hip")
    assert links[:2] == (Link("l_hip", "left thigh"), Link("l_thigh", "left shin"))
    links = find_leg_links(path, thigh={"left": "l_hip"})  # the right leg as found
    assert links[0].body == "l_hip" and links[2:] == BIPED_LINKS[2:]
    assert find_leg_links(path, shin="?_thigh")[:2] == (Link("l_hip", "left thigh"), Link("l_thigh", "left shin"))
    with pytest.raises(
        ValueError, match=r"thigh='\*_upper' matches 0 bodies of the left leg \(none\); its chain: l_hip, l_thigh"
    ):
        find_leg_links(path, thigh="*_upper")
    with pytest.raises(ValueError, match=r"shin 'l_foot' must be the thigh 'l_hip''s child"):
        find_leg_links(path, thigh="l_hip", shin={"left": "l_foot"})
    with pytest.raises(ValueError, match=r"thigh='l_foot' is the left foot 'l_foot': no knee below it"):
        find_leg_links(path, thigh={"left": "l_foot"})


def test_what_it_cannot_decide_is_named(tmp_path):
    # a link of zero length (a hip link whose child's joint sits at its own, as the H1-2's roll link)
    flat = _biped(_leg("l", 0.1, thigh_pos="0 0 0"), _leg("r", -0.1, thigh_pos="0 0 0"))
    path = _write(tmp_path, flat, "flat.xml")
    assert find_leg_links(path) == BIPED_LINKS  # the found thigh is the long one
    with pytest.raises(ValueError, match=r"the left thigh 'l_hip' has zero length: its child 'l_thigh'"):
        find_leg_links(path, thigh="*_hip")
    # a third leaf on the floor
    tail = '<body name="tail" pos="-.3 0 -.9"><geom type="sphere" size=".05"/></body>'
    with pytest.raises(
        ValueError, match=r"found 3 feet .*: l_foot .*, r_foot .*, tail .*; a biped has 2, a quadruped 4"
    ):
        find_leg_links(_write(tmp_path, _biped(extra=tail), "tail.xml"))
    # a planar walker: both feet on the sagittal plane
    planar = _biped(_leg("l", 0.0), _leg("r", 0.0))
    with pytest.raises(ValueError, match=r"a biped's feet must sit left and right of the root \(y\): l_foot at x"):
        find_leg_links(_write(tmp_path, planar, "planar.xml"))
    with pytest.raises(ValueError, match="MJCF file not found"):
        find_leg_links(tmp_path / "none.xml")


def _endpoints(model, g):
    z = np.zeros(9)
    mujoco.mju_quat2Mat(z, model.geom_quat[g])
    axis = z.reshape(3, 3)[:, 2] * model.geom_size[g, 1]
    return model.geom_pos[g] - axis, model.geom_pos[g] + axis


def test_the_found_links_make_a_body_shape_space(tmp_path):
    """Both inline robots attacked at +-5%; the quadruped's slanted capsule maps as a segment: its two
    ends go where the link's map sends them, its radius takes the thickness factor."""
    from torchrl_abs.morphology import BodyShapeSpace

    for text, name in ((_biped(), "biped"), (_quadruped(), "quadruped")):
        path = _write(tmp_path, text, f"{name}.xml")
        robot = Robot(name=f"toy-{name}", xml_path=path, links=find_leg_links(path))
        for attack in ("length", "thickness", "both"):
            space = BodyShapeSpace(robot, attack, 0.05)
            # the quadruped's thickest thigh capsule is slanted: its round section is measured off-axis
            rtol = 1e-3 if name == "quadruped" and attack != "length" else 1e-9
            for d in (0.05, -0.05):
                model = space.apply(np.full(space.dim, d))
                np.testing.assert_allclose(
                    space.measure(model), space.nominal * (1 + d), rtol=rtol, err_msg=f"{name} {attack}"
                )
    space = BodyShapeSpace(robot, "both", 0.05)
    assert space.names[:4] == [
        "front right thigh length",
        "front left thigh length",
        "back right thigh length",
        "back left thigh length",
    ]
    nominal, s_a, s_t = space.apply(np.zeros(space.dim)), 1.05, 0.97
    plain = mujoco.MjModel.from_xml_path(robot.xml_path)  # delta = 0: the MJCF as MuJoCo compiles it
    for f in ("body_pos", "body_mass", "body_inertia", "geom_pos", "geom_quat", "geom_size"):
        np.testing.assert_array_equal(getattr(nominal, f), getattr(plain, f), err_msg=f)
    delta = np.zeros(space.dim)
    delta[1] = s_a - 1  # the front left thigh's length
    delta[4 + 2] = s_t - 1  # its thickness (thickness parts: every link, MJCF order)
    built = space.body.build(delta[:4], delta[4:], keep_clearance=False).model
    g = nominal.body("FL_thigh").id
    slanted = nominal.body_geomadr[g] + 1
    S = np.diag([s_t, s_t, s_a])  # the thigh's axis: its frame's -z
    for before, after in zip(_endpoints(nominal, slanted), _endpoints(built, slanted), strict=True):
        np.testing.assert_allclose(after, S @ before, atol=1e-12)
    assert built.geom_size[slanted, 0] == pytest.approx(0.015 * s_t, abs=1e-15)
    knee = built.body("FL_calf").id
    np.testing.assert_allclose(built.body_pos[knee], [0, 0, -0.213 * s_a], atol=1e-15)


# ------------------------------------------------------------------------------ the third-party robots
UNITREE = {"h1": "h1", "h1-2": "h1_2", "g1": "g1_description"}


@pytest.mark.parametrize("robot", sorted(UNITREE))
def test_the_unitree_links_are_found(robot):
    from torchrl_abs.robots.unitree import UNITREE_ROBOTS

    path = THIRD_PARTY / "unitree_rl_gym" / "resources" / "robots" / UNITREE[robot] / "scene.xml"
    if not path.is_file():
        pytest.skip(f"the third-party robots are absent ({path})")
    assert find_leg_links(path) == UNITREE_ROBOTS[robot].links


_G1 = {"left": ("left_hip_yaw_link", "left_knee_link"), "right": ("right_hip_yaw_link", "right_knee_link")}
#: per scene: (thigh, shin) bodies per side
SIX = {
    "unitree_rl_lab_g1/scene_29dof.xml": _G1,
    "unitree_rl_mjlab_g1/g1_mjlab_scene.xml": _G1,
    "mujoco_playground/g1/scene_flat.xml": _G1,
    "mujoco_playground/go1/scene_flat.xml": {
        f"{fb} {lr}": (f"{k}_thigh", f"{k}_calf")
        for fb, lr, k in (
            ("front", "left", "FL"),
            ("front", "right", "FR"),
            ("back", "left", "RL"),
            ("back", "right", "RR"),
        )
    },
    "mujoco_playground/t1/scene_flat.xml": {
        "left": ("Hip_Yaw_Left", "Shank_Left"),
        "right": ("Hip_Yaw_Right", "Shank_Right"),
    },
    "mujoco_playground/berkeley_humanoid/scene_flat.xml": {"left": ("ll_hfe", "ll_kfe"), "right": ("lr_hfe", "lr_kfe")},
}


@pytest.mark.parametrize("scene", sorted(SIX))
@pytest.mark.slow  # minutes of the fast tier (#48): CI runs it in the slow tier
def test_the_six_third_party_robots(scene):
    """Each robot's legs, and a body-shape space over them whose +-5% bodies compile, with link
    lengths and thicknesses as asked (a slanted primitive's section stays round: within 1%)."""
    from torchrl_abs.mjcf import missing_meshes
    from torchrl_abs.morphology import BodyShapeSpace

    path = THIRD_PARTY / scene
    if not path.is_file():
        pytest.skip(f"the third-party robots are absent ({path})")
    legs = find_legs(path)
    assert {lg.side: (lg.thigh, lg.shin) for lg in legs} == SIX[scene]
    drop = "drop" if missing_meshes(mujoco.MjSpec.from_file(str(path))) else "error"
    robot = Robot(name=f"legs-{scene}", xml_path=str(path), links=find_leg_links(path), missing_meshes=drop)
    for attack, rtol in (("length", 1e-9), ("thickness", 1e-2)):
        space = BodyShapeSpace(robot, attack, 0.05)
        assert space.dim == {"length": sum(lg.shin_length is not None for lg in legs) + len(legs)}.get(
            attack, 2 * len(legs)
        )
        for d in (0.05, -0.05):
            model = space.apply(np.full(space.dim, d))
            np.testing.assert_allclose(
                space.measure(model), space.nominal * (1 + d), rtol=rtol, err_msg=f"{attack} {d}"
            )
            data = mujoco.MjData(model)
            mujoco.mj_step(model, data)
            assert np.all(np.isfinite(data.qpos))


# ------------------------------------------------------------------ a calf that holds its foot
def _foot_moves(nominal, built, calf: str, foot: str, length: float, d: float):
    """The calf's foot geom (and the site on it) moved along the calf's axis (its frame's -z) by d x length."""
    g, s = nominal.geom(foot).id, nominal.site(foot).id
    knee = nominal.jnt_pos[nominal.body_jntadr[nominal.body(calf).id]]
    np.testing.assert_allclose(built.geom_pos[g] - nominal.geom_pos[g], [0, 0, -d * length], atol=1e-14)
    np.testing.assert_allclose(built.site_pos[s], built.geom_pos[g], atol=1e-14)
    assert np.linalg.norm(built.geom_pos[g] - knee) == pytest.approx((1 + d) * length, rel=1e-12)
    assert built.geom_size[g, 0] == nominal.geom_size[g, 0]  # a length change keeps the foot's radius


def test_a_calf_with_a_foot_site_gets_a_length(tmp_path):
    """A calf with no child body whose foot carries a site (the Go1's): its length ends there, at the
    foot sphere's centre; the length attack covers the four thighs and the four calves. A site off the
    foot (a calf's mid-point) marks no foot: the calf stays thickness-only."""
    from torchrl_abs.morphology import BodyShapeSpace

    path = _write(tmp_path, _quadruped(site="0 0 -.213"))
    expected = []
    for n, side in (("FL", "front left"), ("FR", "front right"), ("RL", "back left"), ("RR", "back right")):
        expected += [Link(f"{n}_thigh", f"{side} thigh"), Link(f"{n}_calf", f"{side} calf", end=n)]
    assert find_leg_links(path) == tuple(expected)
    legs = find_legs(path)
    assert [(lg.shin_length, lg.shin_end, lg.shin_axis) for lg in legs] == [
        (pytest.approx(0.213), n, None) for n in ("FL", "FR", "RL", "RR")
    ]
    robot = Robot(name="toy-feet", xml_path=path, links=find_leg_links(path))
    space = BodyShapeSpace(robot, "length", 0.05)
    assert space.dim == 8 and space.names[:2] == ["front right thigh", "front right calf"]
    nominal = space.apply(np.zeros(8))
    for d in (0.05, -0.05):
        delta = np.zeros(8)
        delta[1::2] = d
        model = space.apply(delta)
        np.testing.assert_allclose(space.measure(model), space.nominal * (1 + delta), rtol=1e-12)
        for n in ("FL", "FR", "RL", "RR"):
            _foot_moves(nominal, model, f"{n}_calf", n, 0.213, d)
    # a site away from the foot sphere is not a foot site
    links = find_leg_links(_write(tmp_path, _quadruped(site="0 0 -.1"), "mid.xml"))
    assert links[1] == Link("FL_calf", "front left calf", length=False, axis="z")


GO1 = THIRD_PARTY / "mujoco_playground" / "go1"


def test_the_go1s_thighs_and_calves():
    """Issue #49: the Go1's length attack covers its four thighs and four calves (each calf up to its
    foot site, the foot sphere's centre: 0.213 m). A +-5% calf body compiles with every foot moved by 5%
    of the calf's length; the root keeps the nominal clearance at qpos0, and the contract's start (the
    home keyframe, raised by the body's root shift) puts a +5% calf body's feet no deeper in the floor
    than the nominal body's (MuJoCo Playground's keyframe rests its feet in the soft floor)."""
    from torchrl_abs.morphology import BodyShapeSpace
    from torchrl_abs.morphology.base import clearance
    from torchrl_abs.robots.contract import load_contract, shipped_contract
    from torchrl_abs.robots.deploy_task import contract_robot

    if not (GO1 / "scene_flat.xml").is_file():
        pytest.skip(f"the third-party robots are absent ({GO1 / 'scene_flat.xml'})")
    feet = ("FL", "FR", "RL", "RR")
    links = find_leg_links(GO1 / "scene_flat.xml")
    assert len(links) == 8 and all(lk.length for lk in links)
    assert [lk.end for lk in links] == [x for n in feet for x in (None, n)]
    assert [lg.shin_length for lg in find_legs(GO1 / "scene_flat.xml")] == pytest.approx([0.213] * 4)
    robot = contract_robot(load_contract(shipped_contract("playground-go1"), root=str(GO1)), name="test-legs-go1")
    assert robot.links == links
    space = BodyShapeSpace(robot, "length", 0.05)
    assert space.dim == 8
    calves = np.array(["calf" in n for n in space.names])
    nominal = space.apply(np.zeros(8))
    np.testing.assert_allclose(space.measure(nominal), [0.213] * 8, rtol=1e-12)
    task = robot.make_task(reset_noise_scale=0.0)
    task.check_model(nominal)

    def start_feet(model):  # the foot spheres' lowest points at the contract's start (the home keyframe)
        qpos, _ = task.reset_state(np.random.default_rng(0), model.qpos0[None].copy(), nominal)
        data = mujoco.MjData(model)
        data.qpos[:] = qpos[0]
        mujoco.mj_kinematics(model, data)
        return np.array([data.geom_xpos[model.geom(n).id, 2] - model.geom_size[model.geom(n).id, 0] for n in feet])

    for d in (0.05, -0.05):
        model = space.apply(np.where(calves, d, 0.0))
        np.testing.assert_allclose(space.measure(model), np.where(calves, 0.213 * (1 + d), 0.213), rtol=1e-12)
        for n in feet:
            _foot_moves(nominal, model, f"{n}_calf", n, 0.213, d)
            thigh = model.body(f"{n}_thigh").id
            assert model.body_mass[thigh] == nominal.body_mass[thigh]
            calf = model.body(f"{n}_calf").id
            assert model.body_mass[calf] == pytest.approx(nominal.body_mass[calf] * (1 + d), rel=1e-12)
        assert model.qpos0[2] == pytest.approx(nominal.qpos0[2] + d * 0.213, abs=1e-12)  # the root follows
        assert clearance(model) == pytest.approx(clearance(nominal), abs=1e-12)
        data = mujoco.MjData(model)
        for _ in range(5):
            mujoco.mj_step(model, data)
        assert np.all(np.isfinite(data.qpos))
    longer = start_feet(space.apply(np.where(calves, 0.05, 0.0)))
    assert np.all(longer >= start_feet(nominal) - 1e-12), (longer, start_feet(nominal))
