"""latent-style-go1: per-world style state, rolling window, planner/library sources, forcing, rewards."""

import numpy as np
import pytest
import torch

from legged_lab.runner import load_run_cfg, make_env
from tasks.latent_style import mdp
from tasks.latent_style.command import (
    DEFAULT_START_DATA,
    DEFAULT_STYLE_FILE,
    PLANNER,
    env_feature,
    parse_schedule,
)
from tools.latent import StyleModel, load_episodes


def make(style_file, *overrides, n=6):
    cfg = load_run_cfg(["task=latent-style-go1", f"env.num_envs={n}", "device=cpu", "seed=3",
                        f"env.commands.style_file={style_file}", *overrides])
    return make_env(cfg)


def in_library(model, gait, style):
    """(n,) bool: each world's one-hot code is one of gait[b]'s library codes (with weight > 0)."""
    ids = style.argmax(-1)  # (n, n_codes)
    lib, w = model.library[gait], model.library_weights[gait]  # (n, M, n_codes), (n, M)
    return ((lib == ids[:, None]).all(-1) & (w > 0)).any(-1)


def test_schedule_parsing():
    names = ["bound", "pace", "trot"]
    assert parse_schedule("trot", names) == [(0.0, 2)]
    assert parse_schedule("bound@4; trot@0,planner@8", names) == [(0.0, 2), (4.0, 0), (8.0, PLANNER)]
    with pytest.raises(ValueError, match="unknown style 'gallop'"):
        parse_schedule("gallop", names)
    with pytest.raises(ValueError, match="from time 0"):
        parse_schedule("trot@1", names)
    with pytest.raises(ValueError, match="bad time"):
        parse_schedule("trot@soon", names)


def test_training_mix_window_planner_and_rewards(style_file):
    env = make(style_file, "env.commands.planner_fraction=0.5")
    cmd = env.command
    m = cmd.model
    assert env.obs["policy"].shape[1] == 48 + m.code_dim  # velocity proprioception (48) + style code
    n = env.num_envs
    frames, style_before = [], None
    planner = cmd.gait == PLANNER
    assert planner.any() and (~planner).any()  # seed 3 draws both sources
    for i in range(m.T + 6):
        if i == 1:
            style_before = cmd.style.clone()
        _, reward, done, _ = env.step(0.3 * torch.randn(n, 12))
        assert not done.any()
        frames.append(cmd.features().clone())
        assert torch.isfinite(reward).all()
        # One-hot per slot at every step.
        assert torch.equal(cmd.style.sum(-1), torch.ones(n, m.n_codes))
        agree = mdp.style_agreement(env)
        if i < m.T - 2:
            assert (agree == 0).all()  # the window does not yet hold T steps of this episode
    assert (agree > 0).all() and (agree <= 1).all()
    # The rolling buffer holds exactly the last T feature frames, oldest first.
    assert torch.allclose(cmd.window, torch.stack(frames[-m.T:], 1))
    assert (cmd.valid == m.T).all()
    # Planner worlds replanned after the first planning interval; library worlds hold library codes.
    assert in_library(m, cmd.gait.clamp_min(0), cmd.style)[~planner].all()
    assert (cmd.next_draw[planner] <= env.cfg.commands.planning_interval_s).all()
    assert style_before is not None


def test_forced_switch_and_agreement_is_highest_for_own_code(style_file):
    env = make(style_file, "env.commands.forced_style=trot@0;bound@0.2", n=4)
    cmd, m = env.command, env.command.model
    trot, bound = m.gait_index("trot"), m.gait_index("bound")
    env.step(torch.zeros(4, 12))
    assert (cmd.gait == trot).all() and in_library(m, cmd.gait, cmd.style).all()
    for _ in range(m.T + 2):
        env.step(torch.zeros(4, 12))
    assert (cmd.gait == bound).all() and in_library(m, cmd.gait, cmd.style).all()
    # The reward prefers the code the encoder gives the world's own motion over every other code.
    own = torch.nn.functional.one_hot(m.encode_logits(cmd.window_with_current()).argmax(-1), m.n_classes).float()
    cmd.style.copy_(own)
    best = mdp.style_agreement(env)
    for g in range(len(m.gait_names)):
        cmd.style.copy_(m.sample_library(torch.full((4,), g), torch.Generator().manual_seed(g)))
        assert (mdp.style_agreement(env) <= best + 1e-6).all()
    assert (mdp.style_match(env) <= 1).all()


def test_env_features_match_the_data_layout(style_file):
    m = StyleModel.load(style_file)
    env = make(style_file, "env.commands.forced_style=pace", n=2)
    dims = [env_feature(env, name).shape[1] for name in m.feature_names]
    assert dims == m.feature_dims and sum(dims) == m.D
    with pytest.raises(ValueError, match="no env counterpart"):
        env_feature(env, "foot_pos")


def test_missing_style_file_is_a_clear_error(tmp_path):
    with pytest.raises(ValueError, match="env.commands.style_file: style model file"):
        make(str(tmp_path / "none.pt"), n=2)


def test_stepping_share_counts_feet_that_lift_and_land():
    window = torch.zeros(2, 6, 5)  # 2 worlds, 6 steps, columns 1..4 = foot contacts
    window[:, :, 1:] = 1.0
    window[1, 2:4, 1] = 0.0  # world 1: foot 0 lifts and lands, foot 1 is in the air throughout
    window[1, :, 2] = 0.0
    assert torch.equal(mdp.stepping_share(window, slice(1, 5)), torch.tensor([0.0, 0.25]))


def test_stepping_gate_takes_the_style_reward_from_standing_still(style_file):
    env = make(style_file, "env.commands.forced_style=split", n=3)
    cmd = env.command
    for _ in range(3 * cmd.T):  # past the drop from the spawn height, when the feet first land
        env.step(torch.zeros(3, 12))
    plain, gated = mdp.style_agreement(env), mdp.style_agreement(env, stepping_gate=True)
    assert (plain > 0).all() and (gated == 0).all()
    # With the feet's contacts alternating, the gate passes the encoder's agreement on unchanged.
    contact = cmd.model.feature_slice("foot_contact")
    window = cmd.window_with_current()
    window[:, ::2, contact] = 1.0
    window[:, 1::2, contact] = 0.0
    assert torch.equal(mdp.stepping_share(window, contact), torch.ones(3))
    assert env.cfg.rewards["style"].params["stepping_gate"] is True


def test_episodes_start_in_frames_of_the_commanded_gait(style_file):
    env = make(style_file, "env.commands.start_from_data=1.0", "env.commands.planner_fraction=0.5", n=8)
    cmd = env.command
    frames = cmd.start_frames
    assert cmd.starts_in_data.all()
    library = cmd.gait != PLANNER
    assert torch.equal(cmd.start_gait[library], cmd.gait[library])  # library worlds: their own gait
    g, f = cmd.start_gait, cmd.start_frame
    # The env's measurements of the reset state are the frame's (heading aside).
    assert torch.allclose(env.joint_pos, frames.get("joint_pos", g, f), atol=1e-5)
    assert torch.allclose(env.joint_vel, frames.get("joint_vel", g, f), atol=1e-5)
    assert torch.allclose(env.base_pos_w[:, 2], frames.get("base_height", g, f)[:, 0], atol=1e-5)
    gravity = torch.nn.functional.normalize(frames.get("projected_gravity", g, f), dim=-1)
    assert torch.allclose(env.projected_gravity_b, gravity, atol=1e-5)
    assert torch.allclose(env.base_lin_vel_b, frames.get("base_lin_vel_b", g, f), atol=1e-4)
    assert torch.allclose(env.base_ang_vel_b, frames.get("base_ang_vel_b", g, f), atol=1e-4)
    # Different worlds drew different frames, and the start is a moving gait, not the default pose.
    assert len(set(f.tolist())) > 1 and env.joint_vel.abs().max() > 0.5
    # A share of 0 leaves the usual reset: no frames loaded, default-pose scaled joints at rest.
    env0 = make(style_file, "env.commands.start_from_data=0.0", n=4)
    assert env0.command.start_frames is None and torch.equal(env0.joint_vel, torch.zeros(4, 12))


def test_start_with_history_fills_the_style_window_with_the_frames_past(style_file):
    env = make(style_file, "env.commands.start_from_data=1.0", "env.commands.start_with_history=true",
               "env.commands.forced_style=split", n=6)
    cmd = env.command
    frames = cmd.start_frames
    g, f = cmd.start_gait, cmd.start_frame
    hist = frames.history_window[g, f]  # (n, T, D)
    assert hist.shape == (6, cmd.T, cmd.model.D)
    # the window is the frame's own past, ending at the start state the env was put in
    assert torch.equal(cmd.window, hist) and (cmd.valid == cmd.T - 1).all()
    joints = cmd.model.feature_slice("joint_pos")
    assert torch.allclose(hist[:, -1, joints], env.joint_pos, atol=1e-5)
    assert not torch.equal(hist[:, 0, joints], hist[:, -1, joints])  # a moving gait, not one frame repeated
    # so the style reward scores the first step; without the history it is zero for T-1 steps
    plain = make(style_file, "env.commands.start_from_data=1.0", "env.commands.forced_style=split", n=6)
    assert plain.command.start_frames.history_window is None
    torch.manual_seed(0)
    actions = 0.1 * torch.randn(6, 12)
    env.step(actions)
    plain.step(actions)
    assert (mdp.style_cluster_agreement(env, after_step=True) > 0).any()
    assert (mdp.style_cluster_agreement(plain, after_step=True) == 0).all()
    assert torch.equal(cmd.window[:, :-1], hist[:, 1:]) and (cmd.valid == cmd.T).all()
    # a reset inside a step keeps the new episode's history in place of the old episode's last frame
    env.reset_buf[:] = False
    env.reset_buf[2] = True
    env._reset_state()
    env._prepare_next_step()
    assert torch.equal(cmd.window[2], frames.history_window[cmd.start_gait[2], cmd.start_frame[2]])
    assert int(cmd.valid[2]) == cmd.T - 1 and (cmd.valid[[0, 1, 3, 4, 5]] == cmd.T).all()


def test_start_data_errors_name_the_field(style_file, tmp_path):
    with pytest.raises(ValueError, match="env.commands.start_data: .*not found"):
        make(style_file, f"env.commands.start_data={tmp_path / 'missing'}", n=2)
    with pytest.raises(ValueError, match="env.commands.start_from_data: expected a share in"):
        make(style_file, "env.commands.start_from_data=1.5", n=2)
    with pytest.raises(ValueError, match="env.commands.start_with_history: needs env.commands.start_from_data > 0"):
        make(style_file, "env.commands.start_from_data=0.0", "env.commands.start_with_history=true", n=2)


def test_motion_prior_variant_trains_its_discriminator_and_keeps_it_in_checkpoints(style_file, tmp_path):
    from legged_lab.train import main as train_main

    args = ["task=latent-style-go1-amp", "device=cpu", "env.num_envs=4", "agent.max_iterations=2",
            "agent.num_steps_per_env=8", "agent.save_interval=1", f"log_root={tmp_path}", "eval_steps=0", "seed=1",
            f"env.commands.style_file={style_file}", "env.commands.motion_prior.batch_size=64"]
    assert train_main(args) == 0
    run = sorted((tmp_path / "latent-style-go1-amp").iterdir())[-1]
    first = torch.load(run / "model_0.pt", weights_only=False)["infos"]["env_learners"]["motion_prior"]
    last = torch.load(run / "model_1.pt", weights_only=False)["infos"]["env_learners"]["motion_prior"]
    key = "0.weight"
    assert not torch.equal(first["net"][key], last["net"][key])  # it trained between the two saves
    # Resuming restores the discriminator with the policy.
    cfg = load_run_cfg(args[:2] + ["env.num_envs=4", f"env.commands.style_file={style_file}"])
    env = make_env(cfg)
    from legged_lab.runner import Runner

    runner = Runner(env, cfg.agent, None, "cpu", cfg.task)
    runner.load(str(run / "model_1.pt"))
    assert torch.equal(env.learners["motion_prior"].net[0].weight, last["net"][key])
    assert "motion_prior" in env.rewards.episode_sums


def test_motion_prior_errors_name_the_field(style_file, tmp_path):
    with pytest.raises(ValueError, match="env.commands.prior_data: .*not found"):
        make(style_file, "env.commands.motion_prior.enabled=true", f"env.commands.prior_data={tmp_path / 'none'}")
    with pytest.raises(ValueError, match="env.commands.motion_prior.frames: expected 1..24"):
        make(style_file, "env.commands.motion_prior.enabled=true", "env.commands.motion_prior.frames=30")


@pytest.mark.parametrize("frames", [1, 3])
def test_motion_prior_scores_the_end_of_the_style_window(style_file, frames):
    env = make(style_file, "env.commands.motion_prior.enabled=true", f"env.commands.motion_prior.frames={frames}", n=3)
    cmd, prior = env.command, env.learners["motion_prior"]
    for _ in range(4):
        env.step(0.3 * torch.randn(3, 12))
    snippet, valid = prior.current()
    assert torch.equal(snippet, cmd.window_with_current()[:, -frames:])
    assert valid.all()


def test_best_code_agreement_is_the_geometric_mean_of_the_best_valid_code():
    probs = torch.tensor([[[0.7, 0.2, 0.1], [0.1, 0.8, 0.1]]])  # 1 world, 2 slots, 3 classes
    codes = torch.tensor([[[0, 1], [2, 2], [0, 0]]])  # candidates: (0, 1), (2, 2), (0, 0)
    valid = torch.tensor([[True, True, True]])
    got = mdp.best_code_agreement(probs.log(), codes, valid)
    assert torch.allclose(got, torch.tensor([(0.7 * 0.8) ** 0.5]))
    # An invalid candidate never counts, however well it fits.
    got = mdp.best_code_agreement(probs.log(), codes, torch.tensor([[False, True, True]]))
    assert torch.allclose(got, torch.tensor([(0.7 * 0.1) ** 0.5]))


def test_cluster_reward_takes_the_best_code_of_the_gait_library_or_the_planned_codes_gait(style_file):
    env = make(style_file, "env.commands.planner_fraction=0.5", n=6)
    cmd, m = env.command, env.command.model
    for _ in range(m.T + 2):
        env.step(0.3 * torch.randn(6, 12))
    planner = cmd.gait == PLANNER
    assert planner.any() and (~planner).any()
    # a planner world's cluster is the library of the gait its planned code decodes to
    assert torch.equal(cmd.planned_gait[planner], m.gait_of(cmd.style[planner]))
    log_probs = torch.log_softmax(m.encode_logits(cmd.window_with_current()), -1)  # (n, n_codes, n_classes)
    got = mdp.style_cluster_agreement(env, stepping_gate=False)
    for b in range(6):
        g = int(cmd.planned_gait[b] if planner[b] else cmd.gait[b])
        candidates = m.library[g][m.library_weights[g] > 0]
        fits = [log_probs[b, torch.arange(m.n_codes), c].mean().exp() for c in candidates]
        assert torch.isclose(got[b], max(fits), atol=1e-6)
    assert env.cfg.rewards["style"].func is mdp.style_cluster_agreement


def test_motion_scale_pays_the_cluster_agreement_times_the_closeness_to_the_decoded_motion(style_file):
    env = make(style_file, "env.commands.planner_fraction=0.5", n=6)
    cmd, m = env.command, env.command.model
    for _ in range(m.T + 2):
        env.step(0.3 * torch.randn(6, 12))
    planner = cmd.gait == PLANNER
    assert planner.any() and (~planner).any()
    window = cmd.window_with_current()
    dist = cmd.style_motion_distance(window)
    for b in range(6):
        g = int(cmd.planned_gait[b] if planner[b] else cmd.gait[b])
        keep = m.library_weights[g] > 0
        want = min(m.motion_distance(window[b : b + 1], mo[None])[0] for mo in m.library_motion[g][keep])
        assert torch.isclose(dist[b], want, rtol=1e-4, atol=1e-5)
    plain = mdp.style_cluster_agreement(env, stepping_gate=True)
    got = mdp.style_cluster_agreement(env, stepping_gate=True, motion_scale=2.0)
    assert torch.allclose(got, plain * torch.exp(-dist / 2.0), atol=1e-6)
    # the task's reward uses it
    assert env.cfg.rewards["style"].params["motion_scale"] > 0


def test_motion_weights_scale_each_feature_groups_part_of_the_reward_distance(style_file):
    env = make(style_file, "env.commands.planner_fraction=0.5", "env.commands.motion_weights={foot_contact: 3.0}", n=6)
    cmd, m = env.command, env.command.model
    for _ in range(m.T + 2):
        env.step(0.3 * torch.randn(6, 12))
    planner = cmd.gait == PLANNER
    window = cmd.window_with_current()
    dist = cmd.style_motion_distance(window)
    contact = m.feature_slice("foot_contact")
    for b in range(6):
        g = int(cmd.planned_gait[b] if planner[b] else cmd.gait[b])
        keep = m.library_weights[g] > 0
        sq = (m.normalize(window[b])[None] - m.library_motion[g][keep]) ** 2 * m.feature_weight  # (M, T, D)
        sq[..., contact] *= 3.0
        want = sq.sum(-1).mean(-1).min()
        assert torch.isclose(dist[b], want, rtol=1e-4, atol=1e-5)
    # every code's distance can only grow, so the nearest one's does too; the reward takes it
    cmd.motion_feature_weight = None
    plain = cmd.style_motion_distance(window)
    assert (dist >= plain - 1e-5).all() and (dist > plain + 1e-3).any()


def test_a_library_code_decodes_to_its_own_gait_and_plans_from_data_to_the_datas():
    """The committed style model: each library code's gait_of is its gait; best-of-8 plans from states
    of a gait's data decode to that gait for most states (92-100 % on the held-out set)."""
    from tools.latent.models.cvae import one_hot

    m = StyleModel.load(DEFAULT_STYLE_FILE)
    torch.manual_seed(0)
    for g, name in enumerate(m.gait_names):
        keep = m.library_weights[g] > 0
        assert (m.gait_of(one_hot(m.library[g][keep], m.n_classes).float()) == g).all(), name
        eps = load_episodes(f"{DEFAULT_START_DATA}/go1_{name}.npz", ",".join(m.feature_names), None, "command")
        states = torch.as_tensor(np.concatenate([f[::12] for f in eps.feats])).float()
        commands = torch.as_tensor(np.concatenate([c[::12] for c in eps.commands])).float()
        planned = m.gait_of(m.plan(states, commands, K=8))
        assert (planned == g).float().mean() > 0.8, (name, planned.bincount(minlength=len(m.gait_names)))


def test_motion_scale_pays_a_window_on_its_decoded_motion_in_full(style_file):
    env = make(style_file, "env.commands.forced_style=trot", n=2)
    cmd, m = env.command, env.command.model
    g = m.gait_index("trot")
    j = int(m.library_weights[g].argmax())
    raw = m.library_motion[g, j] * m.std + m.mean  # (T, D) the decoded motion as raw features
    window = torch.stack([raw, raw + 3 * m.std])
    dist = cmd.style_motion_distance(window)
    # 3 standard deviations off everywhere: 9 from that code, no nearer than 1 to any other
    assert float(dist[0]) < 1e-4 and 1.0 < float(dist[1]) <= 9.0 + 1e-3


def test_cluster_reward_pays_the_right_gait_of_the_data_most():
    """The committed style model on its MIMOC windows: own gait's cluster >> any other's."""
    m = StyleModel.load(DEFAULT_STYLE_FILE)
    for g, name in enumerate(m.gait_names):
        eps = load_episodes(f"{DEFAULT_START_DATA}/go1_{name}.npz", ",".join(m.feature_names), None, None)
        windows = torch.stack([torch.as_tensor(f[s : s + m.T]) for f in eps.feats
                               for s in range(0, len(f) - m.T + 1, 8)]).float()
        log_probs = torch.log_softmax(m.encode_logits(windows), -1)
        score = []
        for lib_gait in range(len(m.gait_names)):
            codes = m.library[lib_gait].expand(len(windows), -1, -1)
            valid = (m.library_weights[lib_gait] > 0).expand(len(windows), -1)
            score.append(float(mdp.best_code_agreement(log_probs, codes, valid).mean()))
        others = max(s for i, s in enumerate(score) if i != g)
        assert score[g] > 0.5 and score[g] > 3 * others, (name, score)


def test_the_planner_serves_at_most_its_batch_per_step_most_overdue_first(style_file):
    env = make(style_file, "env.commands.forced_style=planner", "env.commands.planner_batch=0.25", n=8)
    cmd = env.command
    assert cmd.planner_batch == 2
    interval = env.cfg.commands.planning_interval_s
    feat = cmd.features()
    due = torch.tensor([True, True, True, True, False, True, False, True])
    cmd.next_draw.copy_(torch.tensor([-0.1, -0.5, -0.3, 0.0, 0.2, -0.4, 0.3, -0.2]))
    cmd._plan(due, feat)
    # the two most overdue due worlds (1 and 5) are planned; the rest keep their timers
    planned = torch.isclose(cmd.next_draw, torch.full((8,), interval))
    assert planned.tolist() == [False, True, False, False, False, True, False, False]
    assert torch.equal(cmd.next_draw[~planned], torch.tensor([-0.1, -0.3, 0.0, 0.2, 0.3, -0.2]))
    assert torch.equal(cmd.style.sum(-1), torch.ones(8, cmd.model.n_codes))
    # from the first step every world is due; two are served per step, so all four steps' worth
    env2 = make(style_file, "env.commands.forced_style=planner", "env.commands.planner_batch=0.25", n=8)
    for step in range(1, 5):
        env2.step(torch.zeros(8, 12))
        served = (env2.command.next_draw > 0).sum().item()
        assert served == min(8, 2 * step)


def test_a_planner_batch_of_all_worlds_plans_every_due_world_at_once(style_file):
    env = make(style_file, "env.commands.forced_style=planner", "env.commands.planner_batch=1.0", n=8)
    env.step(torch.zeros(8, 12))
    assert (env.command.next_draw > 0).all()


def test_planner_batch_outside_0_1_is_refused(style_file):
    from legged_lab.config import ConfigError

    with pytest.raises(ConfigError, match="env.commands.planner_batch: expected a share of the worlds in"):
        make(style_file, "env.commands.planner_batch=0")


def test_after_step_terms_score_the_window_the_step_rewarded(style_file):
    """Observations and evaluations run after the command stored the current frame; they must read
    the stored window, not append that frame again (which scored it twice and dropped the oldest)."""
    env = make(style_file, n=6)
    cmd = env.command
    env.rewards.terms["style"].params = {"stepping_gate": False}  # nonzero without stepping
    torch.manual_seed(0)
    for _ in range(cmd.T + 2):
        env.step(0.3 * torch.randn(6, 12))
    before = env.rewards.episode_sums["style"].clone()
    _, _, done, _ = env.step(0.3 * torch.randn(6, 12))
    assert not done.any()
    paid = (env.rewards.episode_sums["style"] - before) / (env.rewards.terms["style"].weight * env.dt)
    after = mdp.style_cluster_agreement(env, stepping_gate=False, after_step=True)
    assert (paid > 0).all()
    assert torch.allclose(after, paid, rtol=1e-4, atol=1e-6)
    # The old post-step window (current frame twice) scores something else: the check can fail.
    assert not torch.allclose(mdp.style_cluster_agreement(env, stepping_gate=False), paid, rtol=1e-4, atol=1e-6)
    window, full = mdp.scored_window(env, after_step=True)
    assert full.all() and torch.equal(window, cmd.window)
    # The critic sees the encoder's view of that same window.
    probs = torch.softmax(cmd.model.encode_logits(window), -1).flatten(1)
    assert torch.allclose(mdp.own_style_probs(env), probs)
    # Inside the step's convention a full window needs one stored step fewer (the current frame).
    assert torch.equal(mdp.scored_window(env)[1], cmd.valid >= cmd.T - 1)


def test_critic_does_not_read_the_last_episode_through_the_style_window(style_file):
    """After a reset the window still holds the previous episode's frames; the critic's encoder view
    of it is zero, and its fill share says how many steps remain before the style reward can pay."""
    env = make(style_file, n=4)
    cmd = env.command
    torch.manual_seed(1)
    for _ in range(cmd.T + 2):
        env.step(0.3 * torch.randn(4, 12))
    assert torch.equal(mdp.style_window_filled(env), torch.ones(4, 1))
    assert (mdp.own_style_probs(env).sum(-1) > 0).all()
    env.episode_length_buf[0] = env.max_episode_length - 1  # world 0 times out in the next step
    stale = cmd.window[0].clone()
    obs, _, done, _ = env.step(0.3 * torch.randn(4, 12))
    assert done[0] and not done[1:].any()
    assert torch.equal(cmd.window[0, :-1], stale[1:])  # the old episode is still in the window
    filled = mdp.style_window_filled(env)[:, 0]
    assert filled[0] == 0 and (filled[1:] == 1).all()
    probs = mdp.own_style_probs(env)
    assert (probs[0] == 0).all() and (probs[1:].sum(-1) > 0).all()
    # ...and that is what the critic was given.
    layout = env.observation_layout("critic")
    names = [t["name"] for t in layout]
    start = sum(t["dim"] for t in layout[: names.index("own_style")])
    assert torch.allclose(obs["critic"][:, start : start + probs.shape[1]], probs)
    env.step(0.3 * torch.randn(4, 12))
    assert mdp.style_window_filled(env)[0, 0] == 1 / cmd.T


def test_gait_weights_set_each_gaits_share_of_the_library_episodes(style_file):
    env = make(style_file, "env.commands.planner_fraction=0", "env.commands.gait_weights={pace: 2, trot: 0}", n=6)
    cmd = env.command
    names = cmd.model.gait_names
    torch.manual_seed(0)
    drawn = cmd._draw_gait(30000)
    share = torch.bincount(drawn, minlength=len(names)).float() / drawn.numel()
    expected = {"bound": 1 / 3, "pace": 2 / 3, "trot": 0.0}  # bound keeps its default weight 1
    for g, name in enumerate(names):
        assert abs(share[g].item() - expected[name]) < 0.01, (name, share.tolist())
    # Episodes drawn at reset follow the same weights: no trot world in the mix.
    cmd.resample(torch.ones(env.num_envs, dtype=torch.bool))
    assert (cmd.gait != names.index("trot")).all()
    env.step(torch.zeros(env.num_envs, 12))  # a reset world draws its code in the next step
    assert in_library(cmd.model, cmd.gait, cmd.style).all()


@pytest.mark.parametrize("field, weights, match", [
    ("gait_weights", "{gallop: 2}", r"unknown gait\(s\) \['gallop'\]"),
    ("gait_weights", "{pace: -1}", "expected finite weights >= 0"),
    ("gait_weights", "{bound: 0, pace: 0, trot: 0}", "not all 0"),
    ("motion_weights", "{feet: 2.0}", r"unknown feature group\(s\) \['feet'\]"),
    ("motion_weights", "{foot_contact: 0.0}", "finite factors > 0"),
    ("motion_weights", "{foot_contact: -1.0}", "finite factors > 0")])
def test_bad_weights_name_the_field(style_file, field, weights, match):
    from legged_lab.config import ConfigError

    with pytest.raises(ConfigError, match=f"env.commands.{field}: .*" + match):
        make(style_file, f"env.commands.{field}={weights}")
