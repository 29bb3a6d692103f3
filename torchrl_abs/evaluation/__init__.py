"""Evaluate bodies under a fixed policy: N perturbations x M episodes -> TensorDict [N, M].

    >>> import torch
    >>> from torchrl_abs import load_policy
    >>> from torchrl_abs.evaluation import make_evaluator
    >>> ev = make_evaluator("walker2d", load_policy("walker2d"), attack="length", eps=0.05, max_episode_steps=100)
    >>> deltas = torch.tensor([[0.0] * 7, [0.05] * 7])   # (N, D): the clean body, every part 5% longer
    >>> out = ev.evaluate(deltas, episodes=3)            # M = 3 episodes of each body
    >>> out["return"].shape                              # [N, M]; out["return"].mean(-1) is the fitness
    torch.Size([2, 3])

One protocol (:class:`EpisodeEvaluator`), one result type (a TensorDict of :data:`EPISODE_FIELDS`),
three backends, one factory (:func:`make_evaluator`) that the attack, ``evaluate.py``, the
robustness card and training all use:

=====================  =====================================================================
:mod:`.batched`        :class:`Evaluator`: the batched env, every world its own body (default)
:mod:`.gym`            :class:`GymEvaluator`: TorchRL ``SerialEnv`` / ``ParallelEnv`` of Gymnasium
:mod:`.ray`            :class:`RayEvaluator`: the batched evaluator on Ray actors
:mod:`.base`           the protocol, the action noise, memory checks, summaries of episodes
:mod:`.summary`        :func:`evaluation_summary`: what ``evaluate.py`` reports of one body
=====================  =====================================================================
"""

from torchrl_abs.evaluation.base import (
    EPISODE_FIELDS,
    EpisodeEvaluator,
    EpisodeNoise,
    available_memory,
    body_capacity,
    check_memory,
    confidence_interval,
    evaluate_policy,
    proportion_interval,
    require_memory,
)
from torchrl_abs.evaluation.batched import Evaluator
from torchrl_abs.evaluation.factory import make_evaluator
from torchrl_abs.evaluation.gym import GymEvaluator, check_worker_memory, max_workers
from torchrl_abs.evaluation.ray import RayEvaluator, require_ray
from torchrl_abs.evaluation.summary import PER_EPISODE, evaluation_summary, read_body

__all__ = [
    "EPISODE_FIELDS",
    "PER_EPISODE",
    "EpisodeEvaluator",
    "EpisodeNoise",
    "Evaluator",
    "GymEvaluator",
    "RayEvaluator",
    "available_memory",
    "body_capacity",
    "check_memory",
    "check_worker_memory",
    "confidence_interval",
    "evaluate_policy",
    "evaluation_summary",
    "make_evaluator",
    "max_workers",
    "proportion_interval",
    "read_body",
    "require_memory",
    "require_ray",
]
