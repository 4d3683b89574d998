"""Tests of legged_lab.io.policy_export against docs/formats/policy.md."""

from __future__ import annotations

import json

import numpy as np
import onnx
import pytest
import torch

from legged_lab.io.policy_export import (
    REQUIRED_KEYS,
    actuator_metadata,
    export_policy_onnx,
    load_onnx_policy,
    read_policy_metadata,
)

JOINTS = ["FL_hip", "FL_thigh", "FL_calf", "FR_hip", "FR_thigh", "FR_calf"]
N = len(JOINTS)
OBS_TERMS = [
    {"name": "base_ang_vel", "dim": 3, "scale": 0.25},
    {"name": "projected_gravity", "dim": 3, "scale": 1.0},
    {"name": "velocity_command", "dim": 3, "scale": [2.0, 2.0, 0.25]},
    {"name": "joint_pos_rel", "dim": N, "scale": 1.0},
    {"name": "joint_vel", "dim": N, "scale": 0.05, "clip": 100.0},
    {"name": "last_action", "dim": N, "scale": 1.0},
    {"name": "gait_phase", "dim": 2, "scale": 1.0, "params": {"period_s": 0.6}},
]
OBS_DIM = sum(t["dim"] for t in OBS_TERMS)


class Normalizer(torch.nn.Module):
    """Running-statistics observation normalizer, as rsl-rl keeps it inside the actor."""

    def __init__(self, dim: int):
        super().__init__()
        self.register_buffer("mean", torch.randn(dim))
        self.register_buffer("std", torch.rand(dim) + 0.5)

    def forward(self, x):
        return torch.clamp((x - self.mean) / (self.std + 1e-2), -5.0, 5.0)


class Actor(torch.nn.Module):
    def __init__(self, obs_dim: int, n: int):
        super().__init__()
        self.normalizer = Normalizer(obs_dim)
        self.mlp = torch.nn.Sequential(
            torch.nn.Linear(obs_dim, 64),
            torch.nn.ELU(),
            torch.nn.Linear(64, 32),
            torch.nn.ELU(),
            torch.nn.Linear(32, n),
        )

    def forward(self, obs):
        return self.mlp(self.normalizer(obs))


def metadata(**overrides) -> dict:
    md = {
        "robot": "go1",
        "task": "go1_flat",
        "joint_names": JOINTS,
        "default_joint_pos": np.array([0.1, 0.8, -1.5, -0.1, 0.8, -1.5]),  # numpy is fine
        "kp": [20.0] * N,
        "kd": torch.full((N,), 0.5),  # so is torch
        "torque_limit": [23.7, 23.7, 35.5, 23.7, 23.7, 35.5],
        "action_scale": 0.25,
        "action": {"type": "joint_pos_residual"},
        "control_dt": 0.02,
        "physics_dt": "0.005",
        "observation": OBS_TERMS,
        "commands": [{"name": "velocity_command", "dim": 3, "range": [[-1, 1], [-1, 1], [-1, 1]]}],
        "git_commit": "a1b2c3d",
        "iteration": 1500,
    }
    md.update(overrides)
    return md


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    torch.manual_seed(0)
    actor = Actor(OBS_DIM, N)
    path = tmp_path_factory.mktemp("policy") / "policy.onnx"
    export_policy_onnx(actor, OBS_DIM, path, metadata())
    return actor, path


def test_onnxruntime_matches_torch(exported):
    actor, path = exported
    policy = load_onnx_policy(path)
    rng = np.random.default_rng(1)
    for batch in (1, 7, 256):  # dynamic batch axis
        obs = (rng.standard_normal((batch, OBS_DIM)) * 3).astype(np.float32)
        with torch.no_grad():
            want = actor(torch.from_numpy(obs)).numpy()
        got = policy(obs)
        assert got.shape == (batch, N) and got.dtype == np.float32
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-5)
    single = policy(obs[0])
    assert single.shape == (N,)
    with pytest.raises(ValueError, match="obs has shape"):
        policy(np.zeros((2, OBS_DIM + 1)))


def test_graph_contract(exported):
    _, path = exported
    model = onnx.load(str(path))
    assert [i.name for i in model.graph.input] == ["obs"]
    assert [o.name for o in model.graph.output] == ["actions"]
    (inp,), (out,) = model.graph.input, model.graph.output
    assert inp.type.tensor_type.elem_type == onnx.TensorProto.FLOAT
    assert out.type.tensor_type.elem_type == onnx.TensorProto.FLOAT
    assert inp.type.tensor_type.shape.dim[0].dim_param  # symbolic batch
    assert inp.type.tensor_type.shape.dim[1].dim_value == OBS_DIM
    assert out.type.tensor_type.shape.dim[1].dim_value == N
    assert max(o.version for o in model.opset_import if o.domain in ("", "ai.onnx")) >= 17
    props = {p.key: p.value for p in model.metadata_props}
    assert all(isinstance(v, str) for v in props.values())
    assert props["legged_lab.format_version"] == "1"
    assert props["robot"] == "go1" and props["physics_dt"] == "0.005"
    assert json.loads(props["joint_names"]) == JOINTS
    assert json.loads(props["kd"]) == [0.5] * N
    assert props["control_dt"] == "0.02"


def test_metadata_round_trip(exported):
    _, path = exported
    md = read_policy_metadata(path)
    assert set(REQUIRED_KEYS) <= set(md)
    assert md["legged_lab.format_version"] == "1"
    assert md["robot"] == "go1" and md["task"] == "go1_flat"
    assert md["joint_names"] == JOINTS
    assert md["default_joint_pos"] == [0.1, 0.8, -1.5, -0.1, 0.8, -1.5]
    assert md["kp"] == [20.0] * N and md["kd"] == [0.5] * N
    assert md["action_scale"] == 0.25
    assert md["action"] == {"type": "joint_pos_residual"}
    assert md["control_dt"] == 0.02 and md["physics_dt"] == 0.005
    assert isinstance(md["control_dt"], float)
    assert md["observation"] == OBS_TERMS
    assert md["commands"][0]["range"] == [[-1, 1], [-1, 1], [-1, 1]]
    assert md["git_commit"] == "a1b2c3d" and md["iteration"] == 1500


@pytest.mark.parametrize("key", REQUIRED_KEYS)
def test_missing_required_key(tmp_path, key):
    md = metadata()
    del md[key]
    with pytest.raises(ValueError, match=f"'{key}'"):
        export_policy_onnx(Actor(OBS_DIM, N), OBS_DIM, tmp_path / "p.onnx", md)
    assert not list(tmp_path.iterdir())  # nothing written


@pytest.mark.parametrize(
    "overrides, words",
    [
        ({"kp": [20.0] * (N - 1)}, "'kp' has 5 entries"),
        ({"torque_limit": [1.0] * (N + 1)}, "'torque_limit' has 7 entries"),
        ({"default_joint_pos": [0.0] * (N - 1) + [float("nan")]}, "'default_joint_pos'"),
        ({"action_scale": [0.25] * 2}, "'action_scale' has 2 entries"),
        ({"joint_names": JOINTS[:-1]}, "'joint_names' lists 5 joints"),
        ({"control_dt": "fast"}, "'control_dt'"),
        ({"physics_dt": -0.005}, "'physics_dt'"),
        ({"action": "residual"}, "'action'"),
        ({"observation": OBS_TERMS[:-1]}, "add up to 27 but obs_dim is 29"),
        (
            {"observation": OBS_TERMS[:-1] + [{"name": "base_height", "dim": 2, "scale": 1.0}]},
            "'base_height'",
        ),
        ({"observation": OBS_TERMS[:-1] + [{"name": "x", "dim": 2}]}, "missing 'scale'"),
        ({"commands": {"vx": {1, 2}}}, "'commands'"),
    ],
)
def test_inconsistent_metadata(tmp_path, overrides, words):
    with pytest.raises(ValueError) as info:
        export_policy_onnx(Actor(OBS_DIM, N), OBS_DIM, tmp_path / "p.onnx", metadata(**overrides))
    assert words in str(info.value)


def test_overwrite_is_atomic_and_module_untouched(tmp_path):
    path = tmp_path / "policy.onnx"
    actor = Actor(OBS_DIM, N).train()
    export_policy_onnx(actor, OBS_DIM, path, metadata(iteration=1))
    assert actor.training  # the caller's module keeps its mode
    export_policy_onnx(actor, OBS_DIM, path, metadata(iteration=2))
    assert read_policy_metadata(path)["iteration"] == 2
    before = path.read_bytes()
    with pytest.raises(ValueError):
        export_policy_onnx(actor, OBS_DIM, path, metadata(kp=[1.0]))
    assert path.read_bytes() == before  # a failed export leaves the last good file
    assert [p.name for p in tmp_path.iterdir()] == ["policy.onnx"]  # no temp files left


def test_rejects_low_opset_and_foreign_files(tmp_path):
    with pytest.raises(ValueError, match="opset"):
        export_policy_onnx(Actor(OBS_DIM, N), OBS_DIM, tmp_path / "p.onnx", metadata(), opset=13)
    # An ONNX file without our metadata is not a legged_lab policy.
    foreign = tmp_path / "foreign.onnx"
    torch.onnx.export(
        torch.nn.Linear(3, 2), (torch.zeros(1, 3),), str(foreign), dynamo=False, opset_version=17
    )
    with pytest.raises(ValueError, match="format_version"):
        read_policy_metadata(foreign)


def test_does_not_overwrite_a_foreign_file(tmp_path):
    path = tmp_path / "policy.onnx"
    path.write_text("my notes, not a policy")
    with pytest.raises(FileExistsError, match="not overwriting"):
        export_policy_onnx(Actor(OBS_DIM, N), OBS_DIM, path, metadata())
    assert path.read_text() == "my notes, not a policy"


def _actuator_entry(**overrides) -> dict:
    params = {"torque_limit": np.full((2, N), 23.7), "stall_torque": np.full((2, N), 23.7),
              "no_load_speed": np.full((2, N), 45.0)}
    entry = actuator_metadata(params, "dc_motor")["actuator"]
    entry.update(overrides)
    return entry


def test_actuator_entry_round_trips_and_ideal_pd_has_no_speed_line(tmp_path):
    path = tmp_path / "p.onnx"
    export_policy_onnx(Actor(OBS_DIM, N), OBS_DIM, path, metadata(actuator=_actuator_entry()))
    assert read_policy_metadata(path)["actuator"] == {
        "type": "dc_motor", "torque_limit_Nm": [23.7] * N, "stall_torque_Nm": [23.7] * N,
        "no_load_speed_rad_per_s": [45.0] * N}
    ideal = actuator_metadata({"torque_limit": [5.0] * N, "stall_torque": [5.0] * N,
                               "no_load_speed": [float("inf")] * N}, "ideal_pd")["actuator"]
    assert ideal["type"] == "ideal_pd" and ideal["no_load_speed_rad_per_s"] == [None] * N


@pytest.mark.parametrize(
    "entry, words",
    [
        (_actuator_entry(type="servo"), "'type' one of"),
        (_actuator_entry(stall_torque_Nm=[23.7] * (N - 1)), "'actuator.stall_torque_Nm' has 5 entries"),
        (_actuator_entry(no_load_speed_rad_per_s=[0.0] * N), "'no_load_speed_rad_per_s' has an entry <= 0"),
        (_actuator_entry(torque_limit_Nm="23.7"), "'actuator.torque_limit_Nm' must be a list"),
    ],
)
def test_inconsistent_actuator_entry(tmp_path, entry, words):
    with pytest.raises(ValueError) as info:
        export_policy_onnx(Actor(OBS_DIM, N), OBS_DIM, tmp_path / "p.onnx", metadata(actuator=entry))
    assert words in str(info.value)
