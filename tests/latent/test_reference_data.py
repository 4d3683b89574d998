"""tools.latent.convert_reference_log: a generator log -> 50 Hz motion data in pieces, float32."""

import numpy as np

from tools.latent import convert_reference_log
from tools.latent.reference_data import projected_gravity


def test_projected_gravity_of_a_level_and_a_rolled_base():
    level = projected_gravity(np.array([[1.0, 0.0, 0.0, 0.0]]))
    assert np.allclose(level, [[0.0, 0.0, -1.0]])
    half = np.sqrt(0.5)  # 90 degrees about x: gravity along the base's -y
    assert np.allclose(projected_gravity(np.array([[half, half, 0.0, 0.0]])), [[0.0, -1.0, 0.0]], atol=1e-12)


def test_convert_resamples_skips_and_cuts_episodes_into_pieces(tmp_path):
    n = 40
    log = {"joint_pos": np.arange(n * 12, dtype=np.float64).reshape(n, 12), "joint_vel": np.zeros((n, 12)),
           "base_lin_vel_b": np.zeros((n, 3)), "base_ang_vel_b": np.zeros((n, 3)),
           "base_quat": np.tile([1.0, 0.0, 0.0, 0.0], (n, 1)), "base_pos": np.zeros((n, 3)),
           "foot_contact": np.ones((n, 4), dtype=bool), "command": np.zeros((n, 3)),
           "episode": np.repeat([0, 1], n // 2)}
    np.savez(tmp_path / "raw.npz", **log)
    out = convert_reference_log(tmp_path / "raw.npz", "trot", step=2, chunk_steps=3, skip_steps=4)
    assert str(out["gait"]) == "trot" and len(out["episode"]) == 18
    assert np.array_equal(out["joint_pos"][:, 0], np.arange(4, n, 2) * 12)
    assert out["joint_pos"].dtype == np.float32 and out["foot_contact"].dtype == np.float32
    # episode 0 keeps 8 steps (pieces of 3: 0, 0, 0, 1, 1, 1, 2, 2), episode 1 starts at piece 0 again
    assert out["episode"].tolist() == [0, 0, 0, 1, 1, 1, 2, 2] + [1000, 1000, 1000, 1001, 1001, 1001, 1002, 1002, 1002, 1003]
