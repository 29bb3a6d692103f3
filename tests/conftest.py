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


@pytest.fixture(scope="session")
def unitree_root():
    """A clone of unitreerobotics/unitree_rl_gym (H1 model, pretrained policy, deploy config):
    ``$UNITREE_RL_GYM``, else the workplace's copy beside the checkout; skips when neither exists."""
    from pathlib import Path

    beside = Path(__file__).resolve().parents[1].parent / "shared" / "third_party" / "unitree_rl_gym"
    candidates = [os.environ.get("UNITREE_RL_GYM"), beside]
    for c in candidates:
        if c and (Path(c) / "resources/robots/h1/scene.xml").is_file():
            return str(c)
    pytest.skip(
        "the Unitree H1 assets are absent: set UNITREE_RL_GYM to a clone of github.com/unitreerobotics/unitree_rl_gym"
    )
