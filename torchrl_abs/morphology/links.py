"""Body-shape model of robots built from mesh links (the Unitree H1 and most real robots).

A real robot's MJCF describes each link by meshes (visual and collision), an explicit
``<inertial>`` (mass, centre of mass, principal inertia) and the offset of each child body:
there is no capsule whose length could be read. Here a link's *length* is the offset from its
joint to the joint of its child body (the H1's thigh: hip pitch to knee, 0.4 m), and its
*thickness* the largest distance of its collision mesh from that axis. A link with no child body
that holds its foot (a quadruped's calf and its foot sphere: the Go1's ``FL_calf``) ends its length
at a point of its own, ``Link(end=...)``: a site of its body (the Go1's ``FL`` site, at the foot
sphere's centre), else a geom's centre. The same map then moves the foot geom and every site of the
link along its axis (a ``+delta`` calf's foot by ``delta`` times the calf's length, its radius
unchanged by a length change), stretches the calf's own geoms and scales its inertial.

Rescaling a link by ``s_a = 1 + delta_length`` along its axis and ``s_t = 1 + delta_thickness``
across it is the affine map ``x -> a + S (x - a)`` of the link's frame, with ``a`` its joint
and ``S = diag(...)`` holding ``s_a`` on the axis and ``s_t`` on the two others. It moves the
child bodies and sites with it (the chain stays connected), scales the link's meshes (a mesh
that the link shares with other links or geoms is copied once, in the nominal model, so that the
others keep theirs and every body compiles to the same ``mjData`` layout) and maps the inertial
as the same map maps a uniform solid:

* mass: ``m' = m det S = m s_a s_t^2`` (mass proportional to volume, density unchanged);
* centre of mass: ``c' = a + S (c - a)``;
* inertia: with ``Sigma = tr(I)/2 - I`` the second moment of the mass about the centre of
  mass, ``Sigma' = (m'/m) S Sigma S`` and ``I' = tr(Sigma') - Sigma'``. A component along the
  axis scales as ``s_t^2 (m'/m)``, one across it as ``(s_a^2 + s_t^2)/2``-weighted mixtures of
  the other two second moments; the rule is exact for a uniform solid, which the tests check
  against MuJoCo's own inertia of a mesh compiled with inertia from its geometry.

A link whose axis runs along a coordinate axis of its frame (the H1's, the H1-2's) scales its
meshes and boxes with MuJoCo's per-axis ``scale`` and ``size``; a cylinder or capsule along the
axis (the H1-2's collision shapes) takes ``s_a`` on its half-length and ``s_t`` on its radius, and
one across the axis or a sphere keeps its round section, ``s_t`` on all of its sizes (exact for a
thickness change; for a length change such a primitive moves with the map and keeps its size).
A link whose axis is tilted in its frame (the G1's thigh: its knee sits 24 degrees off the hip-yaw
link's z axis) has ``S`` off the diagonal; its meshes get the same map applied to their vertices
(a mesh of ``uservert`` and ``userface``, the nominal faces kept, so every body compiles to the
same layout). A primitive whose frame is off the link's axes (a tilted link's, or a capsule slanted
along a link: the MuJoCo Playground robots' decorative capsules and motor cylinders) takes the map as
a segment does: a capsule's or cylinder's centre and its axis's two ends go where the map sends them
(its half-length times ``|S z|``, its axis turned to ``S z``) and its radius takes ``s_t``, a sphere
``s_t`` (exact along or across the link's axis; for a slanted one, its core segment is exact and its
section stays round); a box must have each axis along or across the link's axis (its sizes then
take ``s_a`` and ``s_t``, exactly), and is refused otherwise. After the edit the root is raised or lowered so
that the lowest point of any collision geom keeps its nominal clearance
above the floor, as for the capsule robots.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from torchrl_abs.morphology.base import BuiltBody, Part, clearance, keep_clearance_of, load_model_spec
from torchrl_abs.morphology.geometry import body_reference_point, rotate
from torchrl_abs.robots import Link, Robot, get_robot

__all__ = ["LinkBodyModel", "scale_inertial"]

_MESH = int(mujoco.mjtGeom.mjGEOM_MESH)
_ROUND = (mujoco.mjtGeom.mjGEOM_CYLINDER, mujoco.mjtGeom.mjGEOM_CAPSULE, mujoco.mjtGeom.mjGEOM_SPHERE)
_SCALABLE = (mujoco.mjtGeom.mjGEOM_MESH, mujoco.mjtGeom.mjGEOM_BOX, *_ROUND)
#: mesh attributes copied into a link's own copy of a mesh (those this MuJoCo has)
_MESH_ATTRS = (
    "file",
    "content_type",
    "inertia",
    "maxhullvert",
    "smoothnormal",
    "material",
    "needsdf",
    "octree_maxdepth",
    "uservert",
    "userface",
    "usernormal",
    "usertexcoord",
    "userfacenormal",
    "userfacetexcoord",
)


def _quat_mat(quat) -> np.ndarray:
    q = np.asarray(quat, dtype=np.float64)
    q = q / np.linalg.norm(q)
    mat = np.zeros(9)
    mujoco.mju_quat2Mat(mat, q)
    return mat.reshape(3, 3)


def scale_inertial(
    mass: float, ipos, iquat, inertia, anchor, scale
) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
    """The inertial of a uniform solid after ``x -> anchor + S (x - anchor)``.

    Args:
        mass, ipos, iquat, inertia: the body's mass, centre of mass, principal-axes quaternion
            (w, x, y, z) and principal moments, in the body's frame.
        anchor: (3,) fixed point of the map; scale: (3,) factors along the frame's axes
            (``S = diag(scale)``), or the (3, 3) symmetric positive-definite ``S`` itself.

    Returns:
        ``(mass, ipos, iquat, inertia)`` of the scaled solid, in the same frame.
    """
    S = np.asarray(scale, dtype=np.float64)
    S = np.diag(S) if S.ndim == 1 else S
    a = np.asarray(anchor, dtype=np.float64)
    R = _quat_mat(iquat)
    full = R @ np.diag(np.asarray(inertia, dtype=np.float64)) @ R.T
    sigma = np.trace(full) / 2.0 * np.eye(3) - full  # second moment about the centre of mass
    ratio = float(np.linalg.det(S))
    sigma = ratio * (S @ sigma @ S.T)
    full = np.trace(sigma) * np.eye(3) - sigma
    moments, axes = np.linalg.eigh((full + full.T) / 2.0)
    if np.linalg.det(axes) < 0:
        axes[:, 0] = -axes[:, 0]
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, axes.flatten())
    return mass * ratio, a + S @ (np.asarray(ipos, dtype=np.float64) - a), quat, moments


@dataclass(frozen=True)
class _LinkInfo:
    part: Part
    body_id: int
    anchor: np.ndarray  # (3,) the link's joint, in its frame
    axis: np.ndarray  # (3,) unit vector its length runs along, in its frame
    axis_index: int | None  # the coordinate axis of the link's frame along ``axis``; None: tilted
    children: tuple[int, ...]  # child body ids
    child: int | None  # the child whose joint ends the link (None: thickness only, or ``end``)
    end: tuple[str, int] | None = None  # ("site" | "geom", id): the foot point that ends the link (Link.end)

    def scale(self, s_length: float, s_thickness: float) -> np.ndarray:
        """(3, 3) ``S``: ``s_length`` along the axis, ``s_thickness`` across it."""
        u = self.axis
        if self.axis_index is not None:  # exactly diagonal
            S = np.full(3, float(s_thickness))
            S[self.axis_index] = float(s_length)
            return np.diag(S)
        return float(s_thickness) * np.eye(3) + (float(s_length) - float(s_thickness)) * np.outer(u, u)


class LinkBodyModel:
    """The links of a mesh robot (``Robot.links``) and the edit that rescales them.

    Implements :class:`~torchrl_abs.morphology.base.ShapeModel`, as :class:`~torchrl_abs.morphology.BodyModel`
    does: ``parts``, ``length_parts``,
    ``thickness_parts``, :meth:`build`, :meth:`measure`, :meth:`nominal_spec`. Use
    :func:`~torchrl_abs.morphology.body_model`, which picks this model for robots with links.
    """

    def __init__(self, robot: str | Robot, *, render_assets: bool = True):
        self.robot = get_robot(robot)
        if not self.robot.links:
            raise ValueError(f"robot {self.robot.name!r} has no links (Robot.links) for a mesh-link body model")
        self.render_assets = bool(render_assets)
        # never edited after __init__
        self.xml_path, self._spec = load_model_spec(self.robot, render_assets=self.render_assets)
        self.model = self._spec.copy().compile()
        self._mesh_cache: dict[int, tuple[np.ndarray, np.ndarray]] = {}  # see _mesh_data
        self._links = self._find_links()
        self._resolve_frames()
        self.parts = [info.part for info in self._links]
        self.length_parts = [info.part for info in self._links if info.part.has_length]
        self.thickness_parts = list(self.parts)
        self._check_meshes()
        if self._own_meshes():  # meshes shared with other links or geoms got their own copies
            self.model = self._spec.copy().compile()
        m = self.model
        self._roots = [b for b in range(1, m.nbody) if m.body_parentid[b] == 0 and m.body_jntnum[b] > 0]
        self.nominal_clearance = clearance(m)

    # ------------------------------------------------------------------ analysis
    def _where(self, link: Link) -> str:
        return f"robot {self.robot.name!r} link {link.body!r}"

    def _find_links(self) -> list[_LinkInfo]:
        m = self.model
        by_name = {m.body(b).name: b for b in range(m.nbody)}
        wanted = {link.body for link in self.robot.links}
        if len(wanted) != len(self.robot.links):
            raise ValueError(f"robot {self.robot.name!r}: links name a body twice")
        infos = []
        for b in range(1, m.nbody):  # MJCF order, as the capsule robots' parts
            name = m.body(b).name
            if name not in wanted:
                continue
            link = next(lk for lk in self.robot.links if lk.body == name)
            infos.append(self._link_info(link, b, by_name))
        missing = sorted(wanted - {m.body(info.body_id).name for info in infos})
        if missing:
            raise ValueError(f"robot {self.robot.name!r}: links name bodies the MJCF does not have: {missing}")
        names = [info.part.name for info in infos]
        if len(set(names)) != len(names):
            raise ValueError(f"robot {self.robot.name!r}: link display names are not unique: {names}")
        return infos

    def _link_info(self, link: Link, b: int, by_name: dict[str, int]) -> _LinkInfo:
        m = self.model
        where = self._where(link)
        anchor = body_reference_point(m, b)
        children = tuple(c for c in range(m.nbody) if c != b and m.body_parentid[c] == b)
        child, end_at = None, None
        if link.length and link.end is not None:  # the length ends at the link's foot (a site, else a geom)
            end_at = self._end_of(link, b, where)
        elif link.length:
            if link.child is not None:
                if link.child not in by_name or by_name[link.child] not in children:
                    raise ValueError(f"{where}: child {link.child!r} is not a child body of the link")
                child = by_name[link.child]
            elif len(children) == 1:
                child = children[0]
            else:
                raise ValueError(
                    f"{where}: a length needs the child body whose joint ends the link; the link has "
                    f"{len(children)} children: name one with Link(child=...), end the length at a site or geom of the "
                    "link (its foot) with Link(end=...), or set Link(length=False)"
                )
        if child is not None or end_at is not None:
            if child is not None:
                end = m.body_pos[child] + rotate(m.body_quat[child], body_reference_point(m, child))
            else:
                end = _end_point(m, end_at)
            offset = end - anchor
            length = float(np.linalg.norm(offset))
            if length == 0.0:
                what = "the child's joint" if child is not None else f"its end {link.end!r}"
                raise ValueError(f"{where}: {what} coincides with the link's joint (zero length)")
            axis = offset / length
        elif link.axis is not None:
            length, axis = None, np.eye(3)["xyz".index(link.axis)]
        else:
            raise ValueError(f"{where}: without a length, the thickness needs an axis: Link(axis='x'|'y'|'z')")
        k = int(np.argmax(np.abs(axis)))
        aligned = abs(abs(axis[k]) - 1.0) <= 1e-9
        geoms = [g for g in range(m.ngeom) if m.geom_bodyid[g] == b]
        collide = [g for g in geoms if m.geom_contype[g] or m.geom_conaffinity[g]]
        if not geoms:
            raise ValueError(f"{where}: the link has no geom")
        part = Part(
            name=link.name,
            geom=link.body,
            geom_id=(collide or geoms)[0],
            body=link.body,
            body_id=b,
            geom_type="mesh",
            length=length,
            thickness=self._radius(m, b, anchor, axis, self._thickness_geoms(m, geoms)),
            geom_ids=tuple(geoms),
        )
        if aligned:
            axis = np.eye(3)[k] * np.sign(axis[k])
        return _LinkInfo(part, b, anchor, axis, k if aligned else None, children, child, end_at)

    def _end_of(self, link: Link, b: int, where: str) -> tuple[str, int]:
        """``Link.end``: a site of body ``b`` of that name, else a geom of it."""
        m = self.model
        for kind, obj, count, body_of in (
            ("site", mujoco.mjtObj.mjOBJ_SITE, m.nsite, m.site_bodyid),
            ("geom", mujoco.mjtObj.mjOBJ_GEOM, m.ngeom, m.geom_bodyid),
        ):
            i = mujoco.mj_name2id(m, obj, link.end)
            if 0 <= i < count and body_of[i] == b:
                return kind, int(i)
        sites = ", ".join(n for i in range(m.nsite) if m.site_bodyid[i] == b and (n := m.site(i).name)) or "none named"
        geoms = ", ".join(n for g in range(m.ngeom) if m.geom_bodyid[g] == b and (n := m.geom(g).name)) or "none named"
        raise ValueError(
            f"{where}: end {link.end!r} is neither a site nor a geom of the link's body (its sites: {sites}; "
            f"its geoms: {geoms})"
        )

    def _resolve_frames(self) -> None:
        """A link's primitive placed by ``fromto`` or an alternative orientation (``zaxis``, ``euler``,
        ...) gets the compiled ``pos``/``quat``/``size`` in the nominal spec, which compile to the same
        values: the edit reads and maps its frame from them."""
        m, quat = self.model, mujoco.mjtOrientation.mjORIENTATION_QUAT
        for info in self._links:
            for g in info.part.geom_ids:
                geom = self._spec.geoms[g]
                if geom.type == mujoco.mjtGeom.mjGEOM_MESH:
                    continue
                if geom.alt.type != quat or not np.isnan(geom.fromto[0]):
                    geom.pos, geom.quat, geom.size = m.geom_pos[g], m.geom_quat[g], m.geom_size[g]
                    geom.alt.type = quat
                    geom.fromto = np.full(6, np.nan)

    @staticmethod
    def _thickness_geoms(model: mujoco.MjModel, geoms) -> list[int]:
        """The geoms a link's thickness is read from: its collision meshes, else its (visual) meshes
        (the H1-2 collides with thin cylinders and draws its meshes), else its collision geoms."""
        collide = [g for g in geoms if model.geom_contype[g] or model.geom_conaffinity[g]]
        meshes = [g for g in geoms if int(model.geom_type[g]) == _MESH]
        return [g for g in collide if g in meshes] or meshes or collide or list(geoms)

    @staticmethod
    def _radius(model: mujoco.MjModel, body: int, anchor: np.ndarray, axis: np.ndarray, geoms) -> float:
        """Largest distance of the geoms' mesh vertices from the line along ``axis`` through ``anchor``."""
        u = np.asarray(axis, dtype=np.float64)
        best = 0.0
        for g in geoms:
            kind, size = int(model.geom_type[g]), model.geom_size[g]
            if kind == _MESH and model.geom_dataid[g] >= 0:
                pts = _mesh_points(model, g)
            else:  # a box: its corners; a round primitive: its rims (and a capsule's tips)
                if kind == int(mujoco.mjtGeom.mjGEOM_BOX):
                    local = np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).reshape(3, -1).T * size
                elif kind == int(mujoco.mjtGeom.mjGEOM_SPHERE):
                    local = np.vstack([np.eye(3), -np.eye(3)]) * size[0]
                else:
                    ring = np.array([[1, 0], [-1, 0], [0, 1], [0, -1]]) * size[0]
                    local = np.array([[x, y, z] for x, y in ring for z in (-size[1], size[1])])
                    if kind == int(mujoco.mjtGeom.mjGEOM_CAPSULE):
                        local = np.vstack([local, [[0, 0, size[1] + size[0]], [0, 0, -size[1] - size[0]]]])
                pts = model.geom_pos[g] + local @ _quat_mat(model.geom_quat[g]).T
            rel = pts - anchor
            best = max(best, float(np.max(np.linalg.norm(rel - np.outer(rel @ u, u), axis=1))))
        return best

    def _check_meshes(self) -> None:
        """Each geom of a link must be a mesh (without refpos/refquat), a box, a cylinder, a capsule or
        a sphere; a link along a coordinate axis scales them per axis (their frames' axes the
        link's, up to a signed permutation), a tilted link maps mesh vertices; a primitive off the
        link's axes takes the segment rule (:meth:`_rule`), a box only along or across the axis."""
        spec = self._spec
        for info in self._links:
            where = f"robot {self.robot.name!r} link {info.part.body!r}"
            for g in info.part.geom_ids:
                geom = spec.geoms[g]
                if geom.type not in _SCALABLE:
                    kind = geom.type.name
                    raise ValueError(
                        f"{where}: geom {g} is a {kind}: a mesh link scales meshes, boxes, cylinders, capsules "
                        "and spheres only"
                    )
                self._rule(info, geom, f"{where}: geom {g}")
                if geom.type == mujoco.mjtGeom.mjGEOM_MESH:
                    mesh = spec.mesh(geom.meshname)
                    if mesh is None:
                        raise ValueError(f"{where}: geom {g} uses mesh {geom.meshname!r}, not in the MJCF")
                    if np.any(np.asarray(mesh.refpos) != 0) or np.any(np.asarray(mesh.refquat) != [1, 0, 0, 0]):
                        raise ValueError(f"{where}: mesh {mesh.name!r} has refpos/refquat, not supported")

    def _own_meshes(self) -> bool:
        """Give every (link, orientation) its own copy of a mesh that other geoms use as well, in the
        nominal spec: a body is then edited by scaling meshes in place, and every body of the robot
        compiles to the same ``mjData`` layout (a new mesh would add bounding-volume nodes, which
        ``mujoco.batch`` refuses within one batch). Returns whether a copy was made."""
        spec = self._spec
        users: dict[str, set] = {}
        for g, geom in enumerate(spec.geoms):
            if geom.type == mujoco.mjtGeom.mjGEOM_MESH:
                users.setdefault(geom.meshname, set()).add(("geom", g))
        groups: dict[tuple, list[int]] = {}
        for info in self._links:
            for g in info.part.geom_ids:
                geom = spec.geoms[g]
                if geom.type == mujoco.mjtGeom.mjGEOM_MESH:
                    if info.axis_index is not None:
                        frame = tuple(self._axes(geom, ""))
                    else:  # vertices mapped in the geom's frame: one copy per frame
                        frame = (*np.asarray(geom.pos).tolist(), *np.asarray(geom.quat).tolist())
                    groups.setdefault((geom.meshname, info.part.body, frame), []).append(g)
        copied = False
        for (mesh_name, owner, _perm), geoms in groups.items():
            if users[mesh_name] == {("geom", g) for g in geoms}:
                continue  # the group is the mesh's only user: scaled in place
            new = self._copy_mesh(spec, spec.mesh(mesh_name), owner, np.ones(3))
            for g in geoms:
                spec.geoms[g].meshname = new
            users[mesh_name] -= {("geom", g) for g in geoms}
            users[new] = {("geom", g) for g in geoms}
            copied = True
        return copied

    def _rule(self, info: _LinkInfo, geom, where: str) -> str:
        """How a geom of a link is scaled: ``"axes"`` (per axis: the link along a coordinate axis, the
        geom's frame the link's up to a signed permutation), ``"vertices"`` (a mesh of a tilted link),
        ``"segment"`` (a capsule, cylinder or sphere off the link's axes) or ``"frame"`` (a box off them
        with each axis along or across the link's axis); ValueError naming the geom otherwise."""
        is_mesh = geom.type == mujoco.mjtGeom.mjGEOM_MESH
        if info.axis_index is not None:
            if is_mesh:
                self._axes(geom, where)  # raises for a rotated mesh
                return "axes"
            try:
                self._axes(geom, where)
                return "axes"
            except ValueError:
                pass
        elif is_mesh:
            return "vertices"
        if geom.type in _ROUND:
            return "segment"
        along = np.abs(_quat_mat(geom.quat).T @ info.axis)  # the link's axis in the geom's frame
        if np.all((np.abs(along - 1.0) <= 1e-9) | (along <= 1e-9)):
            return "frame"
        slant = "is tilted in its frame" if info.axis_index is None else "is not along the geom's axes"
        raise ValueError(
            f"{where} is a {geom.type.name} on a link whose axis {np.round(info.axis, 6).tolist()} {slant}: a box is "
            "scaled only with each of its axes along or across the link's axis (a mesh or a round primitive can be "
            "stretched along any axis)"
        )

    @staticmethod
    def _axes(geom, where: str) -> np.ndarray:
        """``perm`` with geom axis ``j`` along link axis ``perm[j]`` (ValueError if not a permutation)."""
        R = _quat_mat(geom.quat)  # columns: the geom's axes in the link's frame
        perm = np.argmax(np.abs(R), axis=0)
        if sorted(perm) != [0, 1, 2] or not np.allclose(np.abs(R[perm, [0, 1, 2]]), 1.0, atol=1e-9):
            raise ValueError(f"{where}: a geom is rotated off the link's axes; it cannot be scaled per axis")
        return perm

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
        """Compile the robot with link lengths ``(1 + length_delta) * length`` and thicknesses likewise.

        Args:
            length_delta: (len(length_parts),) relative length change per link with a length.
            thickness_delta: (len(thickness_parts),) relative thickness change per link.
            keep_clearance: shift the root so the lowest collision point keeps its nominal height.
        """
        s_len = {p.body_id: 1.0 for p in self.parts}
        s_thick = dict(s_len)
        if length_delta is not None:
            for p, d in zip(self.length_parts, np.asarray(length_delta, dtype=np.float64), strict=True):
                s_len[p.body_id] = 1.0 + float(d)
        if thickness_delta is not None:
            for p, d in zip(self.thickness_parts, np.asarray(thickness_delta, dtype=np.float64), strict=True):
                s_thick[p.body_id] = 1.0 + float(d)
        spec = self._spec.copy()
        for info in self._links:
            S = info.scale(s_len[info.body_id], s_thick[info.body_id])
            if np.array_equal(S, np.eye(3)):
                continue
            self._scale_link(spec, info, S, s_thick[info.body_id])
        model, shift = spec.compile(), 0.0
        if keep_clearance and self._roots:
            model, shift = keep_clearance_of(spec, model, self._roots, self.nominal_clearance)
        return BuiltBody(spec=spec, model=model, root_shift=float(shift))

    def _scale_link(self, spec: mujoco.MjSpec, info: _LinkInfo, S: np.ndarray, s_t: float) -> None:
        a = info.anchor
        body = spec.bodies[info.body_id]
        for c in info.children:
            spec.bodies[c].pos = a + S @ (np.asarray(spec.bodies[c].pos) - a)
        for site in body.sites:
            site.pos = a + S @ (np.asarray(site.pos) - a)
        scaled: set[str] = set()
        for g in info.part.geom_ids:
            geom = spec.geoms[g]
            pos = np.asarray(geom.pos, dtype=np.float64)
            geom.pos = a + S @ (pos - a)
            if geom.meshname in scaled:  # the link's own mesh (see _own_meshes), already mapped
                continue
            rule = self._rule(info, geom, "")
            if rule in ("segment", "frame"):  # a primitive off the link's axes
                self._scale_primitive(geom, info, S, float(s_t), rule)
                continue
            if info.axis_index is None:  # tilted: map the mesh's vertices in the geom's frame
                R = _quat_mat(geom.quat)
                verts, faces = self._mesh_data(g)
                mesh = spec.mesh(geom.meshname)
                mesh.file = ""
                mesh.scale = np.ones(3)
                mesh.uservert = ((verts - pos) @ S.T @ R).astype(np.float32).ravel().tolist()
                mesh.userface = faces.ravel().tolist()
                scaled.add(geom.meshname)
                continue
            perm = self._axes(geom, "")
            Sg = np.diag(S)[perm]  # the factors along the geom's own axes
            if geom.type == mujoco.mjtGeom.mjGEOM_BOX:
                geom.size = np.asarray(geom.size) * Sg
            elif geom.type in _ROUND:
                s_t = float(np.diag(S)[next(i for i in range(3) if i != info.axis_index)])
                along = geom.type != mujoco.mjtGeom.mjGEOM_SPHERE and perm[2] == info.axis_index
                size = np.asarray(geom.size, dtype=np.float64).copy()
                size[0] *= s_t  # the radius
                size[1] *= float(S[info.axis_index, info.axis_index]) if along else s_t  # the half-length
                geom.size = size
            else:
                mesh = spec.mesh(geom.meshname)
                mesh.scale = np.asarray(mesh.scale, dtype=np.float64) * Sg
                scaled.add(geom.meshname)
        if body.explicitinertial:  # else the compiler derives it from the scaled meshes
            if np.isfinite(body.fullinertia[0]):
                raise ValueError(f"robot {self.robot.name!r} link {info.part.body!r}: fullinertia is not supported")
            body.mass, body.ipos, body.iquat, body.inertia = scale_inertial(
                body.mass, body.ipos, body.iquat, body.inertia, a, S
            )

    @staticmethod
    def _scale_primitive(geom, info: _LinkInfo, S: np.ndarray, s_t: float, rule: str) -> None:
        """A primitive off the link's axes (its position already mapped): see :meth:`_rule`."""
        R = _quat_mat(geom.quat)
        size = np.asarray(geom.size, dtype=np.float64).copy()
        if rule == "frame":  # a box, each axis along (s_a) or across (s_t) the link's axis
            geom.size = size * np.sqrt(np.sum((S @ R) ** 2, axis=0))
            return
        size[0] *= s_t  # the radius (a sphere: its only size)
        if geom.type != mujoco.mjtGeom.mjGEOM_SPHERE:
            z = R[:, 2]
            w = S @ z
            n = float(np.linalg.norm(w))
            size[1] *= n  # the half-length: the map of the axis's two ends
            cross = np.cross(z, w / n)
            sin = float(np.linalg.norm(cross))
            if sin > 0.0:  # the axis turns towards the stretched direction
                turn = np.zeros(4)
                mujoco.mju_axisAngle2Quat(turn, cross / sin, float(np.arctan2(sin, z @ (w / n))))
                quat = np.zeros(4)
                mujoco.mju_mulQuat(quat, turn, np.asarray(geom.quat, dtype=np.float64))
                geom.quat = quat
        geom.size = size

    def _mesh_data(self, g: int) -> tuple[np.ndarray, np.ndarray]:
        """Geom ``g``'s mesh in the nominal model: (n, 3) vertices in its body's frame, (f, 3) faces."""
        cache = self._mesh_cache
        if g not in cache:
            m, mesh = self.model, self.model.geom_dataid[g]
            adr, num = m.mesh_faceadr[mesh], m.mesh_facenum[mesh]
            cache[g] = (_mesh_points(m, g), m.mesh_face[adr : adr + num].astype(np.int64))
        return cache[g]

    @staticmethod
    def _copy_mesh(spec: mujoco.MjSpec, mesh, owner: str, scale: np.ndarray) -> str:
        name = f"{mesh.name}@{owner}"
        k = 1
        while spec.mesh(name) is not None:
            k += 1
            name = f"{mesh.name}@{owner}.{k}"
        new = spec.add_mesh()
        for attr in _MESH_ATTRS:
            if hasattr(mesh, attr):
                value = getattr(mesh, attr)
                try:
                    setattr(new, attr, value)
                except (TypeError, ValueError, AttributeError):
                    pass  # an attribute this MuJoCo exposes read-only
        new.name = name
        new.scale = np.asarray(mesh.scale, dtype=np.float64) * scale
        return name

    # ------------------------------------------------------------------ reading
    def measure(self, model: mujoco.MjModel) -> tuple[np.ndarray, np.ndarray]:
        """Lengths and thicknesses (m) of the links in a compiled model of this robot."""
        lengths = []
        for info in self._links:
            if info.child is not None:
                c = info.child
                end = model.body_pos[c] + rotate(model.body_quat[c], body_reference_point(model, c))
            elif info.end is not None:
                end = _end_point(model, info.end)
            else:
                continue
            lengths.append(float(np.linalg.norm(end - info.anchor)))
        thick = []
        for info in self._links:
            geoms = self._thickness_geoms(model, info.part.geom_ids)
            thick.append(self._radius(model, info.body_id, info.anchor, info.axis, geoms))
        return np.array(lengths), np.array(thick)


def _end_point(model: mujoco.MjModel, end: tuple[str, int]) -> np.ndarray:
    """Where a link's ``Link.end`` sits in its body's frame: the site's position or the geom's centre."""
    kind, i = end
    return (model.site_pos[i] if kind == "site" else model.geom_pos[i]).astype(np.float64)


def _mesh_points(model: mujoco.MjModel, g: int) -> np.ndarray:
    """(n, 3) vertices of geom ``g``'s mesh in its body's frame."""
    mesh = model.geom_dataid[g]
    adr, num = model.mesh_vertadr[mesh], model.mesh_vertnum[mesh]
    verts = model.mesh_vert[adr : adr + num].astype(np.float64)
    return model.geom_pos[g] + verts @ _quat_mat(model.geom_quat[g]).T
