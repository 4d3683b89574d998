"""Run an exported ONNX policy as a torch module, on the env's device.

(``legged_lab.io.policy_export.load_onnx_policy`` runs one in onnxruntime on the host, for
deployment checks such as ``legged_lab.sim2sim``; this is for rollouts that stay on the GPU.)

``load_torch_policy(path, device)`` returns ``(policy, metadata)``: ``policy(obs)`` maps
``(num_envs, obs_dim)`` float32 to ``(num_envs, num_joints)`` actions without leaving the device, and
``metadata`` is the file's ``metadata_props`` with their JSON values decoded
(``docs/formats/policy.md``).

Why not onnxruntime or onnx2torch: onnxruntime runs the graph on the host here, so a rollout on a
GPU would copy the observations out and the actions back every step and synchronize each time,
which is what a benchmark of the GPU step must not add; onnx2torch pulls in torchvision, which
needs its own build matched to torch. The policies ``legged_lab.io.policy_export`` writes are
small feed-forward graphs, so the operators they use are interpreted here, in graph order; any
other operator is refused by name.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import numpy as np
import torch


def _gemm(x, b, c=None, *, alpha=1.0, beta=1.0, transA=0, transB=0):
    a = x.T if transA else x
    y = alpha * (a @ (b.T if transB else b))
    return y if c is None else y + beta * c


_OPS: dict[str, Callable] = {
    "Add": lambda a, b: a + b,
    "Sub": lambda a, b: a - b,
    "Mul": lambda a, b: a * b,
    "Div": lambda a, b: a / b,
    "MatMul": lambda a, b: a @ b,
    "Gemm": _gemm,
    "Elu": lambda x, alpha=1.0: torch.nn.functional.elu(x, alpha),
    "Relu": torch.relu,
    "Tanh": torch.tanh,
    "Sigmoid": torch.sigmoid,
    "Identity": lambda x: x,
    "Clip": lambda x, lo=None, hi=None: torch.clamp(x, lo, hi),
}


class TorchPolicy(torch.nn.Module):
    """The graph of an exported policy, its initializers as buffers on ``device``."""

    def __init__(self, model, device: torch.device | str, source: str):
        super().__init__()
        from onnx import helper, numpy_helper

        self._nodes = []
        for node in model.graph.node:
            if node.op_type not in _OPS:
                raise ValueError(f"{source}: operator {node.op_type!r} (node {node.name!r}) is not supported; "
                                 f"expected one of {sorted(_OPS)}, the operators of an exported MLP policy")
            attrs = {a.name: helper.get_attribute_value(a) for a in node.attribute}
            self._nodes.append((node.op_type, list(node.input), list(node.output), attrs))
        self._values = {t.name: torch.as_tensor(np.array(numpy_helper.to_array(t), dtype=np.float32), device=device)
                        for t in model.graph.initializer}
        self._input = model.graph.input[0].name
        self._output = model.graph.output[0].name

    @torch.no_grad()
    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        values = dict(self._values)
        values[self._input] = obs
        for op, inputs, outputs, attrs in self._nodes:
            values[outputs[0]] = _OPS[op](*(values[i] for i in inputs if i), **attrs)
        return values[self._output]


def load_torch_policy(path: str | Path, device: torch.device | str = "cpu") -> tuple[TorchPolicy, dict]:
    """The policy of ``path`` as a torch module on ``device``, and its decoded metadata."""
    import onnx

    path = Path(path)
    if not path.is_file():
        raise ValueError(f"{path}: no such policy file (expected an ONNX file written by legged_lab.train)")
    try:
        model = onnx.load(str(path))
    except Exception as e:  # noqa: BLE001 - onnx raises several protobuf errors for a bad file
        raise ValueError(f"{path}: not a readable ONNX file ({type(e).__name__}: {e})") from None
    metadata = {}
    for prop in model.metadata_props:
        try:
            metadata[prop.key] = json.loads(prop.value)
        except json.JSONDecodeError:
            metadata[prop.key] = prop.value  # strings are stored as they are
    return TorchPolicy(model, device, str(path)), metadata
