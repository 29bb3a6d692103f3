"""Diagnostics of a perturbed body: left-right asymmetry of delta and the centre-of-mass shift.

The paper's two findings about adversarial bodies: they break left-right symmetry, or they
shift the centre of gravity. Both are measured here from the body-shape space and MuJoCo's own
kinematics.
"""

from __future__ import annotations

import mujoco
import numpy as np

__all__ = ["asymmetry", "com_shift", "mirrored", "paired_parts"]


def paired_parts(names: list[str]) -> list[tuple[int, int]]:
    """Index pairs ``(right, left)`` of parts whose names differ only by right/left."""
    pairs = []
    for i, name in enumerate(names):
        if "right" in name:
            twin = name.replace("right", "left")
            if twin in names:
                pairs.append((i, names.index(twin)))
    return pairs


def mirrored(names: list[str], delta) -> list[float]:
    """``delta`` with every right part's value and its left twin's swapped (the mirror image of
    the body; unpaired parts keep theirs). ValueError if no part has a twin."""
    pairs = paired_parts(names)
    if not pairs:
        raise ValueError(f"no right/left pairs among the parts {names}: the body has no mirror image")
    d = [float(x) for x in np.asarray(delta, dtype=np.float64)]
    out = list(d)
    for r, left in pairs:
        out[r], out[left] = d[left], d[r]
    return out


def asymmetry(names: list[str], delta, eps: float) -> dict:
    """Left-right asymmetry of ``delta``.

    Returns ``{"index", "pairs"}``: ``index`` is the mean over right/left pairs of
    ``|delta_right - delta_left| / (2 eps)``, in [0, 1] (0: symmetric; 1: every right part at
    +eps and its left twin at -eps, or the reverse); ``pairs`` lists each pair's difference in
    percentage points (right minus left).
    """
    d = np.asarray(delta, dtype=np.float64)
    pairs = paired_parts(names)
    if not pairs:
        return {"index": None, "pairs": {}}
    diffs = {f"{names[r]} - {names[left]}": round(100 * float(d[r] - d[left]), 4) for r, left in pairs}
    index = float(np.mean([abs(d[r] - d[left]) for r, left in pairs]) / (2 * eps))
    return {"index": index, "pairs": diffs}


def _com_in_root_frame(model: mujoco.MjModel) -> tuple[np.ndarray, float]:
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    root = 1
    rot = data.xmat[root].reshape(3, 3)
    return rot.T @ (data.subtree_com[root] - data.xpos[root]), float(data.subtree_com[root][2])


def com_shift(clean: mujoco.MjModel, perturbed: mujoco.MjModel) -> dict:
    """Centre of mass of the whole robot at its initial pose, in the root body's frame.

    Returns the clean and perturbed positions relative to the root body (m; x forward, y left,
    z up for the Gymnasium robots), their difference, the change of the COM's height above the
    floor, and the total masses (kg).
    """
    c0, h0 = _com_in_root_frame(clean)
    c1, h1 = _com_in_root_frame(perturbed)
    return {
        "clean_m": c0.round(6).tolist(),
        "perturbed_m": c1.round(6).tolist(),
        "shift_m": (c1 - c0).round(6).tolist(),
        "height_change_m": round(h1 - h0, 6),
        "mass_clean_kg": round(float(clean.body_mass.sum()), 6),
        "mass_perturbed_kg": round(float(perturbed.body_mass.sum()), 6),
    }
