"""The C step loop of :class:`~torchrl_abs.envs.worlds.ThreadWorlds` (``_native.c``), loaded with ctypes.

It is compiled at first use, not at install time, against the headers and the ``libmujoco`` of
the mujoco wheel that is installed: the ``mjModel``/``mjData`` layouts change between MuJoCo
releases, and a build made at install time against another mujoco would step garbage. The
shared object goes into a per-user cache (``$TORCHRL_ABS_CACHE``, else
``$XDG_CACHE_HOME/torchrl_abs``, else ``~/.cache/torchrl_abs``), named by a hash of the
source, the mujoco version and library, and the compiler, written to a temporary name and
renamed into place, so concurrent processes never load a half-written file. Nothing is written
into site-packages.

Without a C compiler (``$CC``, else ``cc``), on Windows, or with ``TORCHRL_ABS_NATIVE=0``,
:func:`load` returns ``None`` and the worlds step on Python threads instead (same physics, bit
for bit; the tests check both).
"""

from __future__ import annotations

import ctypes
import functools
import glob
import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
import warnings

import mujoco

__all__ = ["Job", "cache_dir", "load"]

_SOURCE = os.path.join(os.path.dirname(os.path.abspath(__file__)), "_native.c")
#: -ffp-contract=off: no fused multiply-add, so the PD law rounds each operation as numpy does
#: (bit for bit the Python back ends' law; GCC contracts by default where the target has FMA)
_CFLAGS = ("-O2", "-ffp-contract=off", "-shared", "-fPIC", "-pthread")


class Job(ctypes.Structure):
    """``tabs_job`` of ``_native.c``."""

    _fields_ = [
        ("models", ctypes.c_void_p),
        ("datas", ctypes.c_void_p),
        ("worlds", ctypes.c_void_p),
        ("n", ctypes.c_int),
        ("ctrl", ctypes.c_void_p),
        ("nu", ctypes.c_int),
        ("nstep", ctypes.c_int),
        ("step1", ctypes.c_int),
        ("post", ctypes.c_int),
        ("clock", ctypes.c_void_p),
        ("unstable", ctypes.c_void_p),
        ("nfield", ctypes.c_int),
        ("src", ctypes.c_void_p),
        ("dst", ctypes.c_void_p),
        ("size", ctypes.c_void_p),
        ("pd_target", ctypes.c_void_p),
        ("npd", ctypes.c_int),
        ("pd_qadr", ctypes.c_void_p),
        ("pd_vadr", ctypes.c_void_p),
        ("pd_act", ctypes.c_void_p),
        ("pd_kp", ctypes.c_void_p),
        ("pd_kd", ctypes.c_void_p),
        ("pd_effort", ctypes.c_void_p),
        ("next", ctypes.c_int),
    ]


def cache_dir() -> str:
    """Where the compiled step loop is kept."""
    if os.environ.get("TORCHRL_ABS_CACHE"):
        return os.environ["TORCHRL_ABS_CACHE"]
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return os.path.join(base, "torchrl_abs")


def _mujoco_library() -> str:
    root = os.path.dirname(os.path.abspath(mujoco.__file__))
    names = sorted(glob.glob(os.path.join(root, "libmujoco.so*")) + glob.glob(os.path.join(root, "libmujoco*.dylib")))
    if not names:
        raise RuntimeError(f"no libmujoco shared library next to {mujoco.__file__}")
    return names[-1]


def _build(compiler: str, library: str, target: str) -> None:
    root = os.path.dirname(os.path.abspath(mujoco.__file__))
    include = os.path.join(root, "include")
    if not os.path.isdir(include):
        raise RuntimeError(f"the mujoco package has no C headers ({include})")
    os.makedirs(os.path.dirname(target), exist_ok=True)
    fd, tmp = tempfile.mkstemp(suffix=".so", dir=os.path.dirname(target))
    os.close(fd)
    try:
        cmd = [compiler, *_CFLAGS, "-I", include, _SOURCE, "-o", tmp, library]
        cmd.append(f"-Wl,-rpath,{os.path.dirname(library)}")
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
        if proc.returncode != 0:
            raise RuntimeError(f"{' '.join(cmd)} failed:\n{proc.stderr.strip()}")
        os.replace(tmp, target)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


@functools.cache
def load() -> ctypes.CDLL | None:
    """The compiled step loop, or ``None`` (with a warning saying why) where it cannot be had."""
    if os.environ.get("TORCHRL_ABS_NATIVE", "1") == "0" or sys.platform == "win32":
        return None
    compiler = os.environ.get("CC") or "cc"
    if shutil.which(compiler) is None:
        warnings.warn(f"no C compiler ({compiler!r}): MuJoCo worlds step on Python threads (slower)", stacklevel=2)
        return None
    try:
        library = _mujoco_library()
        with open(_SOURCE, "rb") as f:
            build = f"{mujoco.__version__}|{library}|{os.path.getsize(library)}|{compiler}|{' '.join(_CFLAGS)}"
            key = hashlib.sha256(f.read() + build.encode()).hexdigest()[:16]
        target = os.path.join(cache_dir(), f"step-{key}.so")
        if not os.path.exists(target):
            _build(compiler, library, target)
        lib = ctypes.CDLL(target)
        lib.tabs_step.argtypes = [ctypes.POINTER(Job), ctypes.c_int]
        lib.tabs_step.restype = ctypes.c_int
        lib.tabs_header_version.restype = ctypes.c_int
        if lib.tabs_header_version() != mujoco.mj_version():
            raise RuntimeError(
                f"compiled against mujoco headers {lib.tabs_header_version()}, library is {mujoco.mj_version()}"
            )
        return lib
    except Exception as e:
        warnings.warn(f"the C step loop is unavailable ({e}); MuJoCo worlds step on Python threads", stacklevel=2)
        return None
