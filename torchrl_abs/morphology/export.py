"""Standalone MJCF export at full floating-point precision.

``MjSpec.to_xml`` writes about six significant digits, so a model reloaded from its output
differs from the compiled spec in the sixth digit: enough to make a chaotic walker's
trajectory diverge from ours. :func:`spec_to_xml` takes ``to_xml``'s document (which is
written in the compiled form: ``fromto`` resolved to ``pos``/``quat``/``size``, angles in
radians) and rewrites the geometric attributes of every body, geom, joint and site with the
shortest decimal that round-trips the compiled double (Python's ``repr``).
"""

from __future__ import annotations

import os
import shutil
import xml.etree.ElementTree as ET

import mujoco
import numpy as np

from torchrl_abs.io import atomic_write
from torchrl_abs.mjcf import mesh_files

__all__ = ["mesh_files", "spec_to_xml", "write_model"]


def _fmt(values) -> str:
    return " ".join(repr(float(v)) for v in np.atleast_1d(values))


def _rewrite(element: ET.Element, attr: str, values: np.ndarray, *, always: bool = False) -> None:
    """Write ``values`` into ``attr`` at full precision, keeping the number of components.

    ``always`` also adds an attribute that ``to_xml`` left out (it drops values that print
    as zero at six digits, such as 1e-36): safe for pos/quat/axis, whose compiled values an
    explicit attribute reproduces exactly; not for ``range``, whose presence means limits.
    """
    values = np.atleast_1d(values)
    if attr in element.attrib:
        element.attrib[attr] = _fmt(values[: len(element.attrib[attr].split())])
    elif always:
        element.attrib[attr] = _fmt(values)


def spec_to_xml(spec: mujoco.MjSpec, model: mujoco.MjModel) -> str:
    """MJCF text of ``spec`` whose geometry reloads bit-for-bit as ``model``.

    Args:
        spec: a spec that has been compiled into ``model``.
        model: the compiled model.
    """
    root = ET.fromstring(spec.to_xml())
    worldbody = root.find("worldbody")
    if worldbody is None:
        raise ValueError("spec has no worldbody")
    bodies = list(worldbody.iter("body"))
    geoms = list(worldbody.iter("geom"))
    joints = [e for e in worldbody.iter() if e.tag in ("joint", "freejoint")]
    sites = list(worldbody.iter("site"))
    counts = (len(bodies), len(geoms), len(joints), len(sites))
    expected = (model.nbody - 1, model.ngeom, model.njnt, model.nsite)
    if counts != expected:
        raise ValueError(f"to_xml element counts {counts} do not match the model {expected}")
    for b, el in enumerate(bodies, start=1):
        _rewrite(el, "pos", model.body_pos[b], always=True)
        _rewrite(el, "quat", model.body_quat[b], always=True)
        inertial = el.find("inertial")  # written when the compiler set the inertia (e.g. settotalmass)
        if inertial is not None:
            _rewrite(inertial, "pos", model.body_ipos[b], always=True)
            _rewrite(inertial, "quat", model.body_iquat[b], always=True)
            _rewrite(inertial, "mass", model.body_mass[b])
            _rewrite(inertial, "diaginertia", model.body_inertia[b])
    mesh_type = int(mujoco.mjtGeom.mjGEOM_MESH)
    for g, el in enumerate(geoms):
        if int(model.geom_type[g]) == mesh_type:
            # the compiled pose of a mesh geom includes the mesh's recentring, which the compiler
            # applies again on reload: write the spec's own pose, as the compiler first saw it
            _rewrite(el, "pos", spec.geoms[g].pos, always=True)
            _rewrite(el, "quat", spec.geoms[g].quat, always=True)
            continue
        _rewrite(el, "pos", model.geom_pos[g], always=True)
        _rewrite(el, "quat", model.geom_quat[g], always=True)
        _rewrite(el, "size", model.geom_size[g])
    for g, el in enumerate(geoms):  # physical parameters (torchrl_abs.morphology.physics), as the spec holds them
        _rewrite(el, "friction", spec.geoms[g].friction)
        _rewrite(el, "density", spec.geoms[g].density)
        _rewrite(el, "mass", spec.geoms[g].mass)
    for b, el in enumerate(bodies, start=1):
        inertial = el.find("inertial")
        if inertial is not None and spec.bodies[b].explicitinertial:
            _rewrite(inertial, "mass", spec.bodies[b].mass)
            _rewrite(inertial, "diaginertia", spec.bodies[b].inertia)
            _rewrite(inertial, "fullinertia", spec.bodies[b].fullinertia)
    asset = root.find("asset")
    if asset is not None:  # a scaled mesh (mesh links): its scale, or its mapped vertices, at full precision
        for el in asset.iter("mesh"):
            mesh = spec.mesh(el.attrib.get("name", ""))
            if mesh is not None and "scale" in el.attrib:
                el.attrib["scale"] = _fmt(mesh.scale)
            if mesh is not None and "vertex" in el.attrib and len(mesh.uservert):
                # float32 values, as MuJoCo stores them: repr of each round-trips
                el.attrib["vertex"] = _fmt(np.asarray(mesh.uservert, dtype=np.float32))
    for j, el in enumerate(joints):
        if int(model.jnt_type[j]) == int(mujoco.mjtJoint.mjJNT_FREE):
            continue
        _rewrite(el, "pos", model.jnt_pos[j], always=True)
        _rewrite(el, "axis", model.jnt_axis[j], always=True)
        _rewrite(el, "range", model.jnt_range[j])
        if int(model.jnt_type[j]) in (int(mujoco.mjtJoint.mjJNT_SLIDE), int(mujoco.mjtJoint.mjJNT_HINGE)):
            _rewrite(el, "ref", model.qpos0[model.jnt_qposadr[j]], always=True)
    for j, el in enumerate(joints):
        _rewrite(el, "damping", spec.joints[j].damping)
        _rewrite(el, "armature", spec.joints[j].armature)
        _rewrite(el, "frictionloss", spec.joints[j].frictionloss)
    actuators = root.find("actuator")
    if actuators is not None:
        for a, el in enumerate(list(actuators)):
            act = spec.actuators[a]
            _rewrite(el, "gear", act.gear)
            _rewrite(el, "gainprm", act.gainprm)
            _rewrite(el, "biasprm", act.biasprm)
            _rewrite(el, "kp", act.gainprm[0])
            _rewrite(el, "kv", -act.biasprm[2])
    for s, el in enumerate(sites):
        _rewrite(el, "pos", model.site_pos[s], always=True)
        _rewrite(el, "quat", model.site_quat[s], always=True)
        _rewrite(el, "size", model.site_size[s])
    return ET.tostring(root, encoding="unicode")


def write_model(spec: mujoco.MjSpec, model: mujoco.MjModel, path: str, *, assets: str = "meshes") -> str:
    """Write :func:`spec_to_xml` to ``path`` as a scene that loads on its own with
    ``mujoco.MjModel.from_xml_path``: the mesh files it reads are copied into the folder ``assets``
    beside it (the MJCF's ``meshdir`` points there). Each file is written whole or not at all."""

    text = spec_to_xml(spec, model)
    files = mesh_files(spec)
    if files:
        root = ET.fromstring(text)
        compiler = root.find("compiler")
        if compiler is None:
            compiler = ET.Element("compiler")
            root.insert(0, compiler)
        compiler.attrib["meshdir"] = assets + "/"
        text = ET.tostring(root, encoding="unicode")
        folder = os.path.join(os.path.dirname(os.path.abspath(path)), assets)
        os.makedirs(folder, exist_ok=True)
        for name, src in files.items():
            dst = os.path.join(folder, name)
            os.makedirs(os.path.dirname(dst), exist_ok=True)
            if os.path.isfile(dst) and os.path.getsize(dst) == os.path.getsize(src):
                continue  # already there (a resumed run)
            tmp = dst + ".tmp"
            shutil.copyfile(src, tmp)
            os.replace(tmp, dst)
    return atomic_write(path, text)
