"""A legged robot's thighs and shins, found from its kinematic tree (the links the body-shape attack
rescales, :class:`~torchrl_abs.robots.Link`), so that a mesh robot needs no hand-written list.

    >>> from torchrl_abs.robots.legs import find_leg_links
    >>> links = find_leg_links("unitree_rl_gym/resources/robots/h1/scene.xml")  # doctest: +SKIP
    >>> [(lk.body, lk.name) for lk in links]  # doctest: +SKIP
    [('left_hip_pitch_link', 'left thigh'), ('left_knee_link', 'left shin'), ...]

How the legs are found, in the model at ``qpos0``:

* **feet**: the leaves of the root's subtree (the root: the body below the world with the most
  joints under it, the floating base) whose collision geoms (or explicit contact pairs) reach down
  to the robot's lowest point (within 10% of the root's height above it, at least 1 cm): the bodies
  standing on the floor. A hand or a head is a leaf too, but far above it. Each foot's chain of
  bodies from the root is a leg.
* **knee**: the body of the chain whose joint is named like a knee (``knee``, ``calf``, ``kfe``
  (knee flexion/extension), ``shank``, ``shin``; case-insensitive). A chain without one takes the
  geometry: the joint between its two longest segments (joint to joint, the last to the sole), when
  those two are next to each other; else a ValueError names the chain's joints and segments.
* **thigh**: the knee body's parent, the link from its joint down to the knee (the hip motors'
  housings above it are a few centimetres each, and are left out); **shin**: the knee body, down to
  its child on the chain (the ankle). A knee body that is the foot itself (a quadruped's calf that
  holds its foot sphere: the Go1's) has no child to end a length. Its length ends at its **foot
  site**, ``Link(end=site)``: a named site of the calf inside its lowest collision geom (within its
  bounding sphere; the nearest to its centre: MuJoCo Playground's Go1 marks each foot sphere's centre
  with a site of the foot's name, ``FL``), so the Go1's length attack covers its four thighs and
  four calves. A calf with no such site (a foot sphere alone) keeps a thickness-only link
  (``Link(length=False)``), along the coordinate axis of its frame nearest to its foot geom: a
  robot's links change only where its MJCF marks the foot.
* **sides**: from where each foot sits in the root's frame (x forward, y left): a biped's two legs
  are ``left``/``right`` (``"left thigh"``, ``"right shin"``), a quadruped's four ``front``/``back``
  and ``left``/``right`` (``"front left thigh"``, ``"back right calf"``). Other numbers of feet,
  or legs that sit on no side, are a ValueError naming the feet found.

Every link must have a non-zero length (its child's joint apart from its own): a ValueError names
the link otherwise. ``thigh=``/``shin=`` override the choice with a body name or an :mod:`fnmatch`
pattern (``"*_hip_pitch_link"``) matched against each leg's chain, or a mapping from a side
(``"left"``, ``"front right"``) to one. The order is front before back, left before right, the
thigh before the shin: the order of :data:`torchrl_abs.robots.unitree.UNITREE_ROBOTS`' links.
"""

from __future__ import annotations

import fnmatch
import os
import re
from collections.abc import Mapping
from dataclasses import dataclass

import mujoco
import numpy as np

from torchrl_abs.mjcf import missing_meshes
from torchrl_abs.robots.registry import Link, Robot

__all__ = ["KNEE_NAMES", "Leg", "find_leg_links", "find_legs"]

#: a joint (or, without a joint named so, a body) whose name matches this is a knee
KNEE_NAMES = re.compile(r"knee|calf|kfe|shank|shin", re.IGNORECASE)

_ROTATIONAL = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_BALL), int(mujoco.mjtJoint.mjJNT_FREE))
_MOVING = (*_ROTATIONAL, int(mujoco.mjtJoint.mjJNT_SLIDE))


@dataclass(frozen=True)
class Leg:
    """One leg as :func:`find_legs` found it.

    Args:
        side: ``"left"``, ``"right"``, ``"front left"``, ...
        chain: body names from the root's child down to the foot.
        foot: the foot body (the chain's leaf).
        thigh, shin: the link bodies.
        thigh_length, shin_length: the offsets (m) from each link's joint to its child's joint (a
            shin that holds the foot: to its foot site, ``shin_end``); ``None``: the shin holds the
            foot and has no foot site (thickness only).
        shin_axis: the shin's axis in its frame when it has no length (``"x"``, ``"y"``, ``"z"``).
        why: how the knee was found (``"joint name 'left_knee_joint'"``, ``"geometry"``, ``"override"``).
        shin_end: the foot site that ends a shin holding the foot (``Link(end=...)``); ``None``: the
            shin ends at its child's joint, or has no length.
    """

    side: str
    chain: tuple[str, ...]
    foot: str
    thigh: str
    shin: str
    thigh_length: float
    shin_length: float | None
    shin_axis: str | None
    why: str
    shin_end: str | None = None

    @property
    def calf_word(self) -> str:
        return "calf" if " " in self.side else "shin"

    def links(self, model: mujoco.MjModel) -> tuple[Link, Link]:
        """The leg's two :class:`Link` s (``child`` named only where the link has several children)."""
        chain = self.chain
        out = []
        for body, part, axis in ((self.thigh, "thigh", None), (self.shin, self.calf_word, self.shin_axis)):
            name = f"{self.side} {part}"
            if axis is not None:
                out.append(Link(body, name, length=False, axis=axis))
                continue
            if part != "thigh" and self.shin_end is not None:  # the shin holds the foot: up to its foot site
                out.append(Link(body, name, end=self.shin_end))
                continue
            b = model.body(body).id
            child = chain[chain.index(body) + 1]
            several = sum(1 for c in range(1, model.nbody) if c != b and model.body_parentid[c] == b) > 1
            out.append(Link(body, name, child=child if several else None))
        return tuple(out)


def find_leg_links(source, *, thigh=None, shin=None) -> tuple[Link, ...]:
    """The thighs and shins (calves) of a biped's two or a quadruped's four legs, as :class:`Link` s.

    Args:
        source: an MJCF path, a ``mujoco.MjSpec``, a compiled ``mujoco.MjModel`` or a
            :class:`~torchrl_abs.robots.Robot`. A mesh file that is absent or empty (the G1's torso in
            some snapshots) is left out of the analysis (its geoms only), whatever the robot's
            ``missing_meshes``: the legs are found from the tree, never from the torso.
        thigh, shin: override the choice: a body name or :mod:`fnmatch` pattern matched against each
            leg's chain of bodies (exactly one body of each leg must match), or a mapping side ->
            name or pattern (``{"left": "l_upper", "right": "r_upper"}``; sides not in it are found).

    Returns:
        ``(thigh, shin)`` per leg, front before back, left before right (see :mod:`.legs`).

    Raises:
        ValueError: naming what was found when the legs, a knee or a side cannot be decided, or a link
            has zero length.
    """
    model, where = _model(source)
    legs = find_legs(model, thigh=thigh, shin=shin, where=where)
    return tuple(link for leg in legs for link in leg.links(model))


def find_legs(source, *, thigh=None, shin=None, where: str | None = None) -> list[Leg]:
    """The legs of :func:`find_leg_links`, with their chains, lengths and how each knee was found."""
    model, label = _model(source)
    where = where or label
    root = _root(model, where)
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    chains = _feet(model, data, root, where)
    sides = _sides(model, data, root, chains, where)
    legs = []
    for side, chain in zip(sides, chains, strict=True):
        legs.append(_leg(model, data, side, chain, _pick(thigh, side, where), _pick(shin, side, where), where))
    names = [(lg.thigh, lg.shin) for lg in legs]
    if len({b for pair in names for b in pair}) != 2 * len(legs):
        raise ValueError(f"{where}: legs share a link: {dict(zip(sides, names, strict=True))}")
    order = {"front": 0, "back": 1, "left": 0, "right": 1}
    return sorted(legs, key=lambda lg: [order[w] for w in lg.side.split()])


# ---------------------------------------------------------------------------------------- the model
def _model(source) -> tuple[mujoco.MjModel, str]:
    if isinstance(source, mujoco.MjModel):
        return source, "the model"
    if isinstance(source, Robot):
        path = source.resolve_xml_path()
        return _compile(mujoco.MjSpec.from_file(path), f"robot {source.name!r} ({path})")
    if isinstance(source, mujoco.MjSpec):
        return _compile(source.copy(), "the spec")
    if isinstance(source, str | os.PathLike):
        path = os.fspath(source)
        if not os.path.isfile(path):
            raise ValueError(f"MJCF file not found: {path}")
        return _compile(mujoco.MjSpec.from_file(path), path)
    raise ValueError(
        f"find_leg_links takes an MJCF path, an MjSpec, an MjModel or a Robot, got {type(source).__name__}"
    )


def _compile(spec: mujoco.MjSpec, where: str) -> tuple[mujoco.MjModel, str]:
    """Compile a copy of ``spec`` without the geoms of missing mesh files (the tree is what matters)."""
    gone = {m["mesh"] for m in missing_meshes(spec)}
    for geom in [g for g in spec.geoms if g.type == mujoco.mjtGeom.mjGEOM_MESH and g.meshname in gone]:
        spec.delete(geom)
    for mesh in [m for m in spec.meshes if m.name in gone]:
        spec.delete(mesh)
    try:
        return spec.compile(), where
    except Exception as e:  # mujoco raises ValueError for compile errors
        raise ValueError(f"{where}: the MJCF does not compile: {str(e).strip()[:300]}") from None


def _children(model: mujoco.MjModel, b: int) -> list[int]:
    return [c for c in range(1, model.nbody) if c != b and model.body_parentid[c] == b]


def _subtree(model: mujoco.MjModel, b: int) -> list[int]:
    out, todo = [], [b]
    while todo:
        x = todo.pop()
        out.append(x)
        todo.extend(_children(model, x))
    return out


def _root(model: mujoco.MjModel, where: str) -> int:
    """The robot's root: the world's child with the most moving joints below it (the floating base)."""
    best, joints = None, 0
    for b in _children(model, 0):
        n = sum(int(model.body_jntnum[x]) for x in _subtree(model, b))
        if n > joints:
            best, joints = b, n
    if best is None:
        raise ValueError(f"{where}: no body with joints below the world: not a robot")
    return best


def _ref(model: mujoco.MjModel, b: int) -> np.ndarray:
    """Where body ``b`` attaches to its parent, in its frame: its first rotational joint, else its origin."""
    for j in range(model.body_jntadr[b], model.body_jntadr[b] + model.body_jntnum[b]):
        if int(model.jnt_type[j]) in _ROTATIONAL:
            return model.jnt_pos[j].copy()
    return np.zeros(3)


def _offset(model: mujoco.MjModel, parent: int, child: int) -> np.ndarray:
    """From ``parent``'s joint to ``child``'s joint, in ``parent``'s frame."""
    end = np.zeros(3)
    mujoco.mju_rotVecQuat(end, _ref(model, child), model.body_quat[child])
    return model.body_pos[child] + end - _ref(model, parent)


def _collides(model: mujoco.MjModel, g: int) -> bool:
    """A geom that can touch something: by its contype/conaffinity, or named by an explicit contact
    ``<pair>`` (MuJoCo Playground's feet-only scenes collide their feet with the floor that way)."""
    return bool(model.geom_contype[g] or model.geom_conaffinity[g]) or bool(
        model.npair and (np.any(model.pair_geom1 == g) or np.any(model.pair_geom2 == g))
    )


def _bottom(model: mujoco.MjModel, data: mujoco.MjData, g: int) -> float:
    """Height of geom ``g``'s lowest point (bounding sphere for what is not a primitive or a mesh)."""
    z, zrow, size, kind = (
        data.geom_xpos[g, 2],
        data.geom_xmat[g].reshape(3, 3)[2],
        model.geom_size[g],
        model.geom_type[g],
    )
    if kind == mujoco.mjtGeom.mjGEOM_SPHERE:
        return float(z - size[0])
    if kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
        return float(z - abs(zrow[2]) * size[1] - size[0])
    if kind == mujoco.mjtGeom.mjGEOM_CYLINDER:
        return float(z - abs(zrow[2]) * size[1] - size[0] * np.sqrt(max(0.0, 1.0 - zrow[2] ** 2)))
    if kind == mujoco.mjtGeom.mjGEOM_BOX:
        return float(z - np.abs(zrow) @ size)
    if kind == mujoco.mjtGeom.mjGEOM_MESH and model.geom_dataid[g] >= 0:
        mesh = model.geom_dataid[g]
        adr, num = model.mesh_vertadr[mesh], model.mesh_vertnum[mesh]
        return float(z + np.min(model.mesh_vert[adr : adr + num].astype(np.float64) @ zrow))
    return float(z - model.geom_rbound[g])


# ---------------------------------------------------------------------------------------- the legs
def _feet(model: mujoco.MjModel, data: mujoco.MjData, root: int, where: str) -> list[tuple[int, ...]]:
    """The chains (root's child ... foot) of the leaves whose collision geoms reach the robot's lowest point."""
    leaves = [b for b in _subtree(model, root) if b != root and not _children(model, b)]
    lows = {}
    for b in leaves:
        geoms = [g for g in range(model.body_geomadr[b], model.body_geomadr[b] + model.body_geomnum[b])]
        geoms = [g for g in geoms if _collides(model, g)]
        if geoms:
            lows[b] = min(_bottom(model, data, g) for g in geoms)
    if not lows:
        raise ValueError(
            f"{where}: no foot: none of the {len(leaves)} leaf bodies below {model.body(root).name!r} "
            f"({', '.join(model.body(b).name for b in leaves) or 'none'}) has a collision geom"
        )
    low = min(lows.values())
    tol = max(0.01, 0.1 * (float(data.xpos[root, 2]) - low))
    feet = sorted(b for b, z in lows.items() if z <= low + tol)
    chains = []
    for foot in feet:
        chain, b = [], foot
        while b != root:
            chain.append(b)
            b = model.body_parentid[b]
        chains.append(tuple(reversed(chain)))
    if len(chains) not in (2, 4):
        found = ", ".join(f"{model.body(b).name} (lowest point {lows[b]:.3f} m)" for b in feet)
        others = ", ".join(f"{model.body(b).name} ({z:.3f} m)" for b, z in lows.items() if b not in feet)
        raise ValueError(
            f"{where}: found {len(chains)} feet (leaf bodies whose collision geoms reach within {tol:.3f} m of the "
            f"robot's lowest point {low:.3f} m at qpos0): {found}; a biped has 2, a quadruped 4"
            + (f"; other leaves with collision geoms: {others}" if others else "")
        )
    return chains


def _sides(model, data, root: int, chains, where: str) -> list[str]:
    """Each leg's side, from its foot's position in the root's frame (x forward, y left)."""
    R = data.xmat[root].reshape(3, 3)
    local = [R.T @ (data.xpos[chain[-1]] - data.xpos[root]) for chain in chains]
    feet = [model.body(chain[-1]).name for chain in chains]
    where_feet = ", ".join(f"{f} at x {p[0]:+.3f}, y {p[1]:+.3f}" for f, p in zip(feet, local, strict=True))
    if len(chains) == 2:
        ys = [p[1] for p in local]
        if not (min(ys) < 0 < max(ys)):
            raise ValueError(f"{where}: a biped's feet must sit left and right of the root (y): {where_feet}")
        return ["left" if y > 0 else "right" for y in ys]
    order = np.argsort([p[0] for p in local])
    sides = [""] * 4
    for rank, k in enumerate(order):
        sides[k] = "back" if rank < 2 else "front"
    if local[order[1]][0] == local[order[2]][0]:
        raise ValueError(f"{where}: a quadruped's feet must sit two in front, two behind (x): {where_feet}")
    for fb in ("front", "back"):
        pair = [k for k in range(4) if sides[k] == fb]
        ys = [local[k][1] for k in pair]
        if not (min(ys) < 0 < max(ys)):
            raise ValueError(f"{where}: the {fb} feet must sit left and right of the root (y): {where_feet}")
        for k in pair:
            sides[k] = f"{fb} {'left' if local[k][1] > 0 else 'right'}"
    return sides


def _pick(override, side: str, where: str):
    if override is None or isinstance(override, str):
        return override
    if isinstance(override, Mapping):
        return override.get(side)
    raise ValueError(
        f"{where}: thigh/shin overrides are a body name pattern or a mapping side -> pattern, got {override!r}"
    )


def _match(model, chain, pattern: str, what: str, side: str, where: str) -> int:
    names = [model.body(b).name for b in chain]
    hits = [b for b, n in zip(chain, names, strict=True) if fnmatch.fnmatchcase(n, pattern)]
    if len(hits) != 1:
        raise ValueError(
            f"{where}: {what}={pattern!r} matches {len(hits)} bodies of the {side} leg "
            f"({', '.join(model.body(b).name for b in hits) or 'none'}); its chain: {', '.join(names)}"
        )
    return hits[0]


def _joint_names(model, b: int) -> list[str]:
    return [model.joint(j).name for j in range(model.body_jntadr[b], model.body_jntadr[b] + model.body_jntnum[b])]


def _knee(model, chain, foot_point, side: str, where: str) -> tuple[int, str]:
    """The chain's knee body and how it was found (names, else geometry)."""
    moving = [b for b in chain if any(int(model.jnt_type[j]) in _MOVING for j in _joints(model, b))]
    named = [(b, n) for b in moving for n in _joint_names(model, b) if KNEE_NAMES.search(n or "")]
    if not named:  # a joint without a knee's name in a body with one (a "shin" body's plain joint)
        named = [(b, model.body(b).name) for b in moving if KNEE_NAMES.search(model.body(b).name or "")]
    bodies = list(dict.fromkeys(b for b, _ in named))
    if len(bodies) > 1:  # a knee of two joints in two bodies (pitch, then roll at the same point): the one apart
        apart = [b for b in bodies if np.linalg.norm(_offset(model, model.body_parentid[b], b)) > 0]
        if len(apart) != 1:
            raise ValueError(
                f"{where}: the {side} leg has {len(bodies)} knees by name "
                f"({', '.join(f'{model.body(b).name} ({n})' for b, n in named)}): pick the thigh or the shin "
                "with thigh=/shin="
            )
        bodies = apart
    if bodies:
        b = bodies[0]
        return b, f"joint name {next(n for x, n in named if x == b)!r}"
    # geometry: the joint between the chain's two longest segments
    if len(moving) < 2:
        raise ValueError(f"{where}: the {side} leg ({', '.join(model.body(b).name for b in chain)}) has under 2 joints")
    seg_in = {b: float(np.linalg.norm(_offset(model, model.body_parentid[b], b))) for b in moving[1:]}
    out = {}
    for k, b in enumerate(moving[1:], start=1):
        nxt = moving[k + 1] if k + 1 < len(moving) else None
        out[b] = float(np.linalg.norm(_offset(model, b, nxt) if nxt is not None else foot_point(b)))
    lengths = sorted([*seg_in.values(), out[moving[-1]]], reverse=True)
    best = max(seg_in, key=lambda b: seg_in[b] + out[b])
    found = ", ".join(f"{model.body(b).name} ({seg_in[b]:.3f} m in, {out[b]:.3f} m out)" for b in seg_in)
    if sorted([seg_in[best], out[best]], reverse=True) != lengths[:2] or lengths[1] == lengths[2] or lengths[1] == 0:
        raise ValueError(
            f"{where}: the {side} leg has no joint named like a knee ({KNEE_NAMES.pattern}) and its two longest "
            f"segments are not the two sides of one joint: {found}; name the thigh and shin with thigh=/shin="
        )
    return best, "geometry (the joint between the leg's two longest segments)"


def _joints(model, b: int) -> range:
    return range(model.body_jntadr[b], model.body_jntadr[b] + model.body_jntnum[b])


def _foot_site(model: mujoco.MjModel, data: mujoco.MjData, b: int) -> int | None:
    """The site that marks foot body ``b``'s foot: a named site of ``b`` inside the bounding sphere of
    its lowest collision geom at ``qpos0``, the nearest to that geom's centre (the Go1's ``FL`` site, at
    its foot sphere's centre); ``None`` without one."""
    geoms = [g for g in range(model.body_geomadr[b], model.body_geomadr[b] + model.body_geomnum[b])]
    geoms = [g for g in geoms if _collides(model, g)]
    if not geoms:
        return None
    foot = min(geoms, key=lambda g: _bottom(model, data, g))
    near = []
    for i in range(model.nsite):
        if model.site_bodyid[i] != b or not model.site(i).name:
            continue
        d = float(np.linalg.norm(model.site_pos[i] - model.geom_pos[foot]))
        if d <= model.geom_rbound[foot] + 1e-9:
            near.append((d, i))
    return min(near)[1] if near else None


def _leg(model, data, side: str, chain, thigh_pattern, shin_pattern, where: str) -> Leg:
    names = [model.body(b).name for b in chain]
    foot = chain[-1]

    def foot_point(b: int) -> np.ndarray:
        """From ``b``'s joint to its lowest-reaching collision geom (a foot inside the body), in its frame."""
        geoms = [g for g in range(model.body_geomadr[b], model.body_geomadr[b] + model.body_geomnum[b])]
        geoms = [g for g in geoms if _collides(model, g)] or geoms
        if not geoms:
            return np.zeros(3)
        far = max(geoms, key=lambda g: np.linalg.norm(model.geom_pos[g] - _ref(model, b)))
        return model.geom_pos[far] - _ref(model, b)

    if thigh_pattern is not None:
        t = _match(model, chain, thigh_pattern, "thigh", side, where)
        if shin_pattern is not None:
            s = _match(model, chain, shin_pattern, "shin", side, where)
        elif t == foot:
            raise ValueError(f"{where}: thigh={thigh_pattern!r} is the {side} foot {names[-1]!r}: no knee below it")
        else:
            s = chain[chain.index(t) + 1]
        why = "override"
    elif shin_pattern is not None:
        s = _match(model, chain, shin_pattern, "shin", side, where)
        if s == chain[0]:
            raise ValueError(f"{where}: shin={shin_pattern!r} is the {side} leg's first body: no thigh above it")
        t, why = chain[chain.index(s) - 1], "override"
    else:
        s, why = _knee(model, chain, foot_point, side, where)
        if s == chain[0]:
            raise ValueError(
                f"{where}: the {side} leg's knee ({why}) is on {names[0]!r}, the root's child: there is no thigh "
                "between the root and the knee; name it with thigh="
            )
        t = chain[chain.index(s) - 1]
    if chain.index(s) != chain.index(t) + 1:
        raise ValueError(
            f"{where}: the {side} leg's shin {model.body(s).name!r} must be the thigh {model.body(t).name!r}'s child "
            f"on the leg ({', '.join(names)})"
        )
    thigh_length = float(np.linalg.norm(_offset(model, t, s)))
    if thigh_length == 0.0:
        raise ValueError(
            f"{where}: the {side} thigh {model.body(t).name!r} has zero length: its child {model.body(s).name!r}'s "
            f"joint sits at its own joint ({why}); name the thigh with thigh="
        )
    if s == foot:  # the shin holds the foot: up to its foot site, else thickness only
        site = _foot_site(model, data, s)
        if site is not None:
            shin_length = float(np.linalg.norm(model.site_pos[site] - _ref(model, s)))
            if shin_length > 0.0:
                return Leg(
                    side,
                    tuple(names),
                    names[-1],
                    model.body(t).name,
                    model.body(s).name,
                    thigh_length,
                    shin_length,
                    None,
                    why,
                    model.site(site).name,
                )
        d = foot_point(s)
        if not np.any(d):
            raise ValueError(
                f"{where}: the {side} shin {model.body(s).name!r} is the foot and has no geom away from its joint: "
                "no axis for it"
            )
        axis = "xyz"[int(np.argmax(np.abs(d)))]
        return Leg(side, tuple(names), names[-1], model.body(t).name, model.body(s).name, thigh_length, None, axis, why)
    child = chain[chain.index(s) + 1]
    shin_length = float(np.linalg.norm(_offset(model, s, child)))
    if shin_length == 0.0:
        raise ValueError(
            f"{where}: the {side} shin {model.body(s).name!r} has zero length: its child {model.body(child).name!r}'s "
            f"joint sits at its own joint; name the shin with shin="
        )
    return Leg(
        side, tuple(names), names[-1], model.body(t).name, model.body(s).name, thigh_length, shin_length, None, why
    )
