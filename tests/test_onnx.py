"""ONNX policies (``onnx:PATH``): small models built here, run through onnxruntime, against the torch
modules they were exported from, through the loader, the evaluator and the recipe."""

from __future__ import annotations

import json
import os
import warnings

import numpy as np
import pytest
import torch

from torchrl_abs.evaluation import Evaluator
from torchrl_abs.policies import load_policy, parse_policy_name

onnx = pytest.importorskip("onnx", reason="ONNX policies are an optional extra ([onnx])")
pytest.importorskip("onnxruntime", reason="ONNX policies are an optional extra ([onnx])")
from onnx import TensorProto, helper, numpy_helper  # noqa: E402

OBS = torch.randn(32, 17, generator=torch.Generator().manual_seed(0)) * 2


def _net(obs: int = 17, act: int = 6) -> torch.nn.Module:
    torch.manual_seed(0)
    net = torch.nn.Sequential(torch.nn.Linear(obs, 32), torch.nn.Tanh(), torch.nn.Linear(32, act), torch.nn.Tanh())
    return net.eval()


def _export(net: torch.nn.Module, path, *, fixed_batch: bool, obs: int = 17) -> str:
    """``net`` as an ONNX file (input ``obs``, output ``actions``), batch 1 or dynamic."""
    dynamic = None if fixed_batch else {"obs": {0: "batch"}, "actions": {0: "batch"}}
    with torch.no_grad(), warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the TorchScript-based exporter's deprecation notice
        torch.onnx.export(
            net,
            (torch.zeros(1, obs),),
            str(path),
            input_names=["obs"],
            output_names=["actions"],
            dynamic_axes=dynamic,
            dynamo=False,
        )
    return str(path)


@pytest.fixture(scope="module")
def models(tmp_path_factory):
    folder = tmp_path_factory.mktemp("onnx")
    net = _net()
    return {
        "net": net,
        "dynamic": _export(net, folder / "dynamic.onnx", fixed_batch=False),
        "batch1": _export(net, folder / "batch1.onnx", fixed_batch=True),
    }


def _helper_model(path, nodes, inputs, outputs, initializers=()) -> str:
    graph = helper.make_graph(nodes, "policy", inputs, outputs, initializer=list(initializers))
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
    model.ir_version = 8  # what onnxruntime >= 1.17 reads
    onnx.checker.check_model(model)
    onnx.save_model(model, str(path))
    return str(path)


def _weights(obs: int = 17, act: int = 6):
    rng = np.random.default_rng(1)
    return rng.standard_normal((obs, act)).astype(np.float32) * 0.3


def test_an_onnx_file_acts_as_the_torch_module_it_was_exported_from(models):
    net = models["net"]
    with torch.no_grad():
        expected = net(OBS)
    for name in (f"onnx:{models['dynamic']}", models["dynamic"], f"onnx:{models['batch1']}", models["batch1"]):
        adapter = load_policy(name, robot="walker2d")  # a .onnx file is recognised without the prefix
        assert adapter.kind == "onnx" and (adapter.obs_dim, adapter.act_dim) == (17, 6)
        torch.testing.assert_close(adapter.actions(OBS, torch.zeros(32, 6)), expected, rtol=0, atol=1e-6)
        assert len(adapter.sha256) == 64
    assert load_policy(models["dynamic"]).mode == "batch"
    fixed = load_policy(models["batch1"])
    assert fixed.mode == "graph" and fixed.fallback is None and not fixed.batch_invariant
    info = fixed.describe()
    assert info["input"] == {"name": "obs", "shape": [1, 17], "type": "tensor(float)"}
    assert info["output"]["name"] == "actions" and info["mode"] == "graph" and info["threads"] == 1
    json.dumps(info)  # results record it


def test_an_onnx_file_without_the_extension_is_recognised_by_its_content(models, tmp_path):
    plain = tmp_path / "policy.bin"
    plain.write_bytes(open(models["dynamic"], "rb").read())
    assert parse_policy_name(str(plain))[0] == "onnx"
    assert parse_policy_name(f"onnx:{plain}?output=actions&batch=rows") == (
        "onnx",
        str(plain),
        {"output": "actions", "batch": "rows"},
    )


def test_an_onnx_policy_is_deterministic_whatever_is_asked(models):
    stochastic = load_policy(f"onnx:{models['dynamic']}", robot="walker2d", deterministic=False)
    assert stochastic.noise == "none"
    noise = torch.randn(32, 6, generator=torch.Generator().manual_seed(2))
    assert torch.equal(stochastic.actions(OBS, noise), stochastic.actions(OBS, torch.zeros(32, 6)))


def test_a_batch_of_one_runs_all_worlds_in_one_call_or_one_call_each(models):
    graph = load_policy(models["batch1"])
    rows = load_policy(f"onnx:{models['batch1']}?batch=rows")
    dynamic_rows = load_policy(f"onnx:{models['dynamic']}?batch=rows")
    assert rows.mode == dynamic_rows.mode == "rows" and rows.batch_invariant
    zero = torch.zeros(32, 6)
    torch.testing.assert_close(graph.actions(OBS, zero), rows.actions(OBS, zero), rtol=0, atol=1e-6)
    alone = torch.cat([rows.actions(OBS[i : i + 1], zero[:1]) for i in range(32)])
    assert torch.equal(rows.actions(OBS, zero), alone)  # one call per world: each row is its own call
    assert torch.equal(dynamic_rows.actions(OBS, zero), rows.actions(OBS, zero))


def test_the_evaluator_runs_an_onnx_policy_as_its_torch_module(models):
    deltas = torch.zeros(2, 7, dtype=torch.float64)
    kw = {"num_worlds": 4, "max_episode_steps": 40}
    torch_run = Evaluator("walker2d", models["net"], **kw).evaluate(deltas, 3)
    dynamic = Evaluator("walker2d", load_policy(models["dynamic"], robot="walker2d"), **kw).evaluate(deltas, 3)
    batch1 = Evaluator("walker2d", load_policy(models["batch1"], robot="walker2d"), **kw).evaluate(deltas, 3)
    rows = Evaluator("walker2d", load_policy(f"onnx:{models['batch1']}?batch=rows"), **kw).evaluate(deltas, 3)
    assert torch.equal(batch1["return"], dynamic["return"]) and torch.equal(batch1["length"], dynamic["length"])
    torch.testing.assert_close(rows["return"], dynamic["return"], rtol=1e-6, atol=1e-5)
    torch.testing.assert_close(dynamic["return"], torch_run["return"], rtol=1e-5, atol=1e-4)
    assert dynamic["length"].max() <= 40


def test_external_data_beside_the_model_is_found_and_digested(models, tmp_path):
    model = onnx.load(models["dynamic"])
    path = tmp_path / "external.onnx"
    onnx.save_model(model, str(path), save_as_external_data=True, location="external.onnx.data", size_threshold=0)
    assert (tmp_path / "external.onnx.data").stat().st_size > 17 * 32 * 4  # the weights are outside
    assert os.path.getsize(path) < 2000
    adapter = load_policy(f"onnx:{path}", robot="walker2d")
    with torch.no_grad():
        torch.testing.assert_close(adapter.actions(OBS, torch.zeros(32, 6)), models["net"](OBS), rtol=0, atol=1e-6)
    assert adapter.describe()["external_data"] == ["external.onnx.data"]
    fixed = tmp_path / "fixed"
    fixed.mkdir()
    onnx.save_model(onnx.load(models["batch1"]), str(fixed / "m.onnx"), save_as_external_data=True, size_threshold=0)
    assert load_policy(str(fixed / "m.onnx")).mode == "graph"  # the in-memory copy reads the weights too
    os.remove(tmp_path / "external.onnx.data")
    with pytest.raises(ValueError, match=r"external data file external\.onnx\.data, which is not beside it"):
        load_policy(f"onnx:{path}")


def test_wrong_sizes_are_refused_naming_both(models, tmp_path):
    with pytest.raises(ValueError, match="takes observations of 17 entries and gives 6 actions; ant observes 105"):
        load_policy(models["dynamic"], robot="ant")
    hopper = _export(_net(11, 3), tmp_path / "hopper.onnx", fixed_batch=True, obs=11)
    with pytest.raises(ValueError, match="takes observations of 11 entries and gives 3 actions; walker2d observes 17"):
        load_policy(hopper, robot="walker2d")
    with pytest.raises(ValueError, match="takes observations of 11 entries"):
        Evaluator("walker2d", load_policy(hopper), num_worlds=2)


def test_missing_and_foreign_files_are_refused_in_one_line(tmp_path):
    for name, message in (
        (f"onnx:{tmp_path / 'none.onnx'}", "ONNX policy not found"),
        (str(tmp_path / "none.onnx"), "ONNX policy not found"),
    ):
        with pytest.raises(ValueError, match=message):
            load_policy(name, robot="walker2d")
    text = tmp_path / "notes.onnx"
    text.write_text("not a model\nat all\n")
    empty = tmp_path / "empty.onnx"
    empty.write_bytes(b"")
    for path in (text, empty):
        with pytest.raises(ValueError, match="is not an ONNX model") as e:
            load_policy(f"onnx:{path}", robot="walker2d")
        assert "\n" not in str(e.value) and len(str(e.value)) < 400


def test_output_and_options_are_validated_by_name(tmp_path):
    w = _weights()
    nodes = [helper.make_node("MatMul", ["obs", "W"], ["pre"]), helper.make_node("Tanh", ["pre"], ["actions"])]
    nodes.append(helper.make_node("MatMul", ["obs", "V"], ["value"]))
    path = _helper_model(
        tmp_path / "two.onnx",
        nodes,
        [helper.make_tensor_value_info("obs", TensorProto.FLOAT, ["batch", 17])],
        [
            helper.make_tensor_value_info("actions", TensorProto.FLOAT, ["batch", 6]),
            helper.make_tensor_value_info("value", TensorProto.FLOAT, ["batch", 1]),
        ],
        [numpy_helper.from_array(w, "W"), numpy_helper.from_array(w[:, :1], "V")],
    )
    with pytest.raises(ValueError, match=r"2 outputs \['actions', 'value'\]: name one with \?output=NAME"):
        load_policy(f"onnx:{path}", robot="walker2d")
    with pytest.raises(
        ValueError, match=r"output must be one of the model's outputs \['actions', 'value'\], got 'act'"
    ):
        load_policy(f"onnx:{path}?output=act", robot="walker2d")
    adapter = load_policy(f"onnx:{path}?output=actions", robot="walker2d")
    expected = np.tanh(OBS.numpy() @ w)
    np.testing.assert_allclose(adapter.actions(OBS, None).numpy(), expected, rtol=0, atol=1e-6)
    with pytest.raises(ValueError, match="gives 1 actions; walker2d observes 17 entries and has 6"):
        load_policy(f"onnx:{path}?output=value", robot="walker2d")
    with pytest.raises(ValueError, match=r"unknown option\(s\) \['outputs'\] \(the options of onnx: \['batch'"):
        load_policy(f"onnx:{path}?outputs=actions")
    with pytest.raises(ValueError, match=r"batch must be one of \['auto', 'rows'\], got 'one'"):
        load_policy(f"onnx:{path}?output=actions&batch=one")
    with pytest.raises(ValueError, match="threads must be an integer >= 1, got 'two'"):
        load_policy(f"onnx:{path}?output=actions&threads=two")


def test_a_model_with_state_inputs_is_refused_naming_them(tmp_path):
    nodes = [helper.make_node("Add", ["obs", "h_in"], ["actions"]), helper.make_node("Identity", ["obs"], ["h_out"])]
    path = _helper_model(
        tmp_path / "recurrent.onnx",
        nodes,
        [
            helper.make_tensor_value_info("obs", TensorProto.FLOAT, [1, 6]),
            helper.make_tensor_value_info("h_in", TensorProto.FLOAT, [1, 6]),
        ],
        [
            helper.make_tensor_value_info("actions", TensorProto.FLOAT, [1, 6]),
            helper.make_tensor_value_info("h_out", TensorProto.FLOAT, [1, 6]),
        ],
    )
    with pytest.raises(ValueError, match=r"2 inputs \(obs \[1, 6\], h_in \[1, 6\]\); an ONNX policy takes one"):
        load_policy(f"onnx:{path}")


def test_a_graph_that_hard_codes_its_batch_of_one_runs_row_by_row(tmp_path):
    """A Reshape to [1, 6] breaks a batch of 8 (refused shape), a mean over the batch mixes the rows
    (other values): each falls back to one call per world and says why; the actions stay right."""
    w = _weights()
    shape = numpy_helper.from_array(np.array([1, 6], dtype=np.int64), "shape")
    reshaped = [helper.make_node("MatMul", ["obs", "W"], ["pre"]), helper.make_node("Reshape", ["pre", "shape"], ["r"])]
    reshaped.append(helper.make_node("Tanh", ["r"], ["actions"]))
    mixed = [helper.make_node("ReduceMean", ["obs"], ["mean"], axes=[0], keepdims=1)]  # one row: itself
    mixed += [helper.make_node("Sub", ["obs", "mean"], ["y"]), helper.make_node("MatMul", ["y", "W"], ["pre"])]
    mixed.append(helper.make_node("Tanh", ["pre"], ["actions"]))
    inputs = [helper.make_tensor_value_info("obs", TensorProto.FLOAT, [1, 17])]
    outputs = [helper.make_tensor_value_info("actions", TensorProto.FLOAT, [1, 6])]
    cases = {
        "reshape": (reshaped, [numpy_helper.from_array(w, "W"), shape], "fails on 8 rows"),
        "mixed": (mixed, [numpy_helper.from_array(w, "W")], "differ from the batch-1 calls"),
    }
    for name, (nodes, inits, reason) in cases.items():
        path = _helper_model(tmp_path / f"{name}.onnx", nodes, inputs, outputs, inits)
        adapter = load_policy(f"onnx:{path}", robot="walker2d")
        assert adapter.mode == "rows" and reason in adapter.fallback and adapter.batch_invariant, adapter.fallback
        rows = np.zeros((32, 6)) if name == "mixed" else np.tanh(OBS.numpy() @ w)  # each row alone
        np.testing.assert_allclose(adapter.actions(OBS, None).numpy(), rows, rtol=0, atol=1e-6)


def test_a_missing_runtime_names_the_extra(monkeypatch, models):
    import sys

    monkeypatch.setitem(sys.modules, "onnxruntime", None)
    with pytest.raises(ValueError, match=r'onnxruntime is not installed\): pip install -e "\.\[onnx\]"'):
        load_policy(models["dynamic"])


def test_the_evaluate_recipe_runs_an_onnx_file(models, tmp_path):
    from torchrl_abs.cli import evaluate

    out = tmp_path / "eval.json"
    argv = ["--policy", f"onnx:{models['batch1']}", "--robot", "walker2d", "--episodes", "2"]
    assert evaluate.main([*argv, "--worlds", "2", "--max-episode-steps", "30", "--json", str(out)]) == 0
    result = json.loads(out.read_text())
    assert result["policy"].startswith("onnx:") and result["policy_info"]["kind"] == "onnx"
    assert result["policy_info"]["mode"] == "graph" and result["policy_info"]["noise"] == "none"
    assert result["episodes"] == 2
