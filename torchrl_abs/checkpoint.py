"""Checkpoints of a run folder: ``torch.save`` written whole or not at all, read with
``weights_only=True`` (no code is unpickled)."""

from __future__ import annotations

import io
import os

import torch

from torchrl_abs.io import RunFolder, atomic_write

__all__ = ["load_checkpoint", "save_checkpoint"]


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
