"""Many MuJoCo worlds, each with its own model, stepped together in C on every core.

A step is Gymnasium's ``ctrl <- action; mj_step(nstep=frame_skip)``, followed by
``mj_rnePostConstraint`` when the task reads the contact forces ``cfrc_ext`` (Ant,
Humanoid). Two back ends give the same physics bit for bit:

* :class:`BatchWorlds` (default when no ``cfrc_ext`` is needed): MuJoCo's
  ``mujoco.batch.Batch`` with one model per simulation, stepped on its own thread pool;
  fields are live ``(B, ...)`` views. Fastest (measured: ``benchmarks/throughput.py``).
* :class:`ThreadWorlds`: one ``MjData`` per world, because ``Batch`` cannot run
  ``mj_rnePostConstraint`` after a step, and the contact forces it computes inside the step
  (with an acceleration sensor) are not the ones Gymnasium observes. The worlds are stepped by
  a small C loop on POSIX threads (``_native.c``, compiled at first use against the installed
  mujoco), or, where no C compiler is found, in chunks on persistent Python threads
  (``mj_step`` releases the GIL).

:func:`make_worlds` picks one.

Both also step a torque PD law per physics step (:class:`PDLaw`, :meth:`ThreadWorlds.set_pd`,
:meth:`ThreadWorlds.step_pd`): in the C loop without a return to Python between physics steps,
elsewhere in numpy with the same arithmetic (the three agree bit for bit).
"""

from __future__ import annotations

import ctypes
import logging
import os
from concurrent.futures import ThreadPoolExecutor

import mujoco
import mujoco.batch
import numpy as np

from torchrl_abs.envs import _native
from torchrl_abs.mjcf import route_mujoco_warnings  # re-exported: where the recipes and workers found it
from torchrl_abs.robots.pd import PDLaw  # re-exported: the law the tasks give step_pd

__all__ = [
    "ArenaOverflowError",
    "BatchWorlds",
    "PDLaw",
    "ThreadWorlds",
    "WorldPool",
    "make_worlds",
    "route_mujoco_warnings",
]

_log = logging.getLogger(__name__)

_STAGE_VEL = int(mujoco.mjtStage.mjSTAGE_VEL)
#: Every world's clock starts here at reset. MuJoCo resets a diverging simulation, clock
#: included, and the batch cannot report warnings: a clock that did not advance by the
#: steps taken since this start marks the world unstable. Nothing in a locomotion model
#: depends on time, so the offset does not change the physics (the oracle tests check it).
CLOCK_START = 1000.0


class ArenaOverflowError(RuntimeError):
    """A world ran out of its MuJoCo arena (``<size memory>``, ``Robot.arena_bytes``).

    MuJoCo would go on with contacts or constraints dropped (a warning, and wrong physics) or
    stop the world (stack overflow): either way the episode's numbers are not the task's.
    """


#: in MuJoCo's warnings for a full arena (mjWARN_CONTACTFULL, mjWARN_CNSTRFULL)
_ARENA_TEXT = "arena memory"


class _ArenaWatch:
    """For one step call, a MuJoCo warning hook that records arena overflows (from any thread:
    the C loops' threads call it too); other warnings go to the hook installed before, else to
    this module's logger (not into a MUJOCO_LOG.TXT in the working directory)."""

    __slots__ = ("_prev", "hits")

    def __enter__(self) -> _ArenaWatch:
        self.hits: list[str] = []
        self._prev = mujoco.get_mju_user_warning()
        mujoco.set_mju_user_warning(self._hook)
        return self

    def _hook(self, message: str) -> None:
        # MuJoCo calls this from its threads: it must never raise
        if _ARENA_TEXT in message:
            self.hits.append(message)
            return
        if self._prev is not None:
            try:  # a Python hook takes str; a ctypes one (dm_control installs one) takes bytes
                self._prev(message.encode() if isinstance(self._prev, ctypes._CFuncPtr) else message)
                return
            except Exception:
                pass
        _log.debug("MuJoCo warning: %s", message)

    def __exit__(self, *exc) -> None:
        mujoco.set_mju_user_warning(self._prev)

    def check(self, models) -> None:
        if self.hits:
            raise _overflow(models, self.hits[0])


def _overflow(models, message: str) -> ArenaOverflowError:
    sizes = sorted({int(m.narena) for m in models})
    return ArenaOverflowError(
        f"a world ran out of MuJoCo arena memory ({' / '.join(map(str, sizes))} bytes per world): "
        f"{message.strip()} Its physics would no longer be the task's. Give the robot a larger arena: "
        'Robot(arena_bytes=...) when registering it, or <size memory="..."/> in its MJCF.'
    )


def _pd_target(law: PDLaw | None, target: np.ndarray, num_worlds: int) -> np.ndarray:
    """``target`` as a C-contiguous (B, n) float64 array (float32 values kept exactly)."""
    if law is None:
        raise RuntimeError("step_pd needs a PD law: call set_pd(PDLaw(...)) first")
    target = np.asarray(target)
    shape = (num_worlds, law.num_joints)
    if target.shape != shape:
        raise ValueError(f"target must have shape {shape} (worlds, PD joints), got {target.shape}")
    if not np.issubdtype(target.dtype, np.floating) and not np.issubdtype(target.dtype, np.integer):
        raise ValueError(f"target must be real numbers, got dtype {target.dtype}")
    return np.ascontiguousarray(target, dtype=np.float64)


class ThreadWorlds:
    """B worlds, one ``(MjModel, MjData)`` each, stepped on Python threads.

    Args:
        model: the model every world starts with.
        num_worlds: B.
        fields: MjData fields to copy out after each step, besides ``qpos`` and ``qvel``.
        post_constraint: run ``mj_rnePostConstraint`` after each step (for ``cfrc_ext``).
        num_threads: worker threads (default: the number of CPUs).
        native: step in the C loop (``True``), on Python threads (``False``), or in C where it
            can be compiled (``None``, default; see :mod:`torchrl_abs.envs._native`).

    Attributes:
        state: field name -> (B, ...) float64 array, refreshed by :meth:`step` and :meth:`reset`.
        unstable: (B,) bool, True where the world diverged since its last reset (MuJoCo then
            resets that world's data) or holds a non-finite state.
    """

    #: copies of each distinct compiled model this backend holds (the worlds share the caller's)
    model_copies = 1

    def __init__(
        self,
        model: mujoco.MjModel,
        num_worlds: int,
        fields: tuple[str, ...] = (),
        *,
        post_constraint: bool = False,
        num_threads: int | None = None,
        native: bool | None = None,
    ):
        if num_worlds < 1:
            raise ValueError(f"num_worlds must be >= 1, got {num_worlds}")
        self.num_worlds = int(num_worlds)
        self._lib = _native.load() if native is not False else None
        if native and self._lib is None:
            raise RuntimeError("native=True: the C step loop is unavailable (see the warning above)")
        self.native = self._lib is not None
        self.models = [model] * self.num_worlds
        self.datas = [mujoco.MjData(model) for _ in range(self.num_worlds)]
        self.fields = ("qpos", "qvel", *fields)
        self.post_constraint = post_constraint
        template = self.datas[0]
        self.state = {f: np.zeros((self.num_worlds, *np.shape(getattr(template, f)))) for f in self.fields}
        self.unstable = np.zeros(self.num_worlds, dtype=bool)
        self._views = [self._make_views(w) for w in range(self.num_worlds)]
        self._clock = np.zeros(self.num_worlds)
        n = num_threads or os.cpu_count() or 1
        self.num_threads = max(1, min(int(n), self.num_worlds))
        self._pool = ThreadPoolExecutor(self.num_threads) if self.num_threads > 1 and not self.native else None
        #: the torque PD law of :meth:`step_pd` (:meth:`set_pd`), None until one is set
        self.pd: PDLaw | None = None
        if self.native:
            self._init_job()

    # ------------------------------------------------------------------ C loop tables
    def _init_job(self) -> None:
        """Pointer tables of the C loop: per world its mjModel, mjData and observed fields."""
        B, nf = self.num_worlds, len(self.fields)
        self._mptr = np.zeros(B, dtype=np.uint64)
        self._dptr = np.zeros(B, dtype=np.uint64)
        self._src = np.zeros((B, nf), dtype=np.uint64)
        self._dst = np.array([self.state[f].ctypes.data for f in self.fields], dtype=np.uint64)
        self._size = np.array([self.state[f][0].size for f in self.fields], dtype=np.int32)
        for w in range(B):
            self._point_at(w)
        self._job = _native.Job(
            models=self._mptr.ctypes.data,
            datas=self._dptr.ctypes.data,
            nu=self.models[0].nu,
            post=int(self.post_constraint),
            clock=self._clock.ctypes.data,
            unstable=self.unstable.ctypes.data,
            nfield=nf,
            src=self._src.ctypes.data,
            dst=self._dst.ctypes.data,
            size=self._size.ctypes.data,
        )

    def _point_at(self, w: int) -> None:
        d = self.datas[w]
        self._mptr[w] = self.models[w]._address
        self._dptr[w] = d._address
        for k, f in enumerate(self.fields):
            self._src[w, k] = getattr(d, f).ctypes.data

    def close(self) -> None:
        if getattr(self, "_pool", None) is not None:  # None too when __init__ raised
            self._pool.shutdown(wait=False)
            self._pool = None

    def __del__(self):
        self.close()

    # ------------------------------------------------------------------ bodies
    def set_model(self, world: int, model: mujoco.MjModel) -> None:
        """Give one world a new body (its data is re-created; call :meth:`reset` next)."""
        ref = self.models[0]
        if (model.nq, model.nv, model.nu, model.nbody) != (ref.nq, ref.nv, ref.nu, ref.nbody):
            raise ValueError("a world's model must have the layout of the others (same nq, nv, nu, nbody)")
        self.models[world] = model
        self.datas[world] = mujoco.MjData(model)
        self._views[world] = self._make_views(world)
        if self.native:
            self._point_at(world)

    def _make_views(self, w: int):
        """Cached ``(ctrl, [(state row, data field), ...])`` arrays of world ``w`` (the hot loop
        would otherwise create a numpy wrapper per field per step)."""
        d = self.datas[w]
        return d.ctrl, [(self.state[f][w], getattr(d, f)) for f in self.fields]

    def get_data(self, world: int) -> mujoco.MjData:
        """One world's MjData (live)."""
        return self.datas[world]

    def _copy_out(self, w: int) -> None:
        for dst, src in self._views[w][1]:
            dst[...] = src

    # ------------------------------------------------------------------ reset/step
    def reset(self, worlds: np.ndarray, qpos: np.ndarray, qvel: np.ndarray) -> None:
        """Gymnasium's reset: ``mj_resetData``, set qpos/qvel, ``mj_forward``.

        Args:
            worlds: (n,) world indices.
            qpos: (n, nq) and qvel: (n, nv) initial state.
        """
        with _ArenaWatch() as watch:
            for k, w in enumerate(worlds):
                m, d = self.models[w], self.datas[w]
                mujoco.mj_resetData(m, d)
                d.qpos[:] = qpos[k]
                d.qvel[:] = qvel[k]
                d.time = self._clock[w] = CLOCK_START
                mujoco.mj_forward(m, d)
                self.unstable[w] = False
                self._copy_out(w)
        watch.check(self.models)

    def _step_chunk(self, worlds: np.ndarray, ctrl: np.ndarray, nstep: int, stage: int) -> None:
        post, step1 = self.post_constraint, stage >= _STAGE_VEL
        models, datas, views, unstable, clock = self.models, self.datas, self._views, self.unstable, self._clock
        for w in worlds:
            m, d = models[w], datas[w]
            c, pairs = views[w]
            c[:] = ctrl[w]
            expected = clock[w] + nstep * m.opt.timestep
            mujoco.mj_step(m, d, nstep)
            if step1:
                mujoco.mj_step1(m, d)  # position/velocity stages at the new state, as dm_control
            if post:
                mujoco.mj_rnePostConstraint(m, d)
            clock[w] = expected
            unstable[w] = abs(d.time - expected) > 1e-6  # see CLOCK_START
            for dst, src in pairs:
                dst[...] = src

    def step(self, ctrl: np.ndarray, nstep: int, worlds: np.ndarray | None = None, stage: int = 0) -> None:
        """Step the given worlds (default all) by ``nstep`` physics steps with ``ctrl`` (B, nu).

        ``stage``: mjtStage computed at the new state after the step (``mjSTAGE_VEL``: as
        ``mj_step1``, which dm_control's physics step ends with).
        """
        self._dispatch(worlds, self._step_native, self._step_chunk, ctrl, nstep, stage)

    def _dispatch(self, worlds, native, chunk, *args) -> None:
        """Step ``worlds`` (default all): ``native(worlds, *args)`` in the C loop, else
        ``chunk(worlds, *args)`` on this thread or split over the pool's; the arena and the
        non-finite states checked after."""
        worlds = np.arange(self.num_worlds) if worlds is None else np.asarray(worlds)
        if len(worlds) == 0:
            return
        with _ArenaWatch() as watch:
            if self.native:
                native(worlds, *args)
            elif self._pool is None or len(worlds) < 2 * self.num_threads:
                chunk(worlds, *args)
            else:
                chunks = np.array_split(worlds, self.num_threads)
                for f in [self._pool.submit(chunk, c, *args) for c in chunks]:
                    f.result()
        watch.check(self.models)
        _flag_non_finite(self.state, self.unstable, worlds)

    def _step_native(self, worlds: np.ndarray, ctrl: np.ndarray, nstep: int, stage: int) -> None:
        worlds = np.ascontiguousarray(worlds, dtype=np.int64)
        ctrl = np.ascontiguousarray(ctrl, dtype=np.float64)
        if ctrl.shape != (self.num_worlds, self._job.nu):
            raise ValueError(f"ctrl must have shape {(self.num_worlds, self._job.nu)}, got {ctrl.shape}")
        job = self._job
        job.worlds, job.n, job.ctrl = worlds.ctypes.data, len(worlds), ctrl.ctypes.data
        job.nstep, job.step1 = int(nstep), int(stage >= _STAGE_VEL)
        job.pd_target = None
        self._lib.tabs_step(ctypes.byref(job), self.num_threads)  # ctypes releases the GIL

    # ------------------------------------------------------------------ torque PD
    def set_pd(self, law: PDLaw) -> None:
        """The torque PD law :meth:`step_pd` applies before every physics step (ValueError if its
        addresses are outside the worlds' model)."""
        if not isinstance(law, PDLaw):
            raise TypeError(f"law must be a PDLaw, got {type(law).__name__}")
        law.check_model(self.models[0])
        self.pd = law
        if self.native:  # the law's arrays are read-only and kept alive by self.pd
            job = self._job
            job.npd = law.num_joints
            job.pd_qadr, job.pd_vadr = law.qpos_adr.ctypes.data, law.qvel_adr.ctypes.data
            job.pd_act, job.pd_kp, job.pd_kd = law.actuator_ids.ctypes.data, law.kp.ctypes.data, law.kd.ctypes.data
            job.pd_effort = None if law.effort is None else law.effort.ctypes.data

    def step_pd(self, target: np.ndarray, nstep: int, worlds: np.ndarray | None = None, stage: int = 0) -> None:
        """Step the given worlds (default all) by ``nstep`` physics steps, each after the PD law of
        :meth:`set_pd` wrote its torques into ctrl, towards ``target`` (B, n) (float32 or float64;
        rows of worlds not stepped are ignored). In the C loop the worlds never come back to Python
        between physics steps; ``state``, ``unstable`` and ``stage`` as after :meth:`step`."""
        target = _pd_target(self.pd, target, self.num_worlds)
        self._dispatch(worlds, self._step_native_pd, self._step_chunk_pd, target, nstep, stage)

    def _step_native_pd(self, worlds: np.ndarray, target: np.ndarray, nstep: int, stage: int) -> None:
        job = self._job
        worlds = np.ascontiguousarray(worlds, dtype=np.int64)
        job.worlds, job.n, job.pd_target = worlds.ctypes.data, len(worlds), target.ctypes.data
        job.nstep, job.step1 = int(nstep), int(stage >= _STAGE_VEL)
        try:
            self._lib.tabs_step(ctypes.byref(job), self.num_threads)  # ctypes releases the GIL
        finally:
            job.pd_target = None

    def _step_chunk_pd(self, worlds: np.ndarray, target: np.ndarray, nstep: int, stage: int) -> None:
        """The C loop's PD step of some worlds on a Python thread (the law in numpy)."""
        law, post, step1 = self.pd, self.post_constraint, stage >= _STAGE_VEL
        models, datas, views, unstable, clock = self.models, self.datas, self._views, self.unstable, self._clock
        for w in worlds:
            m, d = models[w], datas[w]
            c, pairs = views[w]
            qpos, qvel, row = d.qpos, d.qvel, target[w]
            expected = clock[w] + nstep * m.opt.timestep
            for _ in range(nstep):
                c[law.actuator_ids] = law.torque(row, qpos, qvel)
                mujoco.mj_step(m, d)
            if step1:
                mujoco.mj_step1(m, d)
            if post:
                mujoco.mj_rnePostConstraint(m, d)
            clock[w] = expected
            unstable[w] = abs(d.time - expected) > 1e-6  # see CLOCK_START
            for dst, src in pairs:
                dst[...] = src


def _flag_non_finite(state: dict[str, np.ndarray], unstable: np.ndarray, worlds: np.ndarray) -> None:
    finite = np.isfinite(state["qpos"][worlds]).all(axis=1) & np.isfinite(state["qvel"][worlds]).all(axis=1)
    unstable[worlds] |= ~finite


class BatchWorlds:
    """B worlds in one ``mujoco.batch.Batch``, one model per simulation.

    Same interface as :class:`ThreadWorlds`; ``state`` holds ``(B, ...)`` arrays (qpos and
    qvel are live views of the batch's state, other fields are its outputs). Instabilities are
    detected from the clock, as in :class:`ThreadWorlds` (see ``CLOCK_START``).
    """

    #: copies of each distinct compiled model this backend holds: the caller's and ``mujoco.batch``'s own
    #: (``set_models`` copies every model; measured: 290 MB per 145 MB H1-2 body in flight)
    model_copies = 2

    def __init__(
        self, model: mujoco.MjModel, num_worlds: int, fields: tuple[str, ...] = (), *, num_threads: int | None = None
    ):
        if num_worlds < 1:
            raise ValueError(f"num_worlds must be >= 1, got {num_worlds}")
        self.num_worlds = int(num_worlds)
        self.num_threads = int(num_threads or os.cpu_count() or 1)
        self.models = [model] * self.num_worlds
        self._timestep = np.full(self.num_worlds, model.opt.timestep)
        self._batch = mujoco.batch.Batch(model, self.num_worlds, nthread=self.num_threads, persistent=True)
        self._dirty = True
        self.fields = ("qpos", "qvel", *fields)
        self.state = {f: self._batch.bind(f) for f in self.fields}
        self._ctrl = self._batch.bind("ctrl")
        self._time = self._batch.bind("time")
        self._clock = np.zeros(self.num_worlds)  # where each world's clock should be
        self.unstable = np.zeros(self.num_worlds, dtype=bool)
        self.pd: PDLaw | None = None  # as ThreadWorlds.pd

    def close(self) -> None:
        pass

    def _sync_models(self) -> None:
        if self._dirty:
            self._batch.set_models(self.models)
            self._dirty = False

    def set_model(self, world: int, model: mujoco.MjModel) -> None:
        ref = self.models[0]
        if (model.nq, model.nv, model.nu, model.nbody) != (ref.nq, ref.nv, ref.nu, ref.nbody):
            raise ValueError("a world's model must have the layout of the others (same nq, nv, nu, nbody)")
        self.models[world] = model
        self._timestep[world] = model.opt.timestep
        self._dirty = True

    def get_data(self, world: int) -> mujoco.MjData:
        """A copy of one world's MjData (for inspection and tests)."""
        self._sync_models()
        return self._batch.get_data(world)

    def reset(self, worlds: np.ndarray, qpos: np.ndarray, qvel: np.ndarray) -> None:
        worlds = np.asarray(worlds, dtype=np.int64)
        if len(worlds) == 0:
            return
        self._sync_models()
        self._batch.reset(worlds, stage=mujoco.mjtStage.mjSTAGE_NONE)
        self.state["qpos"][worlds] = qpos
        self.state["qvel"][worlds] = qvel
        self._time[worlds] = CLOCK_START
        self._clock[worlds] = CLOCK_START
        self._run_batch(lambda: self._batch.forward(worlds))
        self.unstable[worlds] = False

    def step(self, ctrl: np.ndarray, nstep: int, worlds: np.ndarray | None = None, stage: int = 0) -> None:
        self._sync_models()
        if worlds is None:
            self._ctrl[:] = ctrl
            self._run_batch(lambda: self._batch.step(nstep=nstep, stage=stage))
            self._clock += nstep * self._timestep
            self.unstable[:] = ~np.isclose(self._time, self._clock, rtol=0, atol=1e-6)
            _flag_non_finite(self.state, self.unstable, np.arange(self.num_worlds))
            return
        worlds = np.asarray(worlds, dtype=np.int64)
        self._ctrl[worlds] = ctrl[worlds]
        self._run_batch(lambda: self._batch.step(worlds, nstep=nstep, stage=stage))
        self._clock[worlds] += nstep * self._timestep[worlds]
        self.unstable[worlds] = ~np.isclose(self._time[worlds], self._clock[worlds], rtol=0, atol=1e-6)
        _flag_non_finite(self.state, self.unstable, worlds)

    def set_pd(self, law: PDLaw) -> None:
        """As :meth:`ThreadWorlds.set_pd`."""
        if not isinstance(law, PDLaw):
            raise TypeError(f"law must be a PDLaw, got {type(law).__name__}")
        law.check_model(self.models[0])
        self.pd = law

    def step_pd(self, target: np.ndarray, nstep: int, worlds: np.ndarray | None = None, stage: int = 0) -> None:
        """As :meth:`ThreadWorlds.step_pd`, the law in numpy and one batch step per physics step."""
        law = self.pd
        target = _pd_target(law, target, self.num_worlds)
        self._sync_models()
        every = worlds is None
        worlds = np.arange(self.num_worlds) if every else np.asarray(worlds, dtype=np.int64)
        if len(worlds) == 0:
            return
        qpos, qvel = self.state["qpos"], self.state["qvel"]
        rows = slice(None) if every else worlds
        cols = np.ix_(worlds, law.actuator_ids)
        sub = None if every else worlds
        for k in range(int(nstep)):
            self._ctrl[cols] = law.torque(target[rows], qpos[rows], qvel[rows])
            last = stage if k == nstep - 1 else 0
            self._run_batch(lambda last=last: self._batch.step(sub, nstep=1, stage=last))
        self._clock[worlds] += nstep * self._timestep[worlds]
        self.unstable[worlds] = ~np.isclose(self._time[worlds], self._clock[worlds], rtol=0, atol=1e-6)
        _flag_non_finite(self.state, self.unstable, worlds)

    def _run_batch(self, call) -> None:
        """A batch call, watched for arena overflows (a warning, or the stack error that stops
        a simulation)."""
        try:
            with _ArenaWatch() as watch:
                call()
        except mujoco.batch.SimulationError as e:
            if "mj_stackAlloc" in str(e):
                raise _overflow(self.models, str(e).replace("\n", " ")) from None
            raise
        watch.check(self.models)


WorldPool = ThreadWorlds | BatchWorlds


def make_worlds(
    model: mujoco.MjModel,
    num_worlds: int,
    fields: tuple[str, ...] = (),
    *,
    post_constraint: bool = False,
    num_threads: int | None = None,
    backend: str = "auto",
    native: bool | None = None,
    native_pd: bool = False,
) -> ThreadWorlds | BatchWorlds:
    """The worlds back end: ``"batch"``, ``"threads"`` or ``"auto"``: batch, unless ``post_constraint``
    (threads), or ``native_pd`` (a task stepping :meth:`~ThreadWorlds.step_pd`) and the C loop can be
    had (threads in C: the PD law runs there with no return to Python per physics step; the batch
    would step once per physics step)."""
    if backend not in ("auto", "batch", "threads"):
        raise ValueError(f"backend must be one of ['auto', 'batch', 'threads'], got {backend!r}")
    if backend == "batch" and post_constraint:
        raise ValueError("backend 'batch' cannot run mj_rnePostConstraint after a step: use 'threads' or 'auto'")
    if backend == "auto" and native_pd and native is not False and _native.load() is not None:
        return ThreadWorlds(
            model, num_worlds, fields, post_constraint=post_constraint, num_threads=num_threads, native=True
        )
    if backend == "threads" or (backend == "auto" and post_constraint):
        return ThreadWorlds(
            model, num_worlds, fields, post_constraint=post_constraint, num_threads=num_threads, native=native
        )
    return BatchWorlds(model, num_worlds, fields, num_threads=num_threads)
