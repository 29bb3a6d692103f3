"""ONNX policies (``onnx:PATH``): a model file run by onnxruntime on the CPU, as deployed policies ship.

Isaac Lab, mjlab, MuJoCo Playground and rsl_rl export their policies as ONNX files; this adapter runs
one in the project's evaluators. What is read from the file (nothing is assumed about the names):

- the model's one input (the observation, ``(batch, obs)``, float32 or float64) and its outputs
  (``(batch, act)``): their names, shapes and types, from ``InferenceSession.get_inputs()`` /
  ``get_outputs()``; with several outputs, ``onnx:PATH?output=NAME`` picks one (refused with the
  list of names otherwise). A model with more inputs (recurrent state in and out) is refused,
  naming them.
- external data: weights saved beside the model (``onnx.save_model(..., save_as_external_data=True)``,
  e.g. ``policy.onnx.data``) are found by onnxruntime relative to the model file; a missing one is
  named before anything runs, and the digest covers them.

An ONNX policy is deterministic: it outputs its actions (``noise == "none"``), as a TorchScript one
does, so ``--deterministic`` changes nothing for it.

Batches. Every step of an evaluation asks for the actions of all ``B`` worlds at once. A model with a
dynamic batch dimension gets one call. A model exported with a fixed batch of 1 (the usual export of
a deploy policy) would need ``B`` calls (~25 µs each on a 2-core machine: a fifth of the env step
of 256 Walker2d worlds, 30 times the one call; ``benchmarks/onnx_policy.py``), so the adapter
makes the batch dimension of its input and outputs dynamic in a copy of the graph held in memory (the
``onnx`` package), checks on a probe batch that each row's actions equal that row's batch-1 call (a
graph that hard-codes the batch, e.g. a ``Reshape`` to ``[1, -1]``, fails it), and runs the whole
batch in one call; when the check fails it falls back to one call per world and says why in
:meth:`OnnxAdapter.describe`. ``?batch=rows`` asks
for one call per world whatever the model: each episode's actions are then its own batch-1 calls,
independent of the other worlds (``batch_invariant``), as the policy's authors run it.

``?threads=N``: onnxruntime's intra-op threads (default 1: the worlds' physics has the cores).
Needs ``pip install -e ".[onnx]"`` (onnxruntime and onnx).
"""

from __future__ import annotations

import io
import os
import warnings

import numpy as np
import torch

from torchrl_abs.io import atomic_write
from torchrl_abs.policies.adapters import PolicyAdapter, _MeanAction, file_digest

__all__ = ["ONNX_OPTIONS", "OnnxAdapter", "export_onnx", "load_onnx", "looks_like_onnx"]

#: the options of ``onnx:PATH?...``
ONNX_OPTIONS = ("output", "batch", "threads")
#: the values of ``?batch=``
BATCH_MODES = ("auto", "rows")
#: rows of the probe batch that checks a graph made batch-dynamic against its batch-1 calls
PROBE_ROWS = 8
#: how close the batched graph's actions must be to the per-row calls, relative to the largest action
#: (at least 1): float rounding of kernels that block a batch otherwise than a single row
PROBE_TOL = 1e-5

_DTYPES = {"tensor(float)": np.float32, "tensor(double)": np.float64}


def _runtime():
    """onnxruntime and onnx, or a one-line ValueError naming the extra."""
    try:
        import onnx  # noqa: PLC0415 (optional extra: onnx policies only)
        import onnxruntime  # noqa: PLC0415 (optional extra: onnx policies only)
    except ImportError as e:
        raise ValueError(
            f'onnx: policies need onnxruntime and onnx ({e.name} is not installed): pip install -e ".[onnx]"'
        ) from None
    return onnxruntime, onnx


def _one_line(e: Exception) -> str:
    return f"{type(e).__name__}: {' '.join(str(e).split())[:300]}"


def looks_like_onnx(path: str) -> bool:
    """``path`` ends with ``.onnx`` or starts as an ONNX ``ModelProto`` does (its ``ir_version`` field,
    then the producer, domain, graph or opset fields)."""
    if path.lower().endswith(".onnx"):
        return True
    try:
        with open(path, "rb") as f:
            head = f.read(3)
    except OSError:
        return False
    return len(head) == 3 and head[0] == 0x08 and 3 <= head[1] <= 30 and head[2] in (0x12, 0x1A, 0x22, 0x2A, 0x3A, 0x42)


def _external_files(onnx, model, folder: str) -> list[str]:
    """The external data files the model's tensors name, in order of first use, as paths beside it."""
    files: list[str] = []
    for tensor in _tensors(model.graph):
        if onnx.external_data_helper.uses_external_data(tensor):
            location = {e.key: e.value for e in tensor.external_data}.get("location")
            if location and os.path.join(folder, location) not in files:
                files.append(os.path.join(folder, location))
    return files


def _tensors(graph):
    """Every tensor a graph holds: initializers and constant attributes, subgraphs included."""
    yield from graph.initializer
    for sparse in graph.sparse_initializer:
        yield from (sparse.values, sparse.indices)
    for node in graph.node:
        for attr in node.attribute:
            if attr.HasField("t"):
                yield attr.t
            yield from attr.tensors
            if attr.HasField("g"):
                yield from _tensors(attr.g)
            for sub in attr.graphs:
                yield from _tensors(sub)


def _dim(d) -> int | None:
    return d if isinstance(d, int) else None


class OnnxAdapter(PolicyAdapter):
    """An ONNX model ``observation (B, obs) -> action (B, act)`` run by onnxruntime (see the module
    docstring); deterministic.

    Args:
        path: the ``.onnx`` file (external data files beside it).
        output: the output to act with, by name (needed when the model has several).
        batch: ``"auto"`` (one call per step; a fixed batch of 1 made dynamic when verified) or
            ``"rows"`` (one batch-1 call per world: ``batch_invariant``).
        threads: onnxruntime's intra-op threads.
    """

    kind = "onnx"
    noise = "none"

    def __init__(self, path: str, *, output: str | None = None, batch: str = "auto", threads: int = 1):
        _, onnx = _runtime()
        if batch not in BATCH_MODES:
            raise ValueError(f"policy onnx:{path}: batch must be one of {list(BATCH_MODES)}, got {batch!r}")
        if not isinstance(threads, int) or threads < 1:
            raise ValueError(f"policy onnx:{path}: threads must be an integer >= 1, got {threads!r}")
        if not os.path.isfile(path):
            raise ValueError(f"ONNX policy not found: {path}")
        try:
            graph_only = onnx.load(path, load_external_data=False)
        except Exception as e:
            raise ValueError(f"{path} is not an ONNX model: {_one_line(e)}") from None
        if not graph_only.ir_version or not graph_only.HasField("graph"):
            raise ValueError(f"{path} is not an ONNX model: it holds no ir_version or no graph")
        files = _external_files(onnx, graph_only, os.path.dirname(os.path.abspath(path)))
        missing = [f for f in files if not os.path.isfile(f)]
        if missing:
            raise ValueError(
                f"{path}: its weights are in the external data file {os.path.basename(missing[0])}, "
                f"which is not beside it ({missing[0]})"
            )
        self.path, self.sha256 = path, file_digest(path, *files)
        self.external_data = [os.path.basename(f) for f in files]
        self.threads = threads
        self.session = self._session(path)
        inputs, outputs = self.session.get_inputs(), self.session.get_outputs()
        if len(inputs) != 1:
            described = ", ".join(f"{i.name} {list(i.shape)}" for i in inputs)
            raise ValueError(
                f"{path}: the model has {len(inputs)} inputs ({described}); an ONNX policy takes one, the "
                "observation (a recurrent model's state inputs and outputs are not supported)"
            )
        names = [o.name for o in outputs]
        if output is None and len(outputs) > 1:
            raise ValueError(f"{path}: the model has {len(outputs)} outputs {names}: name one with ?output=NAME")
        if output is not None and output not in names:
            raise ValueError(f"policy onnx:{path}: output must be one of the model's outputs {names}, got {output!r}")
        self.input = inputs[0]
        self.output = outputs[names.index(output)] if output is not None else outputs[0]
        if self.input.type not in _DTYPES:
            raise ValueError(
                f"{path}: the input {self.input.name} is {self.input.type}; an observation is tensor(float) "
                "or tensor(double)"
            )
        self.in_dtype = _DTYPES[self.input.type]
        in_shape, out_shape = list(self.input.shape), list(self.output.shape)
        if len(in_shape) != 2:
            raise ValueError(f"{path}: the input {self.input.name} has shape {in_shape}; expected (batch, obs)")
        self.obs_dim = _dim(in_shape[1])
        self.act_dim = _dim(out_shape[-1]) if len(out_shape) == 2 else None
        self.fixed_batch = _dim(in_shape[0])
        self.batch = batch
        self.fallback: str | None = None  # why a fixed batch runs row by row in "auto"
        self._graph_session = None
        if batch == "rows":
            self.mode = "rows"
        elif self.fixed_batch is None:
            self.mode = "batch"
        elif self.fixed_batch != 1:
            raise ValueError(
                f"{path}: the input {self.input.name} has a fixed batch of {self.fixed_batch}; an ONNX policy's "
                "batch is 1 or dynamic"
            )
        else:
            self.mode = self._make_batch_dynamic(onnx)
        self.batch_invariant = self.mode == "rows"

    def _session(self, model):
        ort = _runtime()[0]
        options = ort.SessionOptions()
        options.intra_op_num_threads = self.threads
        options.inter_op_num_threads = 1
        options.log_severity_level = 3  # errors only: no initializer notes on the console
        try:
            return ort.InferenceSession(model, options, providers=["CPUExecutionProvider"])
        except Exception as e:
            where = self.path if isinstance(model, str) else f"{self.path} (its graph made batch-dynamic)"
            raise ValueError(f"{where}: onnxruntime cannot load it: {_one_line(e)}") from None

    def _make_batch_dynamic(self, onnx) -> str:
        """``"graph"`` when a copy of the model with a dynamic batch dimension gives each row's batch-1
        actions on a probe batch, else ``"rows"`` (the reason in :attr:`fallback`)."""
        if self.obs_dim is None:
            self.fallback = "the observation size is not fixed in the model, so no probe batch"
            return "rows"
        try:
            model = onnx.load(self.path)  # with its external data, into memory
            for value in (*model.graph.input, *model.graph.output):
                shape = value.type.tensor_type.shape
                if len(shape.dim) > 0:
                    shape.dim[0].Clear()
                    shape.dim[0].dim_param = "batch"
            del model.graph.value_info[:]  # the exporter's inferred intermediate shapes hold the batch of 1
            session = self._session(model.SerializeToString())
        except ValueError as e:
            self.fallback = str(e)
            return "rows"
        probe = np.random.default_rng(0).standard_normal((PROBE_ROWS, self.obs_dim)).astype(self.in_dtype)
        expected = self._rows(probe)
        try:
            got = np.asarray(session.run([self.output.name], {self.input.name: probe})[0])
        except Exception as e:
            self.fallback = f"the batch-dynamic graph fails on {PROBE_ROWS} rows: {_one_line(e)}"
            return "rows"
        if got.shape != expected.shape:
            self.fallback = (
                f"the batch-dynamic graph gives shape {list(got.shape)} for {PROBE_ROWS} rows, "
                f"its batch-1 calls {list(expected.shape)} (the graph hard-codes its batch)"
            )
            return "rows"
        expected64 = expected.astype(np.float64)
        diff = float(np.max(np.abs(got.astype(np.float64) - expected64)))
        allowed = PROBE_TOL * max(1.0, float(np.max(np.abs(expected64))))
        if not diff <= allowed:
            self.fallback = (
                f"the batch-dynamic graph's actions differ from the batch-1 calls by {diff:.3g} "
                f"(> {allowed:.3g}): the graph mixes its rows"
            )
            return "rows"
        self._graph_session = session
        return "graph"

    def _rows(self, x: np.ndarray) -> np.ndarray:
        run, out, name = self.session.run, [self.output.name], self.input.name
        return np.concatenate([run(out, {name: x[i : i + 1]})[0] for i in range(len(x))])

    def actions(self, observation, base_noise):
        x = np.ascontiguousarray(observation.detach().cpu().numpy(), dtype=self.in_dtype)
        if self.mode == "rows":
            out = self._rows(x)
        else:
            session = self._graph_session if self.mode == "graph" else self.session
            out = session.run([self.output.name], {self.input.name: x})[0]
        return torch.as_tensor(np.asarray(out, dtype=np.float32))

    def describe(self) -> dict:
        return {
            **super().describe(),
            "input": {"name": self.input.name, "shape": list(self.input.shape), "type": self.input.type},
            "output": {"name": self.output.name, "shape": list(self.output.shape), "type": self.output.type},
            "external_data": self.external_data,
            "batch": self.batch,
            "mode": self.mode,  # batch: one call; graph: one call, batch made dynamic; rows: one per world
            "fallback": self.fallback,
            "threads": self.threads,
        }


def load_onnx(path: str, *, output: str | None = None, batch: str = "auto", threads: int = 1) -> OnnxAdapter:
    """An ONNX model file as a deterministic policy (:class:`OnnxAdapter`)."""
    return OnnxAdapter(path, output=output, batch=batch, threads=threads)


def export_onnx(actor, path: str, *, fixed_batch: bool = False) -> str:
    """Write the deterministic action of a project policy (``load_policy(..., deterministic=True)``) as an
    ONNX file (input ``obs``, output ``actions``), with a dynamic batch or, ``fixed_batch``, a batch of 1
    as deploy exports often have. Uses torch's TorchScript-based exporter (no onnxscript needed)."""
    _runtime()
    module = _MeanAction(actor).eval()
    example = torch.zeros(1, actor.policy_spec.obs_dim)
    dynamic = None if fixed_batch else {"obs": {0: "batch"}, "actions": {0: "batch"}}
    with torch.no_grad(), warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the legacy exporter's deprecation notice
        buffer = _export_bytes(module, example, dynamic)
    return atomic_write(path, buffer)


def _export_bytes(module, example, dynamic) -> bytes:
    out = io.BytesIO()
    torch.onnx.export(
        module, (example,), out, input_names=["obs"], output_names=["actions"], dynamic_axes=dynamic, dynamo=False
    )
    return out.getvalue()
