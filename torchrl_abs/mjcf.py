"""The files an MJCF reads, and what to do when one of them is missing.

A robot's MJCF names mesh files beside it (``<compiler meshdir>``). A clone that lacks one (a
snapshot that stored a file empty, a Git LFS pointer never pulled) does not compile, and MuJoCo's
message names a path it guessed. :func:`missing_meshes` names every absent or empty file first;
:func:`drop_missing_meshes` is the documented stand-in: the geoms that use such a mesh are removed
(with the mesh asset), which changes that body's contacts and its picture, never its inertial
when the body has an explicit ``<inertial>`` (the Unitree robots' bodies all do). A run that used
it records :func:`stand_in_record` so nobody mistakes it for the complete robot.
"""

from __future__ import annotations

import logging
import os
import warnings

import mujoco

from torchrl_abs.choices import MISSING_MESHES

# Gymnasium's HalfCheetah sets <compiler settotalmass="14">, and the project compiles it as
# Gymnasium does (its edited bodies rescaled to 14 kg; the mass family keeps the total it sets):
# recent MuJoCo releases warn on every compile and XML export of such a spec, a warning about Gymnasium's
# file that no user can act on. Only that message is silenced; any other warning still shows.
warnings.filterwarnings("ignore", message="compiler attribute 'settotalmass' is deprecated", category=UserWarning)

__all__ = [
    "MISSING_MESHES",
    "drop_missing_meshes",
    "drop_render_assets",
    "mesh_files",
    "missing_meshes",
    "missing_meshes_error",
    "route_mujoco_warnings",
    "stand_in_record",
]

#: what to do with a mesh file that is absent or empty: ``error`` (default) names it and stops;
#: ``drop`` removes the geoms that use it (and the mesh), recorded in the run's config and result


def drop_render_assets(spec: mujoco.MjSpec) -> int:
    """Remove what only a renderer reads from ``spec``, in place: its textures (a skybox, a floor's
    grid), with the materials' references to them. The physics is untouched (no compiled field that
    ``mj_step`` reads depends on a texture), and so is every geom's colour; a picture of the compiled
    model shows flat materials. Returns how many textures were removed.

    dm_control's suite (``common/skybox.xml``) gives every robot an 800 x 800 gradient skybox: 11.5 MB
    in every compiled copy of the model, 100 times the walker's physics, so that a cache of compiled
    bodies or a batch of worlds with a body each would hold gigabytes of pictures."""
    textures = list(spec.textures)
    for texture in textures:
        spec.delete(texture)
    for material in spec.materials:
        material.textures = [""] * len(material.textures)
    return len(textures)


def mesh_files(spec: mujoco.MjSpec) -> dict[str, str]:
    """The mesh files a spec reads: the name its MJCF gives each (``file``) -> the file's absolute path."""
    out = {}
    base = os.path.join(spec.modelfiledir or "", spec.meshdir or "")
    for mesh in spec.meshes:
        if mesh.file:
            out[mesh.file] = mesh.file if os.path.isabs(mesh.file) else os.path.abspath(os.path.join(base, mesh.file))
    return out


def missing_meshes(spec: mujoco.MjSpec) -> list[dict]:
    """One record per mesh whose file is absent or empty: ``mesh`` (asset name), ``file`` (as the MJCF
    names it), ``path`` (absolute), ``geoms`` (how many geoms use it) and ``bodies`` (theirs)."""
    out = []
    for mesh in spec.meshes:
        if not mesh.file:
            continue
        base = os.path.join(spec.modelfiledir or "", spec.meshdir or "")
        path = os.path.abspath(mesh.file if os.path.isabs(mesh.file) else os.path.join(base, mesh.file))
        if os.path.isfile(path) and os.path.getsize(path) > 0:
            continue
        name = mesh.file
        if os.path.isabs(name) and os.path.dirname(name) == os.path.abspath(spec.modelfiledir or "."):
            # MuJoCo's parser makes a file it cannot find in meshdir absolute, beside the MJCF:
            # name the place the MJCF means, in meshdir
            name = os.path.basename(name)
            path = os.path.abspath(os.path.join(base, name))
        users = [g for g in spec.geoms if g.type == mujoco.mjtGeom.mjGEOM_MESH and g.meshname == mesh.name]
        bodies = sorted({g.parent.name for g in users})
        out.append({"mesh": mesh.name, "file": name, "path": path, "geoms": len(users), "bodies": bodies})
    return out


def missing_meshes_error(where: str, missing: list[dict], get_it: str | None = None) -> ValueError:
    """The error for a model with missing mesh files: every file, its geoms, and the two ways on."""
    files = "; ".join(
        f"{m['path']} ({'empty' if os.path.isfile(m['path']) else 'absent'}; mesh {m['mesh']!r}, "
        f"{m['geoms']} geom{'s' * (m['geoms'] != 1)} of {', '.join(m['bodies']) or 'no body'})"
        for m in missing
    )
    fix = f"{get_it}, or " if get_it else "supply the files, or "
    return ValueError(
        f"{where}: {len(missing)} mesh file{'s' * (len(missing) != 1)} missing: {files}. {fix}run without the "
        "geoms that use them with missing_meshes='drop' (--missing-meshes drop): a stand-in that changes "
        "those bodies' contacts and pictures, recorded in the run's config and result"
    )


def drop_missing_meshes(spec: mujoco.MjSpec, missing: list[dict] | None = None) -> list[dict]:
    """Remove, in place, the geoms using a missing mesh file and the mesh assets themselves; returns
    the records of :func:`missing_meshes` that were dropped. A body that held only such geoms keeps
    its inertial: ValueError if it had none (its mass came from the lost mesh)."""
    missing = missing_meshes(spec) if missing is None else missing
    names = {m["mesh"] for m in missing}
    for geom in [g for g in spec.geoms if g.type == mujoco.mjtGeom.mjGEOM_MESH and g.meshname in names]:
        body = geom.parent
        if not body.explicitinertial:
            raise ValueError(
                f"body {body.name!r} takes its mass from mesh {geom.meshname!r}, whose file is missing: "
                "dropping the geom would change its dynamics, not only its contacts; supply the file"
            )
        spec.delete(geom)
    for mesh in [m for m in spec.meshes if m.name in names]:
        spec.delete(mesh)
    return missing


def stand_in_record(dropped: list[dict]) -> list[dict]:
    """What a run records about its stand-ins (JSON): per dropped mesh, its file and what lost it."""
    return [
        {"stand_in": "drop", "mesh": m["mesh"], "file": m["file"], "geoms_dropped": m["geoms"], "bodies": m["bodies"]}
        for m in dropped
    ]


_seen_warnings: set[str] = set()


def _log_warning(message: str) -> None:
    """MuJoCo's warning, logged: the first of each kind at WARNING, repeats at DEBUG (an attack's
    unstable bodies warn once per episode; they are counted in its results anyway)."""
    message = message.strip()
    kind = message.split(".")[0]
    level = logging.DEBUG if kind in _seen_warnings else logging.WARNING
    _seen_warnings.add(kind)
    logging.getLogger("mujoco").log(level, "MuJoCo: %s", message)


def route_mujoco_warnings() -> None:
    """Send MuJoCo's warnings to :mod:`logging` (the ``"mujoco"`` logger) instead of stdout and a
    ``MUJOCO_LOG.TXT`` in the working directory, unless a hook is installed already. The recipes
    and the Gymnasium workers call it; a world's arena overflow still raises
    :class:`~torchrl_abs.envs.worlds.ArenaOverflowError`."""
    if mujoco.get_mju_user_warning() is None:
        mujoco.set_mju_user_warning(_log_warning)
