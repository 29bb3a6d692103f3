"""Body-shape spaces: the perturbation ``delta`` of the paper and what it does to a robot.

``b_adv = (1 + delta) * b`` with ``b`` the lengths, the thicknesses, or both (concatenated,
lengths first) of the robot's parts, and ``||delta||_inf <= eps``.

    >>> from torchrl_abs.morphology import BodyShapeSpace
    >>> space = BodyShapeSpace("walker2d", attack="length", eps=0.05)
    >>> space.dim, space.names[:2]
    (7, ['torso', 'right thigh'])
    >>> model = space.apply([0.05, 0, 0, 0, 0, 0, -0.05])  # a compiled mujoco.MjModel
"""

from __future__ import annotations

import os
from collections.abc import Sequence

import mujoco
import numpy as np

from torchrl_abs.choices import ATTACKS
from torchrl_abs.morphology.base import BuiltBody, Part, ShapeModel
from torchrl_abs.morphology.export import spec_to_xml, write_model
from torchrl_abs.morphology.models import body_model
from torchrl_abs.robots import Robot

__all__ = ["ATTACKS", "BodyShapeSpace", "ModelSpace", "check_delta"]

#: the attack kinds: which attribute of the parts ``delta`` scales.


class ModelSpace:
    """What every space builds from its :meth:`build` (``delta`` -> :class:`BuiltBody`): compiled
    models, one or a batch, and the standalone MJCF. A space defines ``build`` and ``validate``."""

    def apply(self, delta) -> mujoco.MjModel:
        """The compiled ``MjModel`` of ``delta``, built from the unmodified MJCF."""
        return self.build(delta).model

    def apply_batch(self, deltas) -> list[mujoco.MjModel]:
        """One compiled model per row of ``deltas`` (N, D)."""
        return [self.build(d).model for d in self.validate(deltas, batch=True)]

    def to_xml(self, delta) -> str:
        """Standalone MJCF text of the body, at full precision (reloads as :meth:`apply`)."""
        built = self.build(delta)
        return spec_to_xml(built.spec, built.model)

    def write_xml(self, delta, path: str | os.PathLike) -> str:
        """Write :meth:`to_xml` to ``path`` (loadable by ``gymnasium.make(..., xml_file=path)``). A
        robot with mesh files (the H1) gets them copied into ``meshes/`` beside ``path``, so that the
        file loads on its own with ``mujoco.MjModel.from_xml_path``."""
        built = self.build(delta)  # validates delta before anything is written
        return write_model(built.spec, built.model, os.fspath(path))


class BodyShapeSpace(ModelSpace):
    """The space of body-shape perturbations of one robot for one attack kind.

    Args:
        robot: a registered robot name (``"walker2d"``, ``"ant"``, ``"humanoid"``,
            ``"dmc-walker"``) or a :class:`~torchrl_abs.robots.Robot`.
        attack: ``"length"``, ``"thickness"`` or ``"both"``.
        eps: the bound on ``||delta||_inf``, in (0, 1).
        keep_clearance: after an edit, shift the root so that the lowest point of the body
            keeps its nominal height above the floor (default True: no body starts inside
            the floor or in the air).
        render_assets: keep the MJCF's textures in the bodies it builds (default True: they are
            drawn); ``False`` for bodies that are only simulated (:class:`~torchrl_abs.envs.MultiBodyEnv`:
            a dm_control robot's skybox is 11.5 MB in every compiled body).

    Attributes:
        parts: the parts ``delta`` acts on, one per dimension (for ``"both"``, the length
            parts then all parts).
        names: display names, one per dimension (``"both"`` appends `` length`` /
            `` thickness``).
        nominal: ``b``, (dim,) nominal lengths / radii in m.
    """

    def __init__(
        self,
        robot: str | Robot,
        attack: str = "length",
        eps: float = 0.05,
        *,
        keep_clearance: bool = True,
        render_assets: bool = True,
    ):
        if attack not in ATTACKS:
            raise ValueError(f"attack must be one of {list(ATTACKS)}, got {attack!r}")
        if isinstance(eps, bool) or not isinstance(eps, (int, float, np.floating)) or not (0.0 < float(eps) < 1.0):
            raise ValueError(f"eps must be a number in (0, 1), got {eps!r}")
        self.body: ShapeModel = body_model(robot, render_assets=render_assets)
        self.robot = self.body.robot
        self.attack = attack
        self.eps = float(eps)
        self.keep_clearance = bool(keep_clearance)
        lp, tp = self.body.length_parts, self.body.thickness_parts
        if attack == "length":
            self.parts: list[Part] = list(lp)
            self.names = [p.name for p in lp]
            self.nominal = np.array([p.length for p in lp])
        elif attack == "thickness":
            self.parts = list(tp)
            self.names = [p.name for p in tp]
            self.nominal = np.array([p.thickness for p in tp])
        else:
            self.parts = [*lp, *tp]
            self.names = [f"{p.name} length" for p in lp] + [f"{p.name} thickness" for p in tp]
            self.nominal = np.array([p.length for p in lp] + [p.thickness for p in tp])
        if not self.parts:
            raise ValueError(f"robot {self.robot.name!r} has no part with a {attack}")

    def __repr__(self) -> str:
        return f"BodyShapeSpace(robot={self.robot.name!r}, attack={self.attack!r}, eps={self.eps}, dim={self.dim})"

    @property
    def dim(self) -> int:
        """D, the number of components of ``delta``."""
        return len(self.parts)

    # ------------------------------------------------------------------ validation
    def validate(self, delta, *, batch: bool = False) -> np.ndarray:
        """Check ``delta`` and return it as float64.

        Args:
            delta: (D,) perturbation, or (N, D) with ``batch=True``.

        Raises:
            ValueError: wrong shape, non-finite values, a component <= -1, or
                ``|delta| > eps``; the message names ``delta`` and the allowed values.
        """
        return check_delta(
            delta, self.dim, self.eps, batch=batch, what=f"{self.attack} attack on {self.robot.name}", names=self.names
        )

    # ------------------------------------------------------------------ the map
    def values(self, delta) -> np.ndarray:
        """``(1 + delta) * b``: (D,) perturbed lengths / radii in m."""
        return self.nominal * (1.0 + self.validate(delta))

    def sample(self, n: int, rng: np.random.Generator | int | None = None) -> np.ndarray:
        """(n, D) perturbations drawn uniformly from the box ``[-eps, eps]^D``."""
        rng = np.random.default_rng(rng)
        return rng.uniform(-self.eps, self.eps, size=(int(n), self.dim))

    def build(self, delta) -> BuiltBody:
        """Edit a fresh copy of the robot's spec and compile it: ``(spec, model, root_shift)``."""
        d = self.validate(delta)
        nl = len(self.body.length_parts)
        if self.attack == "length":
            return self.body.build(d, None, keep_clearance=self.keep_clearance)
        if self.attack == "thickness":
            return self.body.build(None, d, keep_clearance=self.keep_clearance)
        return self.body.build(d[:nl], d[nl:], keep_clearance=self.keep_clearance)

    def measure(self, model: mujoco.MjModel) -> np.ndarray:
        """The (D,) lengths / radii of this space's parts in a compiled model."""
        lengths, thick = self.body.measure(model)
        if self.attack == "length":
            return lengths
        if self.attack == "thickness":
            return thick
        return np.concatenate([lengths, thick])

    def table(self, delta: Sequence[float]) -> list[dict]:
        """Per-part rows: name, nominal, perturbed value and delta in percent."""
        d = self.validate(delta)
        return [
            {"part": name, "nominal": float(b), "perturbed": float(b * (1 + x)), "delta_percent": float(100 * x)}
            for name, b, x in zip(self.names, self.nominal, d, strict=True)
        ]


def check_delta(delta, dim: int, eps: float, *, batch: bool, what: str, names) -> np.ndarray:
    """``delta`` as float64, ``(dim,)`` (``(N, dim)`` with ``batch``), inside the box of ``eps``
    (with slack for float32 inputs), each component > -1; ValueError naming ``delta`` otherwise."""
    try:
        arr = np.asarray(delta.detach().cpu().numpy() if hasattr(delta, "detach") else delta, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"delta must be an array of numbers, got {type(delta).__name__}") from None
    want = f"(N, {dim})" if batch else f"({dim},)"
    if (batch and (arr.ndim != 2 or arr.shape[1] != dim)) or (not batch and arr.shape != (dim,)):
        raise ValueError(f"delta must have shape {want} for {what} (parts: {names}), got shape {tuple(arr.shape)}")
    if not np.all(np.isfinite(arr)):
        raise ValueError("delta must be finite (no NaN or inf)")
    if np.any(arr <= -1.0):
        raise ValueError(f"delta must be > -1 (a part cannot shrink to zero), got min {arr.min():.6g}")
    worst = float(np.max(np.abs(arr))) if arr.size else 0.0
    if worst > eps * (1.0 + 1e-6):  # slack for float32 inputs such as torch.full(..., eps)
        raise ValueError(f"delta must satisfy |delta| <= eps = {eps}, got max |delta| = {worst:.6g}")
    return arr
