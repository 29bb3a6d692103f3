"""What a training checkpoint keeps besides the networks, so that a run resumed from it continues
as the uninterrupted run does, bit for bit: the episodes in flight in the batched env's worlds
(their physics state, bodies, step counters, delays and reset noise), the collector's carrier (the
observation each world acts on next, its running return) and the minibatch sampler's order.

    >>> from torchrl.collectors import Collector
    >>> from torchrl.data import LazyTensorStorage, ReplayBuffer
    >>> from torchrl.data.replay_buffers.samplers import SamplerWithoutReplacement
    >>> def parts():  # a batched env, a collector (random actions) and a minibatch buffer
    ...     env = MultiBodyEnv("walker2d", num_worlds=2, seed=0, max_episode_steps=10)
    ...     buffer = ReplayBuffer(storage=LazyTensorStorage(8), sampler=SamplerWithoutReplacement(), batch_size=4)
    ...     return env, Collector(env, None, frames_per_batch=8, total_frames=-1), buffer
    >>> env, collector, buffer = parts()
    >>> batch = next(iter(collector))  # 4 steps of each world: episodes in flight
    >>> saved = rollout_state(env, collector, buffer)  # what a checkpoint keeps
    >>> env2, collector2, buffer2 = parts()  # a resumed run's, freshly reset
    >>> load_rollout_state(env2, collector2, buffer2, saved)  # the same episodes, bit for bit
    True
    >>> bool((env2.worlds.state["qpos"] == env.worlds.state["qpos"]).all())
    True

TorchRL's own envs (``--env serial|parallel``: Gymnasium workers) cannot hand their episodes over:
:func:`rollout_state` returns ``None`` for them and a resumed run starts new episodes there (see
docs/training.md, "Resuming").
"""

from __future__ import annotations

import json

import mujoco
import numpy as np
import torch
from torchrl.envs import TransformedEnv

from torchrl_abs.envs import MultiBodyEnv
from torchrl_abs.envs.worlds import BatchWorlds

__all__ = ["load_rollout_state", "rollout_state"]

_INTEGRATION = mujoco.mjtState.mjSTATE_INTEGRATION
#: the batched env's per-world arrays a step reads or writes besides the physics
_ENV_ARRAYS = ("_delta", "_latency", "_sent", "_steps", "_last_action", "_done", "_term_prev", "_trunc_prev")


def _base(env) -> MultiBodyEnv | None:
    base = env.base_env if isinstance(env, TransformedEnv) else env
    return base if isinstance(base, MultiBodyEnv) else None


def rollout_state(env, collector, buffer) -> dict | None:
    """The state a collection continues from, as tensors and text (a ``weights_only`` checkpoint
    reads it); ``None`` when ``env`` is not the batched env."""
    base = _base(env)
    # TorchRL's collector keeps the observation each world acts on next in ``_carrier`` (torchrl 0.15);
    # a version without it cannot hand its episodes over: the resume is then recorded as not exact
    carrier = getattr(collector, "_carrier", None)
    if base is None or carrier is None:
        return None
    worlds = base.worlds
    if isinstance(worlds, BatchWorlds):
        physics = torch.as_tensor(np.array(worlds._batch.state))
    else:
        rows = []
        for m, d in zip(worlds.models, worlds.datas, strict=True):
            row = np.empty(mujoco.mj_stateSize(m, _INTEGRATION))
            mujoco.mj_getState(m, d, row, _INTEGRATION)
            rows.append(row)
        physics = torch.as_tensor(np.stack(rows))
    return {
        "env": {name: torch.as_tensor(np.array(getattr(base, name))) for name in _ENV_ARRAYS},
        "last_obs": None if base._last_obs is None else torch.as_tensor(np.array(base._last_obs)),
        "rng": json.dumps(base._rng.bit_generator.state),  # PCG64's 128-bit ints, as text
        "physics": physics,
        "fields": {f: torch.as_tensor(np.array(worlds.state[f])) for f in worlds.fields},
        "clock": torch.as_tensor(worlds._clock.copy()),
        "unstable": torch.as_tensor(worlds.unstable.copy()),
        "carrier": [
            [list(key) if isinstance(key, tuple) else [key], value.clone()]
            for key, value in carrier.items(include_nested=True, leaves_only=True)
        ],
        "sampler": dict(buffer.sampler.state_dict()),
    }


def load_rollout_state(env, collector, buffer, state: dict | None) -> bool:
    """Put the state of :func:`rollout_state` back into a freshly made ``env``, ``collector`` and
    ``buffer`` (after the collector's first reset). Returns whether the continuation is exact:
    False when there is nothing to restore (TorchRL's envs, a checkpoint from before this was
    kept), the carrier lacks a key the env reports, or a world's observed fields do not come back
    bit for bit."""
    base = _base(env)
    carrier = getattr(collector, "_carrier", None)
    if base is None or state is None or carrier is None:
        return False
    worlds = base.worlds
    B = base.batch_size[0]
    base._set_bodies(np.arange(B), state["env"]["_delta"].numpy())  # the bodies first: they make new data
    for name, value in state["env"].items():
        getattr(base, name)[...] = value.numpy()
    base._last_obs = None if state["last_obs"] is None else state["last_obs"].numpy().copy()
    base._rng.bit_generator.state = json.loads(state["rng"])
    physics = state["physics"].numpy()
    if isinstance(worlds, BatchWorlds):
        worlds._sync_models()
        worlds._batch.state[...] = physics
        if base.task.step_stage > int(mujoco.mjtStage.mjSTAGE_NONE):  # what the step computed at the new state
            worlds._run_batch(lambda: worlds._batch.forward(stage=base.task.step_stage))
    else:
        for m, d, row in zip(worlds.models, worlds.datas, physics, strict=True):
            mujoco.mj_setState(m, d, np.ascontiguousarray(row), _INTEGRATION)
        for f, value in state["fields"].items():
            worlds.state[f][...] = value.numpy()
    worlds._clock[...] = state["clock"].numpy()
    worlds.unstable[...] = state["unstable"].numpy()
    exact = all(np.array_equal(np.asarray(worlds.state[f]), v.numpy()) for f, v in state["fields"].items())
    saved = {tuple(key): value for key, value in state["carrier"]}
    keys = {key if isinstance(key, tuple) else (key,) for key in carrier.keys(include_nested=True, leaves_only=True)}
    exact &= keys <= set(saved)  # the saved one also holds the last step's action (written anew)
    for key, value in saved.items():
        carrier.set(key, value.clone())
    buffer.sampler.load_state_dict(state["sampler"])
    return bool(exact)
