"""One runner for a study: several attacks in one folder, each in a run folder of its own. The eps
sweep (:mod:`torchrl_abs.sweep`), the diagnosis (:mod:`torchrl_abs.diagnosis`) and the robustness
protocol (:mod:`torchrl_abs.robustness`) are studies; a leaderboard will be one.

    >>> from torchrl_abs.attack import AttackConfig
    >>> from torchrl_abs.study import Study
    >>> study = Study("runs/my-sweep", "sweep")                                    # doctest: +SKIP
    >>> base = AttackConfig(robot="walker2d", render=False)                        # doctest: +SKIP
    >>> for eps in (0.05, 0.1):                                                    # doctest: +SKIP
    ...     study.add(eps, base.replace(eps=eps), f"length-eps{eps:g}")
    >>> with study.open({"robot": "walker2d", "eps": [0.05, 0.1]}):               # doctest: +SKIP
    ...     results = {eps: study.run(eps) for eps in (0.05, 0.1)}

The rules, the same for every study:

1. **Checks before anything is written.** :class:`Study` checks the folder first (a file, or under
   one: ``ValueError`` naming the path); :meth:`Study.add` checks each member's attack as it is
   added (:func:`~torchrl_abs.attack.preflight`: its settings, policy, memory), so that a bad one is
   refused before any folder is made.
2. **The folder and its lock.** :meth:`Study.open` refuses a folder that holds anything but a study
   of this kind, and takes the folder's lock (a second process on the same folder is refused) for
   everything that follows.
3. **Finished runs, checked inside the lock, before any member runs.** A member's folder holding a
   finished run (``result.json``) of another attack than requested stops the study, naming the
   settings that differ (:func:`~torchrl_abs.attack.run.check_finished_runs`): it would be reused.
4. **Run or reuse.** :meth:`Study.run` reuses a finished member, resumes a killed one, runs a
   missing one (:func:`~torchrl_abs.attack.run.run_or_reuse`), when the study asks for it (a
   diagnosis stops its ladder early: not every member runs).
5. **A keyed cache.** :meth:`Study.cached`: a JSON file of the folder is reused when it was made
   with the same key (the settings that made it), else made again and written.
6. **config.json on a rerun.** The folder's ``config.json`` holds the study's own settings (each
   attack's are in its own folder). It is written when the folder is created, and replaced by the
   settings of every later call when that call finishes, with the summary files it writes beside
   it: ``config.json`` always describes the summary next to it (``sweep.csv``, ``diagnosis.json``,
   ``protocol.json``, ...). A call that is refused, fails or is interrupted leaves it as it was.
"""

from __future__ import annotations

import contextlib
import json
import os
from collections.abc import Callable, Hashable, Iterator

from torchrl_abs.attack import AttackConfig, preflight
from torchrl_abs.attack.run import check_finished_runs, run_or_reuse
from torchrl_abs.io import RunFolder, portable, write_json

__all__ = ["Study"]


def _recorded_key(data: dict):
    """The key a cached file of :meth:`Study.cached` was made with: its ``"key"`` entry."""
    return data.get("key")


class Study:
    """Several attacks in one folder ``out``, a run folder of ``kind`` (``"sweep"``, ...): the rules
    of the module docstring. ``out`` is checked here, before anything else."""

    def __init__(self, out: str | os.PathLike, kind: str):
        self.folder = RunFolder(out, kind)
        self.folder.check_path()  # a file, or under one: said first
        self.members: dict[Hashable, tuple[AttackConfig, str]] = {}
        self._held = False

    @property
    def root(self) -> str:
        return self.folder.root

    def path(self, *names: str) -> str:
        """A path inside the study's folder."""
        return os.path.join(self.root, *names)

    # ------------------------------------------------------------------ members
    def add(self, key: Hashable, config: AttackConfig, folder: str) -> AttackConfig:
        """A member: the attack ``config`` in ``folder`` (relative to the study's), checked now
        (:func:`~torchrl_abs.attack.preflight`; ValueError naming the setting). Returns the checked
        config, the one the member runs with."""
        if self._held:
            raise RuntimeError("add every member before open(): they are checked before anything is written")
        if key in self.members:
            raise ValueError(f"study member {key!r} is added twice")
        checked = preflight(config).config
        self.members[key] = (checked, self.path(folder))
        return checked

    def config(self, key: Hashable) -> AttackConfig:
        """The checked config of member ``key``."""
        return self.members[key][0]

    def folder_of(self, key: Hashable) -> str:
        """The run folder of member ``key``."""
        return self.members[key][1]

    def finished(self, key: Hashable) -> bool:
        """Whether member ``key`` has a finished run (its ``result.json``)."""
        return os.path.isfile(os.path.join(self.folder_of(key), "result.json"))

    # ------------------------------------------------------------------ the folder
    @contextlib.contextmanager
    def open(self, settings: dict) -> Iterator[Study]:
        """Work in the folder: its kind checked, its lock held, the finished runs checked (all inside
        the lock, before any member runs). A new folder is created with ``settings`` as its
        ``config.json``; in an existing one, ``settings`` replace ``config.json`` when the block
        finishes without an exception (rule 6 of the module docstring)."""
        new = self.folder.is_empty()
        if not new and self.folder.recorded_kind() != self.folder.kind:
            self.folder.check_new()  # raises, naming what the folder holds
        with self.folder.lock():
            check_finished_runs({folder: cfg for cfg, folder in self.members.values()})
            if new:
                self.folder.create(settings)
            self._held = True
            try:
                yield self
            finally:
                self._held = False
            if not new:  # the call finished: config.json describes the summary it wrote
                write_json(self.folder.path("config.json"), settings)

    def _check_held(self, what: str) -> None:
        if not self._held:
            raise RuntimeError(f"{what} works in the study's folder: call it inside `with study.open(...)`")

    def run(self, key: Hashable, *, progress: bool = False) -> dict:
        """The result (``result.json``'s dict) of member ``key``: reused, resumed or run."""
        self._check_held("run")
        cfg, folder = self.members[key]
        return run_or_reuse(cfg, folder, progress=progress)

    def cached(
        self,
        name: str,
        key,
        compute: Callable[[], dict],
        *,
        key_of: Callable[[dict], object] | None = None,
    ) -> tuple[dict, bool]:
        """The JSON file ``name`` (relative to the study's folder) when it was made with ``key``,
        else ``compute()``'s dict, written there; returns ``(data, reused)``.

        ``key_of(data)``: the key a file was made with. By default the file records it: the dict
        written is ``{"key": key, **compute()}``; with ``key_of`` (a file of another format, such
        as an evaluation summary, that holds its settings in fields of its own) ``compute()``'s
        dict is written as it is."""
        self._check_held("cached")
        path = self.path(name)
        key_of = key_of or _recorded_key
        if os.path.isfile(path):
            with open(path) as f:
                data = json.load(f)
            if key_of(data) == portable(key):  # the file records its paths portably (io.portable)
                return data, True
        data = compute()
        if key_of is _recorded_key:
            data = {"key": key, **data}
        os.makedirs(os.path.dirname(path), exist_ok=True)
        write_json(path, data)
        return data, False
