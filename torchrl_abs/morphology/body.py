"""A robot's body as a list of parts, and the edit that turns per-part factors into a model.

:class:`BodyModel` reads an MJCF once with :class:`mujoco.MjSpec`, finds its parts (capsules
and cylinders have a length and a thickness, spheres a thickness only), and works out, in
each body's frame, how a change of length moves what hangs off that part. :meth:`BodyModel.build`
then copies the unmodified spec, writes the edits in the spec's own form (``fromto`` stays
``fromto``, ``size``/``pos`` stay ``size``/``pos``) and compiles it: perturbations never
accumulate, and mass and inertia follow from the compiler (density x volume).

The length rule, per capsule or cylinder of a body:

* the *anchor* is the point of the segment nearest to where the body attaches to its parent
  (its first hinge, ball or free joint, else its origin): for a thigh, the hip;
* the segment is stretched about the anchor: each end ``e`` goes to ``e + delta (e - a)``;
* everything else attached to the body (child bodies at their joint anchor, sites, geoms
  that are not lengthened) is assigned to its nearest segment and moved by the stretch of
  the point of that segment nearest to it, so an item at the far end moves with the far end
  and the chain stays connected.

After the edit the root is raised or lowered so that the lowest collidable point keeps the
nominal clearance above the floor (``keep_clearance``); a vertical slide joint whose ``ref``
equals the root height (Gymnasium's Walker2d ``rootz``) keeps that meaning.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from torchrl_abs.morphology.base import BuiltBody, Part, clearance, keep_clearance_of, load_model_spec
from torchrl_abs.morphology.geometry import (
    LENGTH_GEOM_TYPES,
    THICKNESS_GEOM_TYPES,
    body_reference_point,
    closest_point_on_segment,
    geom_segment,
    rotate,
)
from torchrl_abs.robots import Robot, get_robot

__all__ = ["BodyModel"]

_GEOM_TYPE_NAMES = {
    int(mujoco.mjtGeom.mjGEOM_CAPSULE): "capsule",
    int(mujoco.mjtGeom.mjGEOM_CYLINDER): "cylinder",
    int(mujoco.mjtGeom.mjGEOM_SPHERE): "sphere",
}


@dataclass(frozen=True)
class _Segment:
    part_index: int  # index into BodyModel.length_parts
    body_id: int
    anchor: np.ndarray  # (3,) body frame
    axis: np.ndarray  # (3,) unit, body frame
    t_lo: float  # axis coordinate of the segment ends, relative to the anchor
    t_hi: float


@dataclass(frozen=True)
class _Attachment:
    kind: str  # "body" | "site" | "geom"
    index: int  # body, site or geom id
    segment: int  # index into BodyModel._segments
    shift: np.ndarray  # (3,) displacement in the parent body's frame per unit delta


class BodyModel:
    """The parts of one robot and the edit that rescales them. Attack- and eps-agnostic.

    Use :func:`body_model` to get a cached instance per robot.
    """

    def __init__(self, robot: str | Robot, *, render_assets: bool = True):
        self.robot = get_robot(robot)
        self.render_assets = bool(render_assets)
        # the spec is never edited
        self.xml_path, self._spec = load_model_spec(self.robot, render_assets=self.render_assets)
        self.model = self._spec.copy().compile()
        self._check_supported()
        self.parts = self._find_parts()
        if not self.parts:
            raise ValueError(f"robot {self.robot.name!r} has no capsule, cylinder or sphere part")
        self.length_parts = [p for p in self.parts if p.has_length]
        self.thickness_parts = list(self.parts)
        self._segments = self._find_segments()
        self._attachments = self._find_attachments()
        self._roots = [
            b for b in range(1, self.model.nbody) if self.model.body_parentid[b] == 0 and self.model.body_jntnum[b] > 0
        ]
        self._root_z_slides = self._find_root_z_slides()
        self.nominal_clearance = clearance(self.model)

    # ------------------------------------------------------------------ analysis
    def _check_supported(self) -> None:
        if self._spec.frames:
            raise ValueError(f"robot {self.robot.name!r}: MJCF <frame> elements are not supported")

    def _find_parts(self) -> list[Part]:
        m = self.model
        parts = []
        for g in range(m.ngeom):
            if m.geom_bodyid[g] == 0 or int(m.geom_type[g]) not in THICKNESS_GEOM_TYPES:
                continue
            body_id = int(m.geom_bodyid[g])
            geom_name = m.geom(g).name or f"{m.body(body_id).name or f'body{body_id}'}_geom{g}"
            if geom_name in self.robot.exclude_geoms:
                continue
            has_length = int(m.geom_type[g]) in LENGTH_GEOM_TYPES
            parts.append(
                Part(
                    name=self.robot.display_name(geom_name),
                    geom=geom_name,
                    geom_id=g,
                    body=m.body(body_id).name,
                    body_id=body_id,
                    geom_type=_GEOM_TYPE_NAMES[int(m.geom_type[g])],
                    length=2.0 * float(m.geom_size[g, 1]) if has_length else None,
                    thickness=float(m.geom_size[g, 0]),
                )
            )
        names = [p.name for p in parts]
        if len(set(names)) != len(names):
            raise ValueError(f"robot {self.robot.name!r}: part names are not unique: {names}")
        return parts

    def _find_segments(self) -> list[_Segment]:
        segments = []
        for k, part in enumerate(self.length_parts):
            center, axis, half = geom_segment(self.model, part.geom_id)
            p0, p1 = center - half * axis, center + half * axis
            anchor = closest_point_on_segment(body_reference_point(self.model, part.body_id), p0, p1)
            t0, t1 = float((p0 - anchor) @ axis), float((p1 - anchor) @ axis)
            segments.append(_Segment(k, part.body_id, anchor, axis, min(t0, t1), max(t0, t1)))
        return segments

    def _nearest_segment(self, body_id: int, point: np.ndarray) -> tuple[int, np.ndarray] | None:
        best, best_dist, best_shift = None, np.inf, None
        for s, seg in enumerate(self._segments):
            if seg.body_id != body_id:
                continue
            p0, p1 = seg.anchor + seg.t_lo * seg.axis, seg.anchor + seg.t_hi * seg.axis
            nearest = closest_point_on_segment(point, p0, p1)
            dist = float(np.linalg.norm(point - nearest))
            if dist < best_dist:
                # the stretch e -> e + delta (e - a) moves the nearest point by delta (nearest - a)
                best, best_dist, best_shift = s, dist, nearest - seg.anchor
        return None if best is None else (best, best_shift)

    def _find_attachments(self) -> list[_Attachment]:
        m = self.model
        length_geoms = {p.geom_id for p in self.length_parts}
        out = []
        for b in range(1, m.nbody):  # child bodies, at the point where they attach
            parent = int(m.body_parentid[b])
            point = m.body_pos[b] + rotate(m.body_quat[b], body_reference_point(m, b))
            hit = self._nearest_segment(parent, point)
            if hit is not None:
                out.append(_Attachment("body", b, hit[0], hit[1]))
        for s in range(m.nsite):
            hit = self._nearest_segment(int(m.site_bodyid[s]), m.site_pos[s])
            if hit is not None:
                out.append(_Attachment("site", s, hit[0], hit[1]))
        for g in range(m.ngeom):
            if g in length_geoms:
                continue
            hit = self._nearest_segment(int(m.geom_bodyid[g]), m.geom_pos[g])
            if hit is not None:
                out.append(_Attachment("geom", g, hit[0], hit[1]))
        return out

    def _find_root_z_slides(self) -> list[int]:
        """Vertical slide joints of root bodies whose ``ref`` is the body's absolute height."""
        m = self.model
        out = []
        for b in self._roots:
            for j in range(m.body_jntadr[b], m.body_jntadr[b] + m.body_jntnum[b]):
                if (
                    int(m.jnt_type[j]) == int(mujoco.mjtJoint.mjJNT_SLIDE)
                    and np.allclose(np.abs(m.jnt_axis[j]), [0.0, 0.0, 1.0])
                    and m.qpos0[m.jnt_qposadr[j]] != 0.0
                    and np.isclose(m.qpos0[m.jnt_qposadr[j]], m.body_pos[b, 2])
                ):
                    out.append(j)
        return out

    # ------------------------------------------------------------------ editing
    def nominal_spec(self) -> mujoco.MjSpec:
        """A fresh copy of the unmodified spec."""
        return self._spec.copy()

    def build(
        self,
        length_delta: np.ndarray | None = None,
        thickness_delta: np.ndarray | None = None,
        *,
        keep_clearance: bool = True,
    ) -> BuiltBody:
        """Compile the body with lengths ``(1 + length_delta) * length`` and radii likewise.

        Args:
            length_delta: (len(length_parts),) relative length change per length part, or None.
            thickness_delta: (len(thickness_parts),) relative radius change per part, or None.
            keep_clearance: shift the root so the lowest point keeps its nominal height.

        Inputs are trusted here (validation is :class:`BodyShapeSpace`'s job).
        """
        spec = self._spec.copy()
        geoms, bodies, sites = spec.geoms, spec.bodies, spec.sites
        if length_delta is not None:
            self._edit_lengths(geoms, bodies, sites, np.asarray(length_delta, dtype=np.float64))
        if thickness_delta is not None:
            for part, d in zip(self.thickness_parts, np.asarray(thickness_delta, dtype=np.float64), strict=True):
                size = np.array(geoms[part.geom_id].size)
                size[0] += d * size[0]
                geoms[part.geom_id].size = size
        model, shift = spec.compile(), 0.0
        if keep_clearance and self._roots:

            def slides(spec):  # a vertical root slide whose ref is the root height keeps that meaning
                for j in self._root_z_slides:
                    spec.joints[j].ref = float(spec.bodies[int(self.model.jnt_bodyid[j])].pos[2])

            model, shift = keep_clearance_of(spec, model, self._roots, self.nominal_clearance, slides)
        return BuiltBody(spec=spec, model=model, root_shift=float(shift))

    def _edit_lengths(self, geoms, bodies, sites, delta: np.ndarray) -> None:
        for seg in self._segments:
            d = delta[seg.part_index]
            if d == 0.0:
                continue
            geom = geoms[self.length_parts[seg.part_index].geom_id]
            fromto = np.array(geom.fromto)
            if np.isfinite(fromto[0]):
                p0, p1 = fromto[:3], fromto[3:]
                geom.fromto = np.concatenate([p0 + d * (p0 - seg.anchor), p1 + d * (p1 - seg.anchor)])
            else:
                size, pos = np.array(geom.size), np.array(geom.pos)
                size[1] += d * size[1]
                geom.size = size
                geom.pos = pos + d * (pos - seg.anchor)
        for att in self._attachments:
            d = delta[self._segments[att.segment].part_index]
            if d == 0.0:
                continue
            move = d * att.shift
            if att.kind == "body":
                bodies[att.index].pos = np.array(bodies[att.index].pos) + move
            elif att.kind == "site":
                sites[att.index].pos = np.array(sites[att.index].pos) + move
            else:
                geom = geoms[att.index]
                fromto = np.array(geom.fromto)
                if np.isfinite(fromto[0]):
                    geom.fromto = fromto + np.concatenate([move, move])
                else:
                    geom.pos = np.array(geom.pos) + move

    # ------------------------------------------------------------------ reading
    def measure(self, model: mujoco.MjModel) -> tuple[np.ndarray, np.ndarray]:
        """Lengths and thicknesses (m) of the parts in a compiled model of this robot.

        Returns:
            ``(lengths (len(length_parts),), thicknesses (len(thickness_parts),))``.
        """
        lengths = np.array([2.0 * model.geom_size[p.geom_id, 1] for p in self.length_parts])
        thick = np.array([model.geom_size[p.geom_id, 0] for p in self.thickness_parts])
        return lengths, thick
