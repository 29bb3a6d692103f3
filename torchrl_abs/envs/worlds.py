"""Many MuJoCo worlds, each with its own model, stepped together in C on every core.

A step is Gymnasium's ``ctrl <- action; mj_step(nstep=frame_skip)``, followed by
``mj_rnePostConstraint`` when the task reads the contact forces ``cfrc_ext`` (Ant,
Humanoid). Two back ends give the same physics bit for bit:

* :class:`BatchWorlds` (default when no ``cfrc_ext`` is needed): MuJoCo's
  ``mujoco.batch.Batch`` with one model per simulation, stepped on its own thread pool;
  fields are live ``(B, ...)`` views. Fastest (measured: ``benchmarks/throughput.py``).
* :class:`ThreadWorlds`: one ``MjData`` per world, chunks of worlds stepped on persistent
  Python threads (``mj_step`` releases the GIL), because ``Batch`` cannot run
  ``mj_rnePostConstraint`` after a step, and the contact forces it computes inside the step
  (with an acceleration sensor) are not the ones Gymnasium observes.

:func:`make_worlds` picks one.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor

import mujoco
import mujoco.batch
import numpy as np

__all__ = ["BatchWorlds", "ThreadWorlds", "WorldPool", "make_worlds"]

_BAD_WARNINGS = tuple(
    int(w)
    for w in (mujoco.mjtWarning.mjWARN_BADQACC, mujoco.mjtWarning.mjWARN_BADQVEL, mujoco.mjtWarning.mjWARN_BADQPOS)
)


class ThreadWorlds:
    """B worlds, one ``(MjModel, MjData)`` each, stepped on Python threads.

    Args:
        model: the model every world starts with.
        num_worlds: B.
        fields: MjData fields to copy out after each step, besides ``qpos`` and ``qvel``.
        post_constraint: run ``mj_rnePostConstraint`` after each step (for ``cfrc_ext``).
        num_threads: worker threads (default: the number of CPUs).

    Attributes:
        state: field name -> (B, ...) float64 array, refreshed by :meth:`step` and :meth:`reset`.
        unstable: (B,) bool, True where the last step hit a MuJoCo instability warning or
            produced non-finite state (MuJoCo then resets that world's data).
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        num_worlds: int,
        fields: tuple[str, ...] = (),
        *,
        post_constraint: bool = False,
        num_threads: int | None = None,
    ):
        if num_worlds < 1:
            raise ValueError(f"num_worlds must be >= 1, got {num_worlds}")
        self.num_worlds = int(num_worlds)
        self.models = [model] * self.num_worlds
        self.datas = [mujoco.MjData(model) for _ in range(self.num_worlds)]
        self.fields = ("qpos", "qvel", *fields)
        self.post_constraint = post_constraint
        template = self.datas[0]
        self.state = {f: np.zeros((self.num_worlds, *np.shape(getattr(template, f)))) for f in self.fields}
        self.unstable = np.zeros(self.num_worlds, dtype=bool)
        n = num_threads or os.cpu_count() or 1
        self.num_threads = max(1, min(int(n), self.num_worlds))
        self._pool = ThreadPoolExecutor(self.num_threads) if self.num_threads > 1 else None

    def close(self) -> None:
        if self._pool is not None:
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

    def get_data(self, world: int) -> mujoco.MjData:
        """One world's MjData (live)."""
        return self.datas[world]

    def _copy_out(self, w: int) -> None:
        d = self.datas[w]
        for f in self.fields:
            self.state[f][w] = getattr(d, f)

    # ------------------------------------------------------------------ reset/step
    def reset(self, worlds: np.ndarray, qpos: np.ndarray, qvel: np.ndarray) -> None:
        """Gymnasium's reset: ``mj_resetData``, set qpos/qvel, ``mj_forward``.

        Args:
            worlds: (n,) world indices.
            qpos: (n, nq) and qvel: (n, nv) initial state.
        """
        for k, w in enumerate(worlds):
            m, d = self.models[w], self.datas[w]
            mujoco.mj_resetData(m, d)
            d.qpos[:] = qpos[k]
            d.qvel[:] = qvel[k]
            mujoco.mj_forward(m, d)
            self.unstable[w] = False
            self._copy_out(w)

    def _step_chunk(self, worlds: np.ndarray, ctrl: np.ndarray, nstep: int) -> None:
        post = self.post_constraint
        for w in worlds:
            m, d = self.models[w], self.datas[w]
            d.ctrl[:] = ctrl[w]
            before = [d.warning[i].number for i in _BAD_WARNINGS]
            mujoco.mj_step(m, d, nstep)
            if post:
                mujoco.mj_rnePostConstraint(m, d)
            self.unstable[w] = any(d.warning[i].number != b for i, b in zip(_BAD_WARNINGS, before, strict=True))
            self._copy_out(w)

    def step(self, ctrl: np.ndarray, nstep: int, worlds: np.ndarray | None = None) -> None:
        """Step the given worlds (default all) by ``nstep`` physics steps with ``ctrl`` (B, nu)."""
        worlds = np.arange(self.num_worlds) if worlds is None else np.asarray(worlds)
        if len(worlds) == 0:
            return
        if self._pool is None or len(worlds) < 2 * self.num_threads:
            self._step_chunk(worlds, ctrl, nstep)
            _flag_non_finite(self.state, self.unstable, worlds)
            return
        chunks = np.array_split(worlds, self.num_threads)
        for f in [self._pool.submit(self._step_chunk, c, ctrl, nstep) for c in chunks]:
            f.result()
        _flag_non_finite(self.state, self.unstable, worlds)


def _flag_non_finite(state: dict[str, np.ndarray], unstable: np.ndarray, worlds: np.ndarray) -> None:
    finite = np.isfinite(state["qpos"][worlds]).all(axis=1) & np.isfinite(state["qvel"][worlds]).all(axis=1)
    unstable[worlds] |= ~finite


class BatchWorlds:
    """B worlds in one ``mujoco.batch.Batch``, one model per simulation.

    Same interface as :class:`ThreadWorlds`; ``state`` holds ``(B, ...)`` arrays (qpos and
    qvel are live views of the batch's state, other fields are its outputs). A world whose
    step hit an instability is reset by MuJoCo, clock included; the batch cannot report
    warnings, so each world's clock starts at ``CLOCK_START`` (nothing in a locomotion
    model depends on time) and a step that does not advance it by ``nstep`` steps from there
    marks the world ``unstable``.
    """

    CLOCK_START = 1000.0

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
        self._time[worlds] = self.CLOCK_START
        self._clock[worlds] = self.CLOCK_START
        self._batch.forward(worlds)
        self.unstable[worlds] = False

    def step(self, ctrl: np.ndarray, nstep: int, worlds: np.ndarray | None = None) -> None:
        self._sync_models()
        if worlds is None:
            self._ctrl[:] = ctrl
            self._batch.step(nstep=nstep)
            self._clock += nstep * self._timestep
            self.unstable[:] = ~np.isclose(self._time, self._clock, rtol=0, atol=1e-6)
            self._clock[self.unstable] = self._time[self.unstable]
            _flag_non_finite(self.state, self.unstable, np.arange(self.num_worlds))
            return
        worlds = np.asarray(worlds, dtype=np.int64)
        self._ctrl[worlds] = ctrl[worlds]
        self._batch.step(worlds, nstep=nstep)
        self._clock[worlds] += nstep * self._timestep[worlds]
        bad = ~np.isclose(self._time[worlds], self._clock[worlds], rtol=0, atol=1e-6)
        self.unstable[worlds] = bad
        self._clock[worlds[bad]] = self._time[worlds[bad]]
        _flag_non_finite(self.state, self.unstable, worlds)


WorldPool = ThreadWorlds | BatchWorlds


def make_worlds(
    model: mujoco.MjModel,
    num_worlds: int,
    fields: tuple[str, ...] = (),
    *,
    post_constraint: bool = False,
    num_threads: int | None = None,
    backend: str = "auto",
) -> ThreadWorlds | BatchWorlds:
    """The worlds back end: ``"batch"``, ``"threads"`` or ``"auto"`` (batch unless ``post_constraint``)."""
    if backend not in ("auto", "batch", "threads"):
        raise ValueError(f"backend must be one of ['auto', 'batch', 'threads'], got {backend!r}")
    if backend == "batch" and post_constraint:
        raise ValueError("backend 'batch' cannot run mj_rnePostConstraint after a step: use 'threads' or 'auto'")
    if backend == "threads" or (backend == "auto" and post_constraint):
        return ThreadWorlds(model, num_worlds, fields, post_constraint=post_constraint, num_threads=num_threads)
    return BatchWorlds(model, num_worlds, fields, num_threads=num_threads)
