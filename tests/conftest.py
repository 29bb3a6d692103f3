"""Fixtures shared by the test modules."""

from __future__ import annotations

import os

# Offscreen rendering (the attack's pictures) needs an OpenGL backend chosen before mujoco is
# imported: the README's plain `python -m pytest -q` works without setting it by hand.
os.environ.setdefault("MUJOCO_GL", "egl")

import pytest
import torch

from torchrl_abs.policies import PolicySpec, actor_normalizer, make_actor, save_policy


@pytest.fixture(scope="session")
def policy_file(tmp_path_factory):
    """An untrained Walker2d policy file (random weights, non-trivial normaliser statistics)."""
    torch.manual_seed(0)
    spec = PolicySpec(17, 6, (-1.0,) * 6, (1.0,) * 6)
    actor = make_actor(spec)
    actor_normalizer(actor).update(torch.randn(100, 17))
    return save_policy(tmp_path_factory.mktemp("policy") / "walker.pt", actor, spec, robot="walker2d")


@pytest.fixture(autouse=True)
def _run_in_a_temporary_folder(tmp_path, monkeypatch):
    """Every test runs in its own folder: whatever writes to the working directory (MuJoCo's
    MUJOCO_LOG.TXT on a warning, a default runs/ folder) stays out of the checkout."""
    monkeypatch.chdir(tmp_path)
