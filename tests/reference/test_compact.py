"""Compact dataset copies: the codec and the column copies give back the source bit for bit, the
loader reads both kinds, and ``python -m tools.reference compact`` records its provenance."""

import json

import numpy as np
import pytest

from tools.reference import FIELDS, dataset_paths, load_dataset, save_compact_dataset, save_dataset
from tools.reference.__main__ import main
from tools.reference.compact import column_copy, pack_float32, unpack_float32

T = 300


def full_log(seed: int = 0) -> dict[str, np.ndarray]:
    """A synthetic full dataset: smooth float32 signals, and qpos/qvel holding exact copies (with
    the joints permuted, as mini_cheetah's model orders them)."""
    rng = np.random.default_rng(seed)
    t = np.arange(T) * 0.01
    log = {}
    for name, (shape, _) in FIELDS.items():
        n = int(np.prod(shape, dtype=np.int64))
        values = np.sin(t[:, None] * (1 + np.arange(n)) + rng.normal(size=n)) + 1e-3 * rng.normal(size=(T, n))
        log[name] = values.reshape(T, *shape).astype(np.float32)
    log["time"] = t.astype(np.float32)
    log["episode"] = (np.arange(T) >= 200).astype(np.int64)
    log["foot_contact"] = log["foot_contact"] > 0
    log["contact_plan"] = log["contact_plan"] > 0
    order = [3, 4, 5, 0, 1, 2, 9, 10, 11, 6, 7, 8]
    joints = np.empty_like(log["joint_pos"])
    joints[:, order] = log["joint_pos"]
    log["qpos"] = np.concatenate([log["base_pos"], log["base_quat"], joints], axis=1)
    log["qvel"][:, 3:6] = log["base_ang_vel_b"]
    log["qvel"][:, 6:] = log["joint_vel"]
    return log


def test_float_codec_is_bit_exact_for_any_values():
    rng = np.random.default_rng(1)
    a = rng.normal(size=(T, 4, 3)).astype(np.float32)
    a[0, 0, 0], a[1, 0, 0], a[2, 0, 0], a[3, 0, 0] = np.nan, np.inf, -0.0, np.finfo(np.float32).max
    a[4, 0, 0] = -np.finfo(np.float32).max  # the bit delta wraps around int32
    back = unpack_float32(pack_float32(a), a.shape)
    assert back.dtype == np.float32 and back.shape == a.shape and back.tobytes() == a.tobytes()


def test_column_copies_are_found_only_where_exact():
    log = full_log()
    assert column_copy(log["base_pos"], log["qpos"]) == [0, 1, 2]
    assert column_copy(log["joint_pos"], log["qpos"]) == [10, 11, 12, 7, 8, 9, 16, 17, 18, 13, 14, 15]
    assert column_copy(log["base_ang_vel_b"], log["qvel"]) == [3, 4, 5]
    nudged = log["joint_pos"].copy()
    nudged[5, 0] = np.nextafter(nudged[5, 0], np.float32(2))
    assert column_copy(nudged, log["qpos"]) is None


def test_compact_copy_loads_bit_identical_fields(tmp_path):
    log = full_log()
    save_dataset(tmp_path / "full", log, {"robot": "go1"}, float_dtype="float32")
    full, meta = load_dataset(tmp_path / "full")
    fields = ["episode", "joint_pos", "joint_vel", "base_pos", "base_quat", "base_ang_vel_b", "phase", "qpos", "qvel"]
    save_compact_dataset(tmp_path / "small", full, fields)
    npz = dataset_paths(tmp_path / "small")[0]
    # qpos/qvel are stored once; the five fields they hold come back as their columns.
    with np.load(npz) as f:
        assert "joint_pos" not in f.files and "base_quat" not in f.files and "qpos" in f.files
    dataset_paths(tmp_path / "small")[1].write_text(json.dumps(meta))
    back, _ = load_dataset(tmp_path / "small", fields)
    assert sorted(back) == sorted(fields)
    for k in fields:
        assert back[k].dtype == full[k].dtype and back[k].shape == full[k].shape, k
        assert back[k].tobytes() == full[k].tobytes(), k
    with pytest.raises(ValueError, match="lacks the fields"):
        load_dataset(tmp_path / "small")  # a compact copy is not a full dataset
    with pytest.raises(ValueError, match="not dataset fields"):
        save_compact_dataset(tmp_path / "bad", full, ["joint_pos", "nonsense"])


def test_a_corrupt_compact_copy_is_a_clear_error(tmp_path):
    log = full_log()
    save_compact_dataset(tmp_path / "small", log, ["phase"])
    npz, meta = dataset_paths(tmp_path / "small")
    meta.write_text(json.dumps({"robot": "go1"}))
    with np.load(npz) as f:
        members = {k: f[k] for k in f.files}
    members["phase"] = members["phase"][:-20]
    np.savez(npz, **members)
    with pytest.raises(ValueError, match="not a reference dataset's arrays"):
        load_dataset(tmp_path / "small", ["phase"])


def test_cli_writes_the_copy_and_its_provenance(tmp_path, capsys):
    save_dataset(tmp_path / "full", full_log(), {"robot": "go1"}, float_dtype="float32")
    out = tmp_path / "task_data" / "go1_trot"
    args = ["compact", f"src={tmp_path / 'full'}", f"out={out}", "fields=episode,joint_pos,qpos",
            "source_command=python -m tools.reference robot=go1", "source_commit=abc"]
    assert main(args) == 0
    assert dataset_paths(out)[1].read_bytes() == dataset_paths(tmp_path / "full")[1].read_bytes()
    prov = json.loads((out.parent / "provenance.json").read_text())["datasets"]["go1_trot"]
    assert prov["command"].startswith("python -m tools.reference compact src=")
    assert prov["fields"] == ["episode", "joint_pos", "qpos"]
    assert prov["source"]["command"] == "python -m tools.reference robot=go1" and prov["source"]["commit"] == "abc"
    assert "commit" in prov and prov["bytes"]["compact_npz"] < prov["bytes"]["full_npz"]
    assert main(args) == 2  # an existing copy is kept unless overwrite=1
    assert "already exist" in capsys.readouterr().err
    assert main(args + ["overwrite=1"]) == 0
    assert main(["compact", f"src={tmp_path / 'full'}", f"out={out}"]) == 2
    assert "fields= is required" in capsys.readouterr().err
