"""legged_lab.io.torch_policy runs an exported policy in torch exactly as onnxruntime does."""

from pathlib import Path

import numpy as np
import onnx
import onnxruntime as ort
import pytest
import torch
from onnx import TensorProto, helper

from legged_lab.io.torch_policy import load_torch_policy


def _mlp_file(tmp_path: Path, seed: int = 0) -> Path:
    """A small exported-style graph: normalize, Gemm, Elu, MatMul+Add, Tanh."""
    rng = np.random.default_rng(seed)
    init = {"mean": rng.normal(size=(1, 6)), "std": rng.uniform(0.5, 2, size=(1, 6)),
            "w0": rng.normal(size=(16, 6)), "b0": rng.normal(size=16),
            "w1": rng.normal(size=(16, 3)), "b1": rng.normal(size=3)}
    nodes = [helper.make_node("Sub", ["obs", "mean"], ["c"]), helper.make_node("Div", ["c", "std"], ["n"]),
             helper.make_node("Gemm", ["n", "w0", "b0"], ["h"], transB=1), helper.make_node("Elu", ["h"], ["e"], alpha=0.7),
             helper.make_node("MatMul", ["e", "w1"], ["m"]), helper.make_node("Add", ["m", "b1"], ["p"]),
             helper.make_node("Tanh", ["p"], ["actions"])]
    graph = helper.make_graph(
        nodes, "policy", [helper.make_tensor_value_info("obs", TensorProto.FLOAT, ["batch", 6])],
        [helper.make_tensor_value_info("actions", TensorProto.FLOAT, ["batch", 3])],
        [onnx.numpy_helper.from_array(v.astype(np.float32), k) for k, v in init.items()])
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
    helper.set_model_props(model, {"robot": "go1", "kp": "[25.0, 25.0, 25.0]"})
    path = tmp_path / "policy.onnx"
    onnx.save(model, path)
    return path


def _onnxruntime(path: Path, obs: np.ndarray) -> np.ndarray:
    session = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    return session.run(None, {session.get_inputs()[0].name: obs})[0]


def test_matches_onnxruntime_and_decodes_metadata(tmp_path):
    path = _mlp_file(tmp_path)
    obs = np.random.default_rng(1).normal(size=(64, 6)).astype(np.float32)
    policy, metadata = load_torch_policy(path)
    np.testing.assert_allclose(policy(torch.from_numpy(obs)).numpy(), _onnxruntime(path, obs), rtol=1e-5, atol=1e-6)
    assert metadata == {"robot": "go1", "kp": [25.0, 25.0, 25.0]}


def test_a_policy_exported_by_training_matches_onnxruntime(tmp_path):
    from legged_lab.runner import Runner, load_run_cfg, make_env

    cfg = load_run_cfg(["task=velocity-go1", "device=cpu", "env.num_envs=2", "seed=0"])
    Runner(make_env(cfg), cfg.agent, str(tmp_path), "cpu", cfg.task).save(str(tmp_path / "model_0.pt"))
    path = tmp_path / "policy.onnx"
    policy, metadata = load_torch_policy(path)
    obs = np.random.default_rng(2).normal(size=(32, 48)).astype(np.float32)
    np.testing.assert_allclose(policy(torch.from_numpy(obs)).numpy(), _onnxruntime(path, obs), rtol=1e-4, atol=1e-5)
    assert metadata["task"] == "velocity-go1" and len(metadata["joint_names"]) == 12
    assert metadata["actuator"]["type"] == "dc_motor"


def test_an_unsupported_operator_and_a_bad_file_are_named(tmp_path):
    path = _mlp_file(tmp_path)
    model = onnx.load(path)
    model.graph.node[3].op_type = "LeakyRelu"
    onnx.save(model, path)
    with pytest.raises(ValueError, match="LeakyRelu.*not supported"):
        load_torch_policy(path)
    (tmp_path / "junk.onnx").write_bytes(b"\x00\xff" * 50)
    with pytest.raises(ValueError, match="junk.onnx: not a readable ONNX file"):
        load_torch_policy(tmp_path / "junk.onnx")
    with pytest.raises(ValueError, match="no such policy file"):
        load_torch_policy(tmp_path / "missing.onnx")
