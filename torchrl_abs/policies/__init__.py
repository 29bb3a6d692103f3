"""Policies: the project's own (:mod:`.actor`), those trained anywhere else behind one adapter
protocol (:mod:`.adapters`: TorchRL modules, TorchScript, Stable-Baselines3, callables; :mod:`.onnx_policy`:
ONNX files), and one
loader for all of them (:func:`load_policy`).

=====================  =====================================================================
:mod:`.actor`          actor/critic, frozen observation statistics, policy files
:mod:`.adapters`       :func:`as_policy`, ``load_torchscript``, ``load_sb3``, ``export_torchscript``
:mod:`.adaptive`       a policy blind to its body that estimates it from its own history (RMA)
:mod:`.sb3_files`      Stable-Baselines3 zips and VecNormalize pickles read without unpickling code
:mod:`.onnx_policy`    ONNX models through onnxruntime (``onnx:PATH``), ``load_onnx``, ``export_onnx``
:mod:`.loading`        :func:`load_policy`: shipped names, policy files, ``torchscript:``, ``sb3:``, ``onnx:``
=====================  =====================================================================
"""

from torchrl_abs.policies.actor import (
    POLICY_FORMAT,
    ObservationNormalizer,
    PolicySpec,
    actor_log_std,
    actor_normalizer,
    load_actor,
    load_policy_file,
    make_actor,
    make_critic,
    policy_digest,
    save_policy,
    shipped_policies,
)
from torchrl_abs.policies.adapters import PolicyAdapter, as_policy, export_torchscript, load_sb3, load_torchscript
from torchrl_abs.policies.adaptive import AdaptiveAdapter, AdaptivePolicy, load_adaptive, save_adaptive
from torchrl_abs.policies.loading import POLICY_PREFIXES, canonical_policy_name, load_policy, parse_policy_name
from torchrl_abs.policies.onnx_policy import OnnxAdapter, export_onnx, load_onnx

__all__ = [
    "POLICY_FORMAT",
    "POLICY_PREFIXES",
    "AdaptiveAdapter",
    "AdaptivePolicy",
    "ObservationNormalizer",
    "OnnxAdapter",
    "PolicyAdapter",
    "PolicySpec",
    "actor_log_std",
    "actor_normalizer",
    "as_policy",
    "canonical_policy_name",
    "export_onnx",
    "export_torchscript",
    "load_actor",
    "load_adaptive",
    "load_onnx",
    "load_policy",
    "load_policy_file",
    "load_sb3",
    "load_torchscript",
    "make_actor",
    "make_critic",
    "parse_policy_name",
    "policy_digest",
    "save_adaptive",
    "save_policy",
    "shipped_policies",
]
