"""Checkpoints of a run folder and the one way a run resumes from them: training
(:func:`~torchrl_abs.training.run.train`), adaptation
(:func:`~torchrl_abs.training.adaptation.train_adaptive`) and the attack
(:func:`~torchrl_abs.attack.run_attack`) all start, resume and checkpoint through :class:`ResumableRun`.

    >>> import tempfile
    >>> out = tempfile.mkdtemp() + "/run"
    >>> run = ResumableRun(out, "demo", "checkpoint.pt")
    >>> with run.open(resume=False, config={"seed": 0}):  # a new run: config.json, under the folder's lock
    ...     run.save({"iteration": 1, "config": {"seed": 0}})  # written whole or not at all
    >>> with run.open(resume=True) as point:  # later, maybe in another process
    ...     point.config, point.state["iteration"], point.changes
    ({'seed': 0}, 1, [])

A checkpoint is a ``torch.save`` file written atomically (the previous one stays if writing fails) and
read with ``weights_only=True`` (no code is unpickled). :class:`StopRequest` turns Ctrl-C into "stop
after the next checkpoint".
"""

from __future__ import annotations

import contextlib
import io
import os
import signal
import threading
from collections.abc import Iterator
from dataclasses import dataclass, field

import torch

from torchrl_abs.io import RunFolder, atomic_write, write_json

__all__ = ["ResumableRun", "ResumePoint", "StopRequest", "load_checkpoint", "save_checkpoint"]


def save_checkpoint(folder: RunFolder, name: str, payload: dict) -> None:
    """A checkpoint, written whole or not at all (the previous one stays if writing fails)."""
    buffer = io.BytesIO()
    torch.save(payload, buffer)
    atomic_write(folder.path(name), buffer.getvalue())


def load_checkpoint(folder: RunFolder, name: str) -> dict:
    """A checkpoint written by :func:`save_checkpoint`; ValueError naming the file when it is
    missing, corrupt or not a checkpoint (the run cannot be resumed)."""
    path = folder.path(name)
    if not os.path.isfile(path):
        raise ValueError(f"{folder.root} is not a resumable {folder.kind} run (no {name})")
    try:
        state = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as e:
        raise ValueError(
            f"checkpoint {path} is corrupt or unreadable ({type(e).__name__}): the run cannot be resumed; "
            "start it anew in another out"
        ) from None
    if not isinstance(state, dict):
        raise ValueError(f"checkpoint {path} is corrupt (not a checkpoint); start the run anew in another out")
    return state


@dataclass
class ResumePoint:
    """Where a resumed run continues from (:meth:`ResumableRun.open` with ``resume=True``).

    Attributes:
        config: the run's ``config.json``, as recorded.
        state: its last checkpoint; ``None`` when the run stopped before its first one (it computed
            nothing: it starts again from ``config``).
        changes: the settings changed by its resumes so far (the checkpoint's ``"changes"``), each
            ``{"iteration", "setting", "from", "to"}``; :meth:`change` adds one.
    """

    config: dict
    state: dict | None
    changes: list[dict] = field(default_factory=list)

    def change(self, setting: str, old, new, iteration: int) -> None:
        """Record that this resume changes ``setting`` from ``old`` to ``new``, taking effect at ``iteration``."""
        self.changes.append({"iteration": iteration, "setting": setting, "from": old, "to": new})


class ResumableRun:
    """A run folder of one ``kind`` whose progress is one checkpoint file: start the run, resume it,
    checkpoint it, the same way for every kind.

    Args:
        out: the run folder; ``None``: a run without one (nothing written, nothing to resume:
            :meth:`open` holds nothing, :meth:`save` and :meth:`record_config` do nothing).
        kind: the kind of run (``run.json``); a folder of another kind is refused.
        checkpoint: the checkpoint's file name in the folder.
    """

    def __init__(self, out: str | os.PathLike | None, kind: str, checkpoint: str = "checkpoint.pt"):
        self.folder = None if out is None else RunFolder(out, kind)
        self.kind, self.checkpoint = kind, checkpoint

    @property
    def root(self) -> str | None:
        """The folder (``None`` without one)."""
        return None if self.folder is None else self.folder.root

    @contextlib.contextmanager
    def open(self, *, resume: bool, config: dict | None = None) -> Iterator[ResumePoint | None]:
        """Hold the run folder for the run's work (its lock, released on exit, whatever happens).

        A new run (``resume=False``): the folder must be new, empty or a run of this kind that computed
        nothing yet (ValueError naming it, before the lock is taken: no lock is left in someone else's
        folder); under the lock it gets ``run.json`` and ``config`` as ``config.json``. Yields ``None``.

        A resumed run: the folder must hold a run of this kind with a readable ``config.json``
        (ValueError naming the folder or file; checked before the lock is taken, so that nothing is
        created); under the lock, its ``config.json`` and checkpoint are read (the checkpoint is skipped
        when the run computed nothing yet) and yielded as a :class:`ResumePoint`. A second process
        working in the folder is refused (ValueError naming it).

        Without a folder: yields ``None`` and holds nothing; ``resume`` is then a ValueError.
        """
        if self.folder is None:
            if resume:
                raise ValueError("resume continues a run in its folder: give out")
            yield None
            return
        if resume:
            self.folder.read_config()  # writes nothing: a folder that is not a run stays as it is
        else:
            self.folder.check_new()  # writes nothing: the lock is not left in a folder of someone else's
        with self.folder.lock():  # before anything of the run is read or written
            if not resume:
                self.folder.create(config)
                yield None
                return
            recorded = self.folder.read_config()
            state = None if self.folder.restartable() else load_checkpoint(self.folder, self.checkpoint)
            yield ResumePoint(recorded, state, list(state.get("changes", [])) if state is not None else [])

    def record_config(self, config: dict) -> None:
        """Write ``config`` as the run's ``config.json`` (a resumed run's settings, its changes applied)."""
        if self.folder is not None:
            write_json(self.folder.path("config.json"), config)

    def save(self, payload: dict) -> None:
        """The run's checkpoint, written whole or not at all (:func:`save_checkpoint`); nothing without a folder."""
        if self.folder is not None:
            save_checkpoint(self.folder, self.checkpoint, payload)


class StopRequest:
    """Ctrl-C (SIGINT) and SIGTERM as a request to stop at the next checkpoint.

    Within the context the first signal only sets :attr:`requested`: the loop finishes its iteration,
    checkpoints it and raises ``KeyboardInterrupt``; a second signal interrupts at once. The handlers
    are installed only in the main thread (elsewhere the context does nothing) and the previous ones
    are restored on exit.

        >>> with StopRequest() as stop:
        ...     for iteration in range(3):
        ...         pass  # one iteration of work, then its checkpoint
        ...         if stop.requested:
        ...             raise KeyboardInterrupt
    """

    def __init__(self):
        self.requested = False
        self._previous = {}

    def _handle(self, signum, frame):
        if self.requested:
            raise KeyboardInterrupt
        self.requested = True

    def __enter__(self) -> StopRequest:
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                self._previous[sig] = signal.signal(sig, self._handle)
        return self

    def __exit__(self, *exc) -> bool:
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)
        return False
