"""Files the project writes: atomic writes, run folders that know their kind, provenance.

Every file is written whole or not at all (:func:`atomic_write`: a temporary file in the same
folder, then ``os.replace``). A run folder (:class:`RunFolder`) records what kind of run it
holds and which code produced it in ``run.json``; a recipe refuses a folder of another kind
or one that is not a run, and a second process working in the same folder is refused while
the first holds its lock.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import json
import os
import platform
import subprocess
import sys
import tempfile
from importlib import metadata
from typing import Any

from torchrl_abs.version import __version__

__all__ = [
    "ASSET_ROOT",
    "RunFolder",
    "atomic_write",
    "check_output_file",
    "check_output_folder",
    "expand_paths",
    "float_environment",
    "load_attack_result",
    "note_asset_root",
    "portable",
    "provenance",
    "write_json",
]

RUN_FILE = "run.json"
LOCK_FILE = ".lock"


def atomic_write(path: str | os.PathLike, data: str | bytes) -> str:
    """Write ``data`` to ``path`` whole or not at all (the old file stays until the new one is complete)."""
    path = os.fspath(path)
    folder = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(dir=folder, prefix=".tmp-", suffix="-" + os.path.basename(path))
    try:
        os.fchmod(fd, 0o666 & ~_umask())  # mkstemp makes 0600; a written file gets the usual mode
        with os.fdopen(fd, "wb") as f:
            f.write(data.encode() if isinstance(data, str) else data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException as e:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        if isinstance(e, OSError) and e.errno == errno.ENOSPC:
            raise OSError(
                errno.ENOSPC, f"no space left on the device writing {path}; the previous file is intact"
            ) from e
        raise
    return path


def check_output_file(path: str | os.PathLike, flag: str) -> str:
    """``path`` (absolute) if a file can be written there, else ValueError naming ``flag``: not a
    folder, not under a file, in a folder (or the first existing folder above it) this process
    may write. Writes nothing: call it before the long work whose result goes there."""
    path = os.path.abspath(os.fspath(path))
    if os.path.isdir(path):
        raise ValueError(f"{flag}: {path} is a folder; give a file name")
    _check_writable_above(path, flag)
    return path


def check_output_folder(path: str | os.PathLike, flag: str = "out") -> str:
    """``path`` (absolute) if a run folder can be made or used there, else ValueError naming
    ``flag``, the path and why: it is a file, it lies under a file, or this process may not write
    into it (or into the first existing folder above it). Writes nothing: every command calls it
    (through :meth:`RunFolder.check_path`) before its long work."""
    full = os.path.abspath(os.fspath(path))
    if os.path.exists(full) and not os.path.isdir(full):
        raise ValueError(f"{flag} {os.fspath(path)} is a file, not a folder: give a folder")
    if os.path.isdir(full):
        if not os.access(full, os.W_OK | os.X_OK):
            raise ValueError(f"{flag}: cannot write into {full} (permission denied)")
    else:
        _check_writable_above(full, flag)
    return full


def _check_writable_above(path: str, flag: str) -> None:
    """The first existing folder above the absolute ``path`` is a folder this process may write."""
    parent = os.path.dirname(path)
    while not os.path.exists(parent):
        parent = os.path.dirname(parent)
    if not os.path.isdir(parent):
        raise ValueError(f"{flag}: {path} lies under {parent}, which is a file")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise ValueError(f"{flag}: cannot write into {parent} (permission denied)")


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


#: how a recorded path names the asset root it lies under (``--asset-root``, a robot read from its files)
ASSET_ROOT = "{asset_root}"
_ASSET_ROOTS: list[str] = []  # the asset roots robots were read from in this process, longest first


def note_asset_root(path: str | os.PathLike) -> None:
    """Say that robots are read from the folder ``path``: files under it are recorded as
    ``{asset_root}/...`` (:func:`portable`)."""
    root = os.path.abspath(os.fspath(path)).rstrip(os.sep)
    if root and root != os.sep and root not in _ASSET_ROOTS:
        _ASSET_ROOTS.append(root)
        _ASSET_ROOTS.sort(key=len, reverse=True)


def portable(value: Any, *, base: str | None = None) -> Any:
    """``value`` (JSON data: strings, lists, dicts) with this machine's absolute paths made portable, as
    run folders record them: a path under an asset root (:func:`note_asset_root`) as
    ``{asset_root}/REL``, a path under ``base`` (default: the working directory, the repository for
    the project's own runs) as ``./REL``, and an asset root itself relative to ``base``. Paths
    elsewhere stay as they are. :func:`expand_paths` reads them back."""
    base = os.path.abspath(base or os.getcwd()).rstrip(os.sep)
    if isinstance(value, str):
        for root in _ASSET_ROOTS:
            if value == root:
                return os.path.relpath(root, base)
            value = value.replace(root + os.sep, ASSET_ROOT + "/")
        return value.replace(base + os.sep, "./")
    if isinstance(value, dict):
        return {k: portable(v, base=base) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [portable(v, base=base) for v in value]
    return value


def expand_paths(text: str | None, asset_root: str | None = None, *, what: str = "path") -> str | None:
    """A recorded ``text`` (a path or a policy spec, :func:`portable`) with this machine's paths:
    ``{asset_root}/`` as ``asset_root`` (absolute), a leading ``./`` (after a ``kind:`` prefix or an
    ``=``) as the working directory. ValueError naming ``what`` when the text needs an asset root and
    none is given."""
    if not isinstance(text, str):
        return text
    if ASSET_ROOT in text:
        if asset_root is None:
            raise ValueError(f"{what}: {text!r} lies under its robot's asset root: pass it with --asset-root")
        text = text.replace(ASSET_ROOT + "/", os.path.abspath(os.fspath(asset_root)).rstrip(os.sep) + os.sep)
    cwd = os.getcwd().rstrip(os.sep) + os.sep
    for lead in ("", ":", "="):
        if lead == "":
            text = cwd + text[2:] if text.startswith("./") else text
        else:
            text = text.replace(lead + "./", lead + cwd)
    return text


def write_json(path: str | os.PathLike, payload: Any) -> str:
    """``payload`` as JSON at ``path``, written whole (:func:`atomic_write`), with this machine's paths
    made portable (:func:`portable`)."""
    return atomic_write(path, json.dumps(portable(payload), indent=2) + "\n")


def load_attack_result(path: str | os.PathLike) -> tuple[str, dict]:
    """The one reader of an attack's ``result.json`` (or its run folder ``path``): ``(file, the
    mapping)``, checked to hold an attack's result (its ``delta_best``, a list).
    ValueError naming the file when it is missing, unreadable or not an attack's result.
    :meth:`torchrl_abs.attack.AttackResult.load` makes it an object."""
    path = os.fspath(path)
    file = os.path.join(path, "result.json") if os.path.isdir(path) else path
    try:
        with open(file) as f:
            result = json.load(f)
    except FileNotFoundError:
        raise ValueError(f"{file} is not an attack's result.json (no such file)") from None
    except (OSError, ValueError) as e:
        raise ValueError(f"{file} is not an attack's result.json ({type(e).__name__}: {e})") from None
    if not isinstance(result, dict) or not isinstance(result.get("delta_best"), list):
        raise ValueError(f"{file} is not an attack's result.json (it has no delta_best)")
    return file, result


def read_attack_result(path: str, robot: str, attack: str, flag: str, take, hint: str = "") -> tuple[str, Any]:
    """``take(result)`` of an attack's ``result.json`` (or its run folder ``path``), checked to be an
    ``attack`` attack on ``robot``: ``(file, value)``. ValueError naming ``flag`` and the file when it
    is not a result (``take`` failing included) or is another robot's or attack's; ``hint`` ends that
    message."""
    try:
        file, result = load_attack_result(path)
    except ValueError as e:
        raise ValueError(f"{flag}: {e}") from None
    try:
        got_robot, got_attack = result["robot"], result["attack"]
        value = take(result)
    except (ValueError, KeyError, TypeError) as e:
        raise ValueError(f"{flag}: {file} is not an attack's result.json ({type(e).__name__}: {e})") from None
    if (got_robot, got_attack) != (robot, attack):
        raise ValueError(
            f"{flag}: {file} is a {got_attack} attack on {got_robot!r}, not a {attack} attack on {robot!r}{hint}"
        )
    return file, value


def float_environment() -> dict:
    """What decides a run's last floating-point bits besides the code and its seeds: the machine,
    the vector kernels torch dispatches on its CPU (``AVX2``, ``AVX512``, ...: the policy's matrix
    products round differently under each, and a 1000-step episode amplifies a last bit into another
    trajectory), and the versions of the numeric libraries. Read without importing torch (``None``
    where the run has not loaded it)."""
    torch = sys.modules.get("torch")
    info: dict[str, Any] = {
        "machine": platform.machine(),
        "cpu_capability": torch.backends.cpu.get_cpu_capability() if torch is not None else None,
    }
    for package in ("torch", "mujoco", "numpy"):
        try:
            info[package] = metadata.version(package)
        except metadata.PackageNotFoundError:
            info[package] = None
    return info


def provenance() -> dict:
    """The project version, the float environment (:func:`float_environment`) and, from a git
    checkout, its commit and whether the tree was dirty."""
    info: dict[str, Any] = {"version": __version__, "git_commit": None, "git_dirty": None}
    info["float_env"] = float_environment()
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    if not os.path.exists(os.path.join(root, ".git")):
        return info
    try:
        run = dict(cwd=root, capture_output=True, text=True, timeout=10, check=True)
        info["git_commit"] = subprocess.run(["git", "rev-parse", "HEAD"], **run).stdout.strip()
        status = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], **run).stdout
        info["git_dirty"] = bool(status.strip())
    except (OSError, subprocess.SubprocessError):
        pass
    return info


class RunFolder:
    """The folder of one run of one kind (``"attack"``, ``"ppo"``, ``"sweep"``, ...).

    Args:
        root: the folder.
        kind: the kind of run it holds; another kind's folder is refused.
    """

    def __init__(self, root: str | os.PathLike, kind: str):
        self.root = os.fspath(root)
        self.kind = kind

    def path(self, name: str) -> str:
        return os.path.join(self.root, name)

    # ------------------------------------------------------------------ identity
    def recorded_kind(self) -> str | None:
        """The kind in ``run.json``; for folders older than it, guessed from their files."""
        marker = self.path(RUN_FILE)
        if os.path.isfile(marker):
            try:
                with open(marker) as f:
                    return json.load(f).get("kind")
            except (OSError, ValueError, AttributeError):
                raise ValueError(f"{marker} is corrupt: it does not say what kind of run {self.root} holds") from None
        if os.path.isfile(self.path("state.pt")) and os.path.isfile(self.path("config.json")):
            return "attack"
        if os.path.isfile(self.path("checkpoint.pt")):
            return "ppo"
        if os.path.isfile(self.path("sweep.csv")) or any(
            os.path.isfile(os.path.join(self.root, d, "result.json")) and "-eps" in d for d in os.listdir(self.root)
        ):
            return "sweep"
        return None

    def restartable(self) -> bool:
        """The folder holds a run of this kind that was created but computed nothing yet (it died
        or was stopped before its first checkpoint): starting it again loses nothing."""
        if self.is_empty() or self.recorded_kind() != self.kind:
            return False
        return set(os.listdir(self.root)) <= {RUN_FILE, "config.json", LOCK_FILE, "logs", "history.csv", "curve.png"}

    def is_empty(self) -> bool:
        """No folder, or nothing in it but a lock (a run that is being created); ValueError naming
        the path for one that cannot be a folder (a file, or under one)."""
        if os.path.exists(self.root) and not os.path.isdir(self.root):
            self.check_path()
        return not os.path.exists(self.root) or not [f for f in os.listdir(self.root) if f != LOCK_FILE]

    def check_path(self) -> None:
        """Raise (ValueError naming the path and why) unless a run folder can be made or used at
        :attr:`root` (:func:`check_output_folder`). Writes nothing: the commands call it first."""
        check_output_folder(self.root, "out")

    def check_new(self) -> None:
        """Raise (ValueError naming the folder) unless a new run may start here: the folder is
        missing, empty, or holds a run of this kind that computed nothing yet. Writes nothing:
        call it before :meth:`lock`, which must not leave a lock in someone else's folder."""
        self.check_path()
        if not self.is_empty() and not self.restartable():
            kind = self.recorded_kind()
            if kind == self.kind:
                hint = f"it holds {_a(kind)} run: continue it with resume (--resume {self.root}) or choose another out"
            elif kind is not None:
                hint = f"it holds {_a(kind)} run, not {_a(self.kind)} run: choose another out"
            else:
                hint = "it is not a run folder: choose another out"
            raise ValueError(f"out folder {self.root} exists and is not empty ({hint})")

    def create(self, config: dict) -> None:
        """Make the folder for a new run and write ``run.json`` and ``config.json``; call it while
        holding :meth:`lock` (after :meth:`check_new`), so that a second run started on the same
        folder is refused before it writes anything.

        Refuses (ValueError naming the folder) a non-empty folder: a run of this kind can be
        resumed instead, anything else belongs to someone else.
        """
        self.check_new()
        os.makedirs(self.root, exist_ok=True)
        write_json(self.path(RUN_FILE), {"kind": self.kind, "created_by": provenance(), "version": __version__})
        write_json(self.path("config.json"), config)

    def read_config(self) -> dict:
        """``config.json`` of an existing run of this kind (ValueError naming the folder or file)."""
        if os.path.exists(self.root) and not os.path.isdir(self.root):
            raise ValueError(f"{self.root} is not a resumable {self.kind} run (it is a file, not a folder)")
        if not os.path.isdir(self.root):
            raise ValueError(f"{self.root} is not a resumable {self.kind} run (no such folder)")
        kind = self.recorded_kind()
        if kind != self.kind:
            what = f"{_a(kind)} run" if kind else "not a run folder"
            raise ValueError(f"{self.root} is not a resumable {self.kind} run (it is {what})")
        path = self.path("config.json")
        try:
            with open(path) as f:
                config = json.load(f)
        except FileNotFoundError:
            raise ValueError(f"{self.root} is not a resumable {self.kind} run (no config.json)") from None
        except (OSError, ValueError) as e:
            raise ValueError(
                f"{path} is corrupt ({e}); the run cannot be resumed: start it anew in another out"
            ) from None
        if not isinstance(config, dict):
            raise ValueError(f"{path} is corrupt (not a JSON object); start the run anew in another out")
        return config

    # ------------------------------------------------------------------ lock
    @contextlib.contextmanager
    def lock(self):
        """Hold the folder's lock while working in it; another holder: ValueError naming it. The
        lock file leaves with the lock: a finished (or failed) run leaves none behind."""
        os.makedirs(self.root, exist_ok=True)
        path = self.path(LOCK_FILE)
        while True:
            f = open(path, "a+")
            try:
                fcntl.flock(f.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                f.seek(0)
                holder = f.read().strip() or "another process"
                f.close()
                raise ValueError(f"{self.root} is in use by {holder}: wait for it to finish") from None
            try:  # the holder before us may have removed the file we locked: lock the one at the path
                if os.stat(path).st_ino == os.fstat(f.fileno()).st_ino:
                    break
            except FileNotFoundError:
                pass
            f.close()
        try:
            f.seek(0)
            f.truncate()
            f.write(f"process {os.getpid()}")
            f.flush()
            yield self
        finally:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(path)  # while still holding it: a newcomer locks a new file
            f.close()


def _a(kind: str) -> str:
    """``kind`` with its article: "an attack", "a sweep"."""
    return f"{'an' if kind[:1].lower() in 'aeiou' else 'a'} {kind}"
