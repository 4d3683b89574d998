"""The mimoc tasks on CPU: reward widths, reference-state init, the reference clock, terminations,
foot kinematics, observations, and both robots building and stepping."""

import json
from pathlib import Path

import mujoco
import mujoco_warp as mjw
import numpy as np
import pytest
import torch

from legged_lab import registry
from legged_lab.envs.env import LeggedEnv
from tasks.mimoc import mdp
from tasks.mimoc.reference import DATA_DIR, LOADED_FIELDS, ReferenceMotion, reward_width
from tools.reference import load_dataset

REPO_ROOT = Path(__file__).resolve().parents[2]

N = 6


def make_env(task: str, n: int = N, **changes) -> LeggedEnv:
    cfg = registry.get(task).env_cfg()
    cfg.num_envs = n
    for k, v in changes.items():
        setattr(cfg, k, v)
    return LeggedEnv(cfg, device="cpu", seed=3)


@pytest.fixture(scope="module")
def env():
    return make_env("mimoc-go1")


@pytest.fixture(scope="module")
def arrays():
    a, meta = load_dataset(DATA_DIR / "go1_trot", LOADED_FIELDS)
    return a, meta


def test_reward_widths_match_the_formula(arrays):
    """width="term": sigma = (2 / (max(ref) - min(ref)))^2 over all of a quantity's reference values,
    from the dataset's own arrays (computed here again)."""
    a, _ = arrays
    cfg = registry.get("mimoc-go1").env_cfg()
    cfg.num_envs = 2
    cfg.commands.width = "term"
    c = LeggedEnv(cfg, device="cpu", seed=0).command
    for name in ("joint_pos", "joint_vel", "joint_torque", "base_lin_vel_b", "base_rpy", "base_ang_vel_b", "foot_vel"):
        v = np.asarray(a[name], dtype=np.float64)
        assert c.sigma[name] == pytest.approx((2.0 / (v.max() - v.min())) ** 2, rel=1e-9), name
    # Positions: displacement from the episode-start base xy within one (longest, 5 s) episode.
    base = np.asarray(a["base_pos"], dtype=np.float64)
    ep = np.asarray(a["episode"])
    assert ep.max() == 0  # the go1 trot dataset has no fall, so its one segment is the whole run
    last = len(base) - 1
    lo, hi = np.inf, -np.inf
    for t in range(0, len(base), 7):
        w = base[t : min(t + 500, last) + 1] - np.r_[base[t, :2], 0.0]
        lo, hi = min(lo, w.min()), max(hi, w.max())
    got = 2.0 / np.sqrt(c.sigma["base_pos"])
    # Starts sampled every 7 frames here, offsets every 5 frames there: the ranges agree to cm.
    assert got == pytest.approx(hi - lo, abs=0.05)
    assert c.sigma["base_pos"] > 0 and np.isfinite(c.sigma["base_pos"])
    with pytest.raises(ValueError, match="range is empty"):
        reward_width(1.0, 1.0)


def test_element_widths_match_the_formula_per_element(env, arrays):
    """width="element" (the tasks' default): one sigma per joint (and per foot), each from that
    element's own range; base quantities have one element, so one sigma."""
    a, _ = arrays
    assert env.cfg.commands.width == "element"
    q = np.asarray(a["joint_pos"], dtype=np.float64)
    expected = (2.0 / (q.max(0) - q.min(0))) ** 2
    np.testing.assert_allclose(env.command.sigma["joint_pos"].numpy(), expected, rtol=1e-5)
    fv = np.asarray(a["foot_vel"], dtype=np.float64).reshape(len(q), 4, 3)
    np.testing.assert_allclose(env.command.sigma["foot_vel"].numpy(), (2.0 / (fv.max((0, 2)) - fv.min((0, 2)))) ** 2, rtol=1e-5)
    # The per-joint widths are tighter than the one per-term width (joints span different ranges).
    assert np.all(expected >= (2.0 / (q.max() - q.min())) ** 2)
    env.step(torch.zeros(N, env.num_actions))
    ref = env.command.ref("joint_pos")
    torch.testing.assert_close(mdp.tracking_exp(env, "joint_pos"),
                               torch.exp(-env.command.sigma["joint_pos"] * (ref - env.joint_pos) ** 2).sum(-1))


def test_tracking_reward_is_the_sum_of_exponentials(env):
    c = env.command
    env.step(torch.zeros(N, env.num_actions))
    ref = c.ref("joint_pos")
    expected = torch.exp(-c.sigma["joint_pos"][None] * (ref - env.joint_pos) ** 2).sum(-1)
    torch.testing.assert_close(mdp.tracking_exp(env, "joint_pos"), expected)
    ref_v = c.ref("base_lin_vel_b")
    expected_v = torch.exp(-c.sigma["base_lin_vel_b"] * (ref_v - env.base_lin_vel_b).square().sum(-1))
    torch.testing.assert_close(mdp.tracking_exp(env, "base_lin_vel_b"), expected_v)
    # Each term stays within (0, number of elements]; perfect tracking gives the maximum.
    r = mdp.tracking_exp(env, "foot_pos")
    assert torch.all(r > 0) and torch.all(r <= 4.0)


def test_reset_starts_from_the_reference(env):
    c = env.command
    env.reset()
    qpos, qvel = c.start_state()
    torch.testing.assert_close(env.sim.qpos, qpos)
    torch.testing.assert_close(env.sim.qvel, qvel)
    ref_q = c.motion.view(c.frame, "qpos")
    b = env.base_qpos_adr
    # Same state as the frame except the base xy, which starts at the world origin.
    torch.testing.assert_close(env.sim.qpos[:, b + 2 :], ref_q[:, b + 2 :])
    assert torch.all(env.sim.qpos[:, b : b + 2].abs() < 1e-5)
    torch.testing.assert_close(env.joint_pos, c.ref("joint_pos", "frame"))
    torch.testing.assert_close(env.base_pos_w, c.ref("base_pos", "frame"))
    assert torch.all(c.k == 0)
    assert torch.isin(c.start, c.motion.valid_starts).all()
    # Different worlds start from different frames (6 draws of ~8900 rows).
    assert len(set(c.start.tolist())) > 1
    # The observed command and gait phase are the frame's.
    torch.testing.assert_close(env.command.command, c.motion.view(c.frame, "command"))


def test_clock_advances_and_resets(env):
    c = env.command
    env.reset()
    start = c.start.clone()
    for _ in range(3):
        env.step(torch.zeros(N, env.num_actions))
    alive = env.episode_length_buf > 0
    assert torch.all(c.k[alive] == 3) and torch.all(c.row[alive] == start[alive] + 3)
    # The reward target is the next row; the torque reference is the current one.
    torch.testing.assert_close(c.target, c.motion.frames[c.row + 1])
    # A reset world restarts its clock at 0 in the step that resets it.
    mask = torch.zeros(N, dtype=torch.bool)
    mask[0] = True
    env._reset_worlds(mask)
    c.step(env.dt)
    assert c.k[0] == 0 and torch.all(c.k[1:][alive[1:]] == 4)


def test_end_of_reference_and_episode_length_terminate(env):
    c = env.command
    env.reset()
    last = c.motion.segment_last[c.start]
    # Put world 0 two frames before its segment's end, world 1 one step before its drawn length.
    c.start[0] = last[0] - 2
    c.k[1] = c.length[1] - 2
    c.length[0] = 500
    c._gather()
    _, _, done, extras = env.step(torch.zeros(N, env.num_actions))
    assert not done[0]
    _, _, done, extras = env.step(torch.zeros(N, env.num_actions))
    assert done[0] and extras["time_outs"][0]
    # World 1 ran out its length in the first of the two steps (a time-out, not a failure).
    assert c.k[1] < 3
    lengths = c.length.float() * env.dt
    assert torch.all((lengths >= 1.0 - 1e-6) & (lengths <= 5.0 + 1e-6))


def test_foot_points_match_mujoco(env):
    """Foot sphere positions/velocities of the env agree with MuJoCo C's, as the dataset logs them."""
    env.reset()
    with env.sim._scope():
        mjw.forward(env.sim.model, env.sim.data)
    pos, vel = env.command.feet.pos_w(), env.command.feet.vel_w()
    m = env.mj_model
    d = mujoco.MjData(m)
    d.qpos[:] = env.sim.qpos[0].numpy()
    d.qvel[:] = env.sim.qvel[0].numpy()
    mujoco.mj_forward(m, d)
    jac = np.zeros((3, m.nv))
    for i, name in enumerate(env.robot.foot_bodies):
        b = m.body(name).id
        g = [g for g in range(m.ngeom) if m.geom_bodyid[g] == b and m.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE][0]
        np.testing.assert_allclose(pos[0, i].numpy(), d.geom_xpos[g], atol=1e-5)
        mujoco.mj_jac(m, d, jac, None, d.geom_xpos[g], b)
        np.testing.assert_allclose(vel[0, i].numpy(), jac @ d.qvel, atol=1e-4)
    # At a reset the tracked foot points are the reference's. The generator read them after
    # mj_step, whose kinematics precede the last integration, so they lag its qpos by one physics
    # step: within physics_dt x foot speed (the env's feet after a step lag the same way).
    err = (pos - env.command.ref("foot_pos", "frame")).norm(dim=-1)
    speed = env.command.ref("foot_vel", "frame").norm(dim=-1)
    assert torch.all(err <= env.physics_dt * speed * 1.2 + 1e-3), (err, speed)


def test_observation_has_no_reference(env):
    names = [t["name"] for t in env.observation_layout("policy")]
    assert names == ["joint_pos_rel", "joint_vel", "base_height", "base_lin_vel", "base_ang_vel", "velocity_command",
                     "gait_clock"]
    assert env.observations.group_dim("policy") == 12 + 12 + 1 + 3 + 3 + 3 + 2
    assert env.physics_dt == pytest.approx(0.002) and env.decimation == 5 and env.dt == pytest.approx(0.01)
    meta = json.loads((DATA_DIR / "go1_trot.json").read_text())
    period = [t for t in env.observation_layout("policy") if t["name"] == "gait_clock"][0]["params"]["period_s"]
    assert period == meta["gait"]["period"]


def test_ablation_drops_only_the_torque_term():
    full = registry.get("mimoc-go1").env_cfg().rewards
    ablation = registry.get("mimoc-go1-no_torque").env_cfg().rewards
    assert full["joint_torque"].weight > 0 and ablation["joint_torque"].weight == 0
    assert {k: v.weight for k, v in full.items() if k != "joint_torque"} == \
        {k: v.weight for k, v in ablation.items() if k != "joint_torque"}


def test_mini_cheetah_builds_and_steps():
    env = make_env("mimoc-mini_cheetah", n=4)
    assert env.robot.name == "mini_cheetah"
    total = torch.zeros(4)
    for _ in range(5):
        obs, reward, done, _ = env.step(torch.zeros(4, env.num_actions))
        assert torch.isfinite(obs["policy"]).all() and torch.isfinite(reward).all()
        total += reward
    assert torch.all(total > 0)


def test_bad_dataset_paths_are_clear_errors(tmp_path):
    with pytest.raises(ValueError, match="at least one reference dataset"):
        ReferenceMotion([], "cpu", 0.01)
    with pytest.raises(ValueError, match="not found"):
        ReferenceMotion([str(tmp_path / "missing")], "cpu", 0.01)
    with pytest.raises(ValueError, match="logged at 100.0 Hz"):
        ReferenceMotion(["go1_trot"], "cpu", 0.02)  # a relative name is looked up in DATA_DIR


def test_train_smoke(tmp_path):
    """python -m legged_lab.train task=mimoc-go1 ... trains 2 iterations and exports the policy."""
    import subprocess
    import sys

    cmd = [sys.executable, "-m", "legged_lab.train", "task=mimoc-go1", "env.num_envs=8", "agent.max_iterations=2",
           "device=cpu", f"log_root={tmp_path}", "eval_steps=0", "agent.num_steps_per_env=8"]
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=REPO_ROOT, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    run = next((tmp_path / "mimoc-go1").iterdir())
    summary = json.loads((run / "summary.json").read_text())
    assert summary["iterations"] == 2
    assert (run / "policy.onnx").is_file() and any(run.glob("model_*.pt"))


def test_step_updates_state_in_place(env):
    """The env step is replayed as a CUDA graph on GPU: the reference clock must not rebind tensors."""
    from legged_lab.envs.env import _tensor_attributes

    env.step(torch.zeros(N, env.num_actions))
    before = _tensor_attributes(env)
    for _ in range(2):
        env.step(torch.zeros(N, env.num_actions))
    after = _tensor_attributes(env)
    rebound = sorted(k for k, v in after.items() if k in before and before[k] is not v
                     and k.split(".")[-1] not in env._derived_names())
    assert rebound == []


def test_task_datasets_live_with_the_task_and_say_how_they_were_made():
    from tasks.mimoc.robots import go1, mini_cheetah

    provenance = json.loads((DATA_DIR / "provenance.json").read_text())["datasets"]
    for module in (go1, mini_cheetah):
        for path in module.DATASETS:
            assert Path(path).parent == DATA_DIR
            entry = provenance[Path(path).name]
            assert entry["command"].startswith("python -m tools.reference compact ") and entry["commit"]
            assert entry["source"]["command"] and entry["source"]["commit"]
            assert set(LOADED_FIELDS) <= set(entry["fields"])
