"""Standalone MJCF export at full floating-point precision.

``MjSpec.to_xml`` writes about six significant digits, so a model reloaded from its output
differs from the compiled spec in the sixth digit: enough to make a chaotic walker's
trajectory diverge from ours. :func:`spec_to_xml` takes ``to_xml``'s document (which is
written in the compiled form: ``fromto`` resolved to ``pos``/``quat``/``size``, angles in
radians) and rewrites the geometric attributes of every body, geom, joint and site with the
shortest decimal that round-trips the compiled double (Python's ``repr``).

:func:`export_run` writes the strongest body of any finished run (an attack run folder's
``delta_best``, a robustness card's strongest body) as such a scene, rebuilt from what the run
recorded (``torchrl-abs export RUN_FOLDER OUT.xml``).
"""

from __future__ import annotations

import filecmp
import glob
import importlib
import json
import logging
import os
import shutil
import xml.etree.ElementTree as ET

import mujoco
import numpy as np

from torchrl_abs.io import RunFolder, atomic_write, load_attack_result
from torchrl_abs.mjcf import mesh_files
from torchrl_abs.robots import get_robot, prepare_robot

__all__ = ["EXPORT_WHICH", "export_run", "mesh_files", "spec_to_xml", "write_model"]

_log = logging.getLogger(__name__)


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


#: the bodies :func:`export_run` writes: the run's strongest (``best``) or the robot it started from
EXPORT_WHICH = ("best", "nominal")


def export_run(
    run_folder: str | os.PathLike,
    out_xml: str | os.PathLike,
    *,
    which: str = "best",
    card: str | None = None,
    force: bool = False,
    asset_root: str | os.PathLike | None = None,
) -> dict:
    """Write the strongest body of a finished run as a standalone MJCF (:func:`write_model`: the mesh
    files it reads copied into ``meshes/`` beside ``out_xml``), which ``mujoco.MjModel.from_xml_path``
    loads on its own and reproduces bit for bit as the run built it.

    Args:
        run_folder: an attack run folder (``config.json``, ``result.json``: its ``delta_best``), a
            robustness folder (``recipes/robustness.py --out``), one policy's folder in it, or a card
            (``card-<attack>-eps<eps>.json``: its ``strongest`` body). The robot and its space are
            rebuilt from the run's ``config.json`` (a card's: its attack run's, beside it): robot,
            ``register``, ``asset_root``, ``missing_meshes``, attack and eps.
        out_xml: the file to write; an existing one is refused unless ``force``.
        which: ``"best"`` (default): the run's strongest body; ``"nominal"``: delta = 0, the robot as
            the run built it (the same files, the same stand-ins), to compare with.
        card: in a robustness folder with several cards, which one: ``"POLICY"`` (its only card) or
            ``"POLICY@EPS"`` (``"vanilla@0.05"``).
        force: overwrite ``out_xml`` and mesh files of the same name that differ.
        asset_root: the upstream clone of a robot read from one (h1, h1-2, g1), when it is no longer
            where the run recorded it.

    Returns:
        What was written: ``out``, ``robot``, ``attack``, ``eps``, ``which``, ``source`` (where the
        delta comes from), ``delta``, ``files`` (the mesh files copied) and ``notes`` (what the MJCF
        does not hold: an action latency; stand-ins that differ from the run's).

    Raises:
        ValueError: naming the folder and what is missing (no result, no config, a card to choose,
            a robot that cannot be rebuilt, a delta that does not fit the space, an existing file);
            nothing is written then.
    """
    if which not in EXPORT_WHICH:
        raise ValueError(f"which must be one of {list(EXPORT_WHICH)}, got {which!r}")
    found = _run_body(os.fspath(run_folder), card)
    where = found["where"]
    out = os.path.abspath(os.fspath(out_xml))
    _check_out(out, force)
    robot, space = _rebuild_space(found, asset_root)
    delta = [float(x) for x in found["delta"]]
    if len(delta) != space.dim:
        raise ValueError(
            f"{where}: its delta has {len(delta)} components, the {found['attack']} space of {robot!r} at eps "
            f"{found['eps']:g} has {space.dim} ({space.names}): the robot is not the one the run attacked"
        )
    if which == "nominal":
        delta = [0.0] * space.dim
    try:
        built = space.build(delta)
    except ValueError as e:
        raise ValueError(f"{where}: its delta does not build a body: {e}") from None
    notes, warn = [], []
    steps = getattr(space, "latency_steps", lambda d: 0)(delta)
    if steps:
        warn.append(f"action latency of {steps} control steps: not part of an MJCF, apply it in your loop")
    recorded = found.get("stand_ins")
    now = get_robot(robot).stand_ins()
    if recorded is not None and recorded != now:
        warn.append(
            f"stand-ins differ from the run's: the run had {recorded or 'none'}, this machine's robot has "
            f"{now or 'none'} (the exported body has the same delta on the robot as it is here)"
        )
    elif now:
        notes.append(f"stand-ins, as in the run: {now}")
    unsupported = [t.file for t in built.spec.textures if t.file] + [h.file for h in built.spec.hfields if h.file]
    if unsupported:
        raise ValueError(
            f"{where}: the scene reads texture or height-field files ({unsupported}): export copies meshes only"
        )
    files = mesh_files(built.spec)
    clash = _mesh_clashes(out, files, force)
    os.makedirs(os.path.dirname(out), exist_ok=True)
    for path in clash:  # force: write_model copies a file whose size matches only when it is absent
        os.remove(path)
    write_model(built.spec, built.model, out)
    for note in warn:
        _log.warning("export: %s", note)
    for note in notes:
        _log.info("export: %s", note)
    notes = warn + notes
    return {
        "out": out,
        "robot": robot,
        "attack": found["attack"],
        "eps": found["eps"],
        "which": which,
        "source": found["source"] if which == "best" else f"delta = 0 (the nominal robot of {where})",
        "delta": delta,
        "files": sorted(files),
        "notes": notes,
    }


def _rebuild_space(found: dict, asset_root) -> tuple[str, object]:
    """The run's robot (registered and provided as its config says) and its perturbation space."""
    where, config = found["where"], found["config"]
    robot = config.get("robot")
    if not isinstance(robot, str) or not robot:
        raise ValueError(f"{where}: its config names no robot")
    root = os.fspath(asset_root) if asset_root is not None else config.get("asset_root")
    try:
        meshes = config.get("missing_meshes") or "error"
        prepare_robot(robot, register=config.get("register"), asset_root=root, missing_meshes=meshes)
        space = importlib.import_module("torchrl_abs.morphology.physics").perturbation_space(
            robot, found["attack"], found["eps"]
        )
    except (ValueError, FileNotFoundError) as e:
        hint = " (pass the clone's folder with asset_root / --asset-root)" if root else ""
        raise ValueError(f"{where}: its robot {robot!r} cannot be rebuilt: {e}{hint}") from None
    return robot, space


def _mesh_clashes(out: str, files: dict, force: bool) -> list[str]:
    """Mesh files in ``meshes/`` beside ``out`` with a name of ``files`` and other contents; refused
    unless ``force``."""
    folder = os.path.join(os.path.dirname(out), "meshes")
    clash = [
        os.path.join(folder, name)
        for name, src in files.items()
        if os.path.isfile(os.path.join(folder, name))
        and not filecmp.cmp(src, os.path.join(folder, name), shallow=False)
    ]
    if clash and not force:
        shown = ", ".join(clash[:3]) + (f" and {len(clash) - 3} more" if len(clash) > 3 else "")
        raise ValueError(
            f"{out}: {len(clash)} mesh files of the same name and other contents are in {folder} already ({shown}, "
            "another robot's?): write to another folder, or pass force / --force to overwrite them"
        )
    return clash


def _check_out(out: str, force: bool) -> None:
    if os.path.isdir(out):
        raise ValueError(f"{out} is a folder: name the .xml file to write")
    if os.path.exists(out) and not force:
        raise ValueError(f"{out} exists: pass force=True (--force) to overwrite it")
    parent = os.path.dirname(out)
    while parent and not os.path.exists(parent):
        parent = os.path.dirname(parent)
    if parent and not os.path.isdir(parent):
        raise ValueError(f"{out}: {parent} is a file, not a folder")


def _read_json(path: str, what: str) -> dict:
    try:
        with open(path) as f:
            data = json.load(f)
    except FileNotFoundError:
        raise ValueError(f"{what}: no {os.path.basename(path)}") from None
    except (OSError, ValueError) as e:
        raise ValueError(f"{path} is corrupt ({e})") from None
    if not isinstance(data, dict):
        raise ValueError(f"{path} is corrupt (not a JSON object)")
    return data


def _run_body(path: str, card: str | None) -> dict:
    """``where``, ``config`` (the robot's settings), ``attack``, ``eps``, ``delta``, ``source``,
    ``stand_ins`` of an attack run folder or a robustness card."""
    if os.path.isfile(path):
        if not path.endswith(".json"):
            raise ValueError(f"{path} is a file, not a run folder or a card (card-<attack>-eps<eps>.json)")
        return _card_body(path)
    if not os.path.isdir(path):
        raise ValueError(f"run folder {path} does not exist")
    kind = RunFolder(path, "attack").recorded_kind()
    has = {name: os.path.isfile(os.path.join(path, name)) for name in ("config.json", "result.json")}
    # a committed run folder keeps no run.json or state.pt: its config.json and result.json say what it is
    if kind == "attack" or (kind is None and has["result.json"]):
        where = f"attack run {path}"
        config = _read_json(os.path.join(path, "config.json"), where)
        if not os.path.isfile(os.path.join(path, "result.json")):
            raise ValueError(
                f"{where} has not finished: no result.json (resume it with torchrl-abs attack --resume {path})"
            )
        result = load_attack_result(path)[1]
        return {
            "where": where,
            "config": config,
            "attack": result.get("attack", config.get("attack")),
            "eps": float(result.get("eps", config.get("eps"))),
            "delta": result["delta_best"],
            "source": f"the attack's strongest body (delta_best of {os.path.join(path, 'result.json')})",
            "stand_ins": result.get("robot_stand_ins"),
        }
    cards = sorted(glob.glob(os.path.join(path, "card-*.json")) + glob.glob(os.path.join(path, "*", "card-*.json")))
    if not cards:
        if kind is None and has["config.json"]:
            raise ValueError(f"run folder {path} has a config.json but no result.json: the run has not finished")
        what = f"it holds a {kind} run" if kind else "it holds neither config.json and result.json nor card-*.json"
        raise ValueError(
            f"{path} is neither an attack run folder nor a robustness folder ({what}): name an attack run "
            "(its config.json and result.json) or a robustness card"
        )
    names = {}  # card -> (policy, eps): a policy's folder is named after it
    for c in cards:
        eps = os.path.basename(c).rsplit("-eps", 1)[-1].removesuffix(".json")
        names[c] = (os.path.basename(os.path.dirname(os.path.abspath(c))), eps)
    if card is not None:
        name, _, eps = card.partition("@")
        try:
            want = float(eps) if eps else None
        except ValueError:
            raise ValueError(f"card must be POLICY or POLICY@EPS (vanilla@0.05), got {card!r}") from None
        chosen = [c for c, (p, e) in names.items() if p == name and (want is None or _same_eps(e, want))]
    else:
        chosen = cards
    if len(chosen) != 1:
        choices = sorted(f"{p}@{e}" for p, e in names.values())
        what = f"card={card!r} matches {len(chosen)} of its cards" if card else f"it holds {len(cards)} cards"
        raise ValueError(f"robustness folder {path}: {what}; choose one with card / --card: {choices}")
    return _card_body(chosen[0])


def _same_eps(text: str, eps: float) -> bool:
    try:
        return float(text) == eps
    except ValueError:
        return False


def _card_body(path: str) -> dict:
    where = f"robustness card {path}"
    card = _read_json(path, where)
    try:
        strongest, attack, eps = card["strongest"], card["attack"], float(card["eps"])
        delta = strongest["delta"]
    except (KeyError, TypeError, ValueError):
        raise ValueError(
            f"{where} has no strongest body (strongest.delta, attack, eps): not a robustness card"
        ) from None
    run = os.path.join(os.path.dirname(path), f"{attack}-eps{eps:g}")
    config_path = os.path.join(run, "config.json")
    if not os.path.isfile(config_path):
        raise ValueError(
            f"{where}: its attack run {run} has no config.json, which says how to rebuild the robot "
            "(register, asset_root, missing_meshes)"
        )
    config = _read_json(config_path, f"attack run {run}")
    config["robot"] = card.get("robot", config.get("robot"))
    return {
        "where": where,
        "config": config,
        "attack": attack,
        "eps": eps,
        "delta": delta,
        "source": f"the card's strongest body ({strongest.get('source', 'strongest')}, {path})",
        "stand_ins": card.get("robot_stand_ins"),
    }
