"""train runs 2 iterations on CPU and resumes; play writes an MCAP the reader reads back."""

import json
from pathlib import Path

import numpy as np
import onnx
import pytest
import torch
import yaml

from legged_lab.io.recording import read_recording
from legged_lab.play import main as play_main
from legged_lab.play import play
from legged_lab.robots import get_robot
from legged_lab.runner import Runner, load_run_cfg
from legged_lab.train import main as train_main


def _train(tmp_path: Path, *extra: str) -> Path:
    args = ["task=velocity-go1", "device=cpu", "env.num_envs=4", "agent.max_iterations=2", "agent.num_steps_per_env=4",
            "agent.save_interval=1", f"log_root={tmp_path}", "eval_steps=60", "seed=1", *extra]
    assert train_main(args) == 0
    runs = sorted((tmp_path / "velocity-go1").iterdir())
    return runs[-1]


def test_train_then_resume(tmp_path, monkeypatch):
    run = _train(tmp_path)
    checkpoints = sorted(run.glob("model_*.pt"))
    assert [c.name for c in checkpoints] == ["model_0.pt", "model_1.pt"]
    summary = json.loads((run / "summary.json").read_text())
    assert summary["iterations"] == 2 and summary["env_steps_per_s"] > 0
    assert np.isfinite(summary["eval"]["lin_vel_error_mps"])
    model = onnx.load(run / "policy.onnx")
    meta = {p.key: p.value for p in model.metadata_props}
    assert json.loads(meta["joint_names"])[0] == "FR_hip_joint"
    assert sum(t["dim"] for t in json.loads(meta["observation"])) == 48

    episode_lengths = []
    learn = Runner.learn

    def learn_and_record(self, *args, **kwargs):
        learn(self, *args, **kwargs)
        episode_lengths.append(self.env.episode_length_buf.clone())

    monkeypatch.setattr(Runner, "learn", learn_and_record)
    resumed = _train(tmp_path, f"resume={run / 'model_1.pt'}", "run_name=resumed")
    assert resumed != run
    # The resumed worlds start at random points of their episodes (1000 steps long here), so after
    # 2 x 4 steps they do not all share one length: synchronized time-outs would follow otherwise.
    assert len(set(episode_lengths[0].tolist())) > 1
    # rsl-rl continues counting from the loaded iteration: 2 more iterations are 1 and 2.
    assert sorted(c.name for c in resumed.glob("model_*.pt")) == ["model_1.pt", "model_2.pt"]
    resumed_summary = json.loads((resumed / "summary.json").read_text())
    assert resumed_summary["start_iteration"] == 1 and resumed_summary["iterations"] == 2
    assert resumed_summary["resumed_from"].endswith("model_1.pt") and summary["resumed_from"] == ""
    first = torch.load(run / "model_1.pt", weights_only=False)
    again = torch.load(resumed / "model_1.pt", weights_only=False)
    assert again["iter"] == 1 and torch.load(resumed / "model_2.pt", weights_only=False)["iter"] == 2
    # the resumed run started from the saved weights, and trained on from there
    key = next(k for k in first["actor_state_dict"] if k.endswith("weight"))
    assert not torch.equal(first["actor_state_dict"][key], torch.load(run / "model_0.pt", weights_only=False)["actor_state_dict"][key])


def test_a_run_folder_stands_for_its_last_checkpoint(tmp_path, capsys):
    run = _train(tmp_path, "agent.max_iterations=3")
    (run / "model_x.pt").write_text("not numbered: ignored")
    cfg = load_run_cfg(["task=velocity-go1", f"checkpoint={run}"])
    assert cfg.checkpoint == str(run / "model_2.pt")
    (run / "model_10.pt").write_bytes((run / "model_0.pt").read_bytes())
    assert load_run_cfg(["task=velocity-go1", f"resume={run}"]).resume == str(run / "model_10.pt")  # 10 > 2, not as text
    assert play_main(["task=velocity-go1", "device=cpu", "env.num_envs=2", "steps=2", f"checkpoint={tmp_path}"]) == 2
    assert "holds no model_N.pt" in capsys.readouterr().err


def test_a_checkpoint_says_what_it_was_trained_on(tmp_path, capsys):
    run = _train(tmp_path)
    infos = torch.load(run / "model_1.pt", weights_only=False)["infos"]
    assert infos["task"] == "velocity-go1" and infos["robot"] == "go1"
    capsys.readouterr()
    args = ["device=cpu", "env.num_envs=2", "steps=2", f"checkpoint={run / 'model_1.pt'}"]
    assert play_main(["task=velocity-go1", *args]) == 0
    assert "warning" not in capsys.readouterr().err
    # mini_cheetah has go1's 12 joints and observation layout, so the weights load: it is said, not refused
    assert play_main(["task=velocity-mini_cheetah", *args]) == 0
    assert "was trained on task 'velocity-go1'; running it in task 'velocity-mini_cheetah'" in capsys.readouterr().err


def test_train_rejects_bad_override(capsys):
    assert train_main(["task=velocity-go1", "env.num_envz=4"]) == 2
    assert "unknown key 'num_envz'" in capsys.readouterr().err


@pytest.mark.parametrize(("override", "message"), [
    ("time_limit_s=-1", "time_limit_s: expected a positive number of seconds or null"),
    ("eval_steps=-5", "eval_steps: expected 0 (no evaluation) or a positive integer, got -5"),
    ("agent.max_iterations=0", "agent.max_iterations: expected a positive integer, got 0"),
    ("steps=-3", "steps: expected a positive integer, got -3"),
    ("env.decimation=0", "env.decimation: expected a positive number, got 0"),
    ("env.episode_length_s=0", "env.episode_length_s: expected a positive number, got 0.0"),
    ("env.terrain.type=lava", "env.terrain.type: expected 'plane', got 'lava'"),
    ("device=gpu", "device: expected 'cpu', 'cuda' or 'cuda:N', got 'gpu'"),
    ("device=cuda:x", "device: expected 'cpu', 'cuda' or 'cuda:N', got 'cuda:x'"),
])
def test_train_rejects_out_of_range_settings(capsys, override, message):
    assert train_main(["task=velocity-go1", override]) == 2
    assert f"error: {message}" in capsys.readouterr().err


@pytest.mark.skipif(torch.cuda.is_available(), reason="checks the message a machine without a GPU gives")
def test_train_on_cuda_without_a_gpu_says_so(capsys):
    assert train_main(["task=velocity-go1", "device=cuda"]) == 2
    assert "error: device: 'cuda' requested but no CUDA GPU is available; use device=cpu" in capsys.readouterr().err


def test_train_distributed_outside_torchrun_says_how_to_launch(capsys, monkeypatch, tmp_path):
    for var in ("RANK", "WORLD_SIZE", "LOCAL_RANK", "MASTER_ADDR", "MASTER_PORT"):
        monkeypatch.delenv(var, raising=False)
    assert train_main(["task=velocity-go1", "device=cpu", "distributed=true", f"log_root={tmp_path}"]) == 2
    err = capsys.readouterr().err
    assert "distributed=true" in err and "torchrun --nproc_per_node=N" in err and "MASTER_ADDR" in err
    assert not (tmp_path / "velocity-go1").exists()  # stopped before it built or wrote anything


def test_play_records_mcap_that_reads_back(tmp_path):
    out = tmp_path / "new" / "folder" / "roll.mcap"  # play makes the folders before the rollout
    result = play(load_run_cfg(["task=velocity-go1", "device=cpu", "env.num_envs=2", "policy=random", "steps=10",
                                f"record={out}"]))
    rec = read_recording(str(out))
    # the same values the simulation had: last measured joint state and last driver command of world 0
    assert np.array_equal(rec.joint_states.position[-1], np.array(result["final_joint_pos"], dtype=np.float32))
    assert np.array_equal(rec.joint_commands.position[-1], np.array(result["final_joint_target"], dtype=np.float32))
    assert rec.robot == "go1" and rec.setup == "floating_base" and rec.control == "joint_pd"
    assert rec.joint_names[0] == "FR_hip_joint" and len(rec.joint_names) == 12
    # 10 policy steps x 5 physics steps of joint states, one command per policy step
    assert rec.joint_states.position.shape == (50, 12)
    assert rec.joint_commands.position.shape == (10, 12)
    go1 = get_robot("go1")
    assert np.allclose(rec.joint_commands.kp, go1.per_joint(go1.kp, "kp"))
    assert np.allclose(rec.joint_commands.kd, go1.per_joint(go1.kd, "kd"))
    assert np.all(np.diff(rec.joint_states.time) > 0)
    assert np.isclose(rec.joint_states.time[1] - rec.joint_states.time[0], 0.004)
    assert rec.imu is not None and rec.base_pose is not None
    assert np.allclose(np.linalg.norm(rec.imu.orientation, axis=1), 1.0, atol=1e-6)
    # Specific force along body z averaged over the 0.2 s recorded is g plus the base's vertical
    # velocity change over 0.2 s (the start state's vertical speed is at most 0.5 m/s).
    assert 5.0 < rec.imu.linear_acceleration[:, 2].mean() < 15.0
    # exists -> not overwritten
    assert play_main(["task=velocity-go1", "device=cpu", "env.num_envs=2", "policy=zero", "steps=2",
                      f"record={out}"]) == 2


def test_play_requires_checkpoint(capsys):
    assert play_main(["task=velocity-go1", "device=cpu", "env.num_envs=2"]) == 2
    assert "checkpoint: required" in capsys.readouterr().err


def test_play_renders_video_headless(tmp_path):
    import imageio.v3 as iio

    out = tmp_path / "roll.mp4"
    assert play_main(["task=velocity-go1", "device=cpu", "env.num_envs=1", "policy=zero", "steps=12",
                      f"video={out}", "env.scene.render_size=[160, 120]"]) == 0
    frames = iio.imread(out)
    assert frames.shape[0] == 12 and frames.shape[1:3] == (120, 160)
    assert frames.std() > 1.0  # a rendered scene, not a blank frame


def test_play_rejects_a_foreign_checkpoint(tmp_path, capsys):
    bogus = tmp_path / "model_0.pt"
    torch.save({"actor_state_dict": {"mlp.0.weight": torch.zeros(3, 3)}, "iter": 0, "infos": None}, bogus)
    assert play_main(["task=velocity-go1", "device=cpu", "env.num_envs=2", f"checkpoint={bogus}"]) == 2
    out, err = capsys.readouterr()
    assert "was trained with 3 observations and 3 actions; task 'velocity-go1' has 48 and 12" in err
    assert "MLP" not in out  # refused before the runner printed its model summary
    # widths that fit but tensors that do not: the full load says so
    torch.save({"actor_state_dict": {"mlp.0.weight": torch.zeros(512, 48), "mlp.6.weight": torch.zeros(12, 128)},
                "iter": 0, "infos": None}, bogus)
    assert play_main(["task=velocity-go1", "device=cpu", "env.num_envs=2", f"checkpoint={bogus}"]) == 2
    assert "is not a checkpoint of task 'velocity-go1'" in capsys.readouterr().err
    capsys.readouterr()
    (tmp_path / "junk.pt").write_text("not a checkpoint")
    assert play_main(["task=velocity-go1", "device=cpu", "env.num_envs=2", f"checkpoint={tmp_path / 'junk.pt'}"]) == 2
    out, err = capsys.readouterr()
    assert "checkpoint: " in err and "is not a training checkpoint (a model_N.pt" in err
    assert "MLP" not in out  # refused before the runner printed its model summary
    torch.save({"weights": torch.zeros(2)}, tmp_path / "tensors.pt")
    assert play_main(["task=velocity-go1", "device=cpu", f"checkpoint={tmp_path / 'tensors.pt'}"]) == 2
    assert "is not a training checkpoint" in capsys.readouterr().err
    assert play_main(["task=velocity-go1", "device=cpu", f"checkpoint={tmp_path / 'absent.pt'}"]) == 2
    err = capsys.readouterr().err
    assert "checkpoint: checkpoint file" in err and "not found" in err


def test_play_reads_its_checkpoint_once_to_check_it_and_once_to_load_it(tmp_path, monkeypatch):
    run = _train(tmp_path)
    checkpoint = str(run / "model_1.pt")
    reads, load = [], torch.load
    monkeypatch.setattr(torch, "load", lambda f, *a, **k: (reads.append(str(f)), load(f, *a, **k))[1])
    assert play_main(["task=velocity-go1", "device=cpu", "env.num_envs=2", "steps=2", f"checkpoint={checkpoint}"]) == 0
    assert reads.count(checkpoint) == 2  # the config-time check (sizes and task from the same read), then rsl-rl's load


def test_play_refused_for_its_checkpoint_makes_no_output_folder(tmp_path, capsys):
    """video=/record= folders are made only once the policy loads: a bad checkpoint leaves none."""
    bogus = tmp_path / "model_0.pt"
    torch.save({"actor_state_dict": {"mlp.0.weight": torch.zeros(3, 3)}, "iter": 0, "infos": None}, bogus)
    for key, name in (("video", "roll.mp4"), ("record", "log.mcap")):
        out = tmp_path / "new" / key / name
        assert play_main(["task=velocity-go1", "device=cpu", "env.num_envs=2", f"checkpoint={bogus}",
                          f"{key}={out}"]) == 2
        assert "was trained with 3 observations" in capsys.readouterr().err
    assert not (tmp_path / "new").exists()


def test_resume_from_another_task_s_checkpoint_writes_no_log_folder(tmp_path, capsys):
    run = _train(tmp_path / "first")
    args = ["task=mimoc-go1", "device=cpu", "env.num_envs=2", "agent.max_iterations=1", f"log_root={tmp_path / 'logs'}",
            f"resume={run / 'model_1.pt'}"]
    assert train_main(args) == 2
    assert "was trained on task 'velocity-go1' with 48 observations and 12 actions; task 'mimoc-go1' has 36" in \
        capsys.readouterr().err
    assert not (tmp_path / "logs").exists()
    # The sizes come from the checkpoint's own infos, not from rsl-rl's layer names: with the
    # actor's tensors renamed (as another rsl-rl version might name them) the refusal is the same.
    state = torch.load(run / "model_1.pt", weights_only=False)
    assert (state["infos"]["policy_obs_dim"], state["infos"]["num_actions"]) == (48, 12)
    state["actor_state_dict"] = {f"net.{k}": v for k, v in state["actor_state_dict"].items()}
    torch.save(state, tmp_path / "renamed.pt")
    assert train_main([*args[:-1], f"resume={tmp_path / 'renamed.pt'}"]) == 2
    assert "with 48 observations and 12 actions; task 'mimoc-go1' has 36" in capsys.readouterr().err
    assert not (tmp_path / "logs").exists()


def test_resume_from_a_non_checkpoint_writes_no_log_folder(tmp_path, capsys):
    (tmp_path / "junk.pt").write_bytes(b"\x00\x01 not a pickle")
    args = ["task=velocity-go1", "device=cpu", "env.num_envs=2", "agent.max_iterations=1",
            f"log_root={tmp_path / 'logs'}", f"resume={tmp_path / 'junk.pt'}"]
    assert train_main(args) == 2
    assert "resume: " in capsys.readouterr().err
    assert not (tmp_path / "logs").exists()


def test_too_short_evaluation_is_refused_before_training(tmp_path, capsys):
    """An evaluation shorter than the settling time would count no step; train says so and writes nothing."""
    args = ["task=velocity-go1", "device=cpu", "env.num_envs=2", "agent.max_iterations=1", f"log_root={tmp_path}",
            "eval_steps=5"]
    assert train_main(args) == 2
    err = capsys.readouterr().err
    assert "eval_steps=5" in err and "more than 50 steps" in err
    assert not (tmp_path / "velocity-go1").exists()


def test_outputs_under_a_file_are_refused_before_the_env_is_built(tmp_path, capsys):
    """train's log_root= and play's video=/record= under a file would fail at the first write,
    after the env, the runner or the whole rollout; each is refused at once, naming its key."""
    kept = tmp_path / "notes.txt"
    kept.write_text("mine")
    assert train_main(["task=velocity-go1", "device=cpu", "env.num_envs=2", f"log_root={kept}"]) == 2
    assert "error: log_root: " in capsys.readouterr().err
    for key in ("video", "record"):
        assert play_main(["task=velocity-go1", "device=cpu", "policy=zero", f"{key}={kept / 'out.file'}"]) == 2
        assert f"error: {key}: " in capsys.readouterr().err
    assert kept.read_text() == "mine"
    for arg, message in ((f"video={tmp_path / 'roll.txt'}", "video: "), (f"record={tmp_path / 'log.bag'}", "record: "),
                         (f"record={tmp_path / 'log.mcap'}", "record_encoding: expected json or ros2")):
        extra = ["record_encoding=xml"] if message.startswith("record_encoding") else []
        assert play_main(["task=velocity-go1", "device=cpu", "policy=zero", arg, *extra]) == 2
        assert f"error: {message}" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt"]


def test_help_lists_the_tasks_and_a_task_s_settings(capsys):
    assert train_main(["--help"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("python -m legged_lab.train task=NAME") and "  mimoc-go1 " in out
    assert play_main(["task=velocity-go1", "env.num_envs=7", "-h"]) == 0
    settings = yaml.safe_load(capsys.readouterr().out.split("(key=value overrides any of them):\n", 1)[1])
    assert settings["task"] == "velocity-go1" and settings["env"]["num_envs"] == 7  # overrides applied
    assert settings["agent"]["algorithm"]["learning_rate"] > 0
    assert train_main(["task=nope", "--help"]) == 2  # a bad task is still an error, not an empty help
    assert "error: " in capsys.readouterr().err


def test_play_runs_a_policy_whose_critic_no_longer_fits(tmp_path, capsys):
    """Play needs the actor only: a critic trained on privileged observations that have changed since
    (another width) must not stop the policy from running, while resume, which trains it, refuses."""
    run = _train(tmp_path)
    ckpt = torch.load(run / "model_1.pt", weights_only=False)
    critic = ckpt["critic_state_dict"]
    first = next(k for k in critic if k.endswith("weight"))
    critic[first] = torch.zeros(critic[first].shape[0], critic[first].shape[1] + 1)
    stale = tmp_path / "stale_critic.pt"
    torch.save(ckpt, stale)
    assert play_main(["task=velocity-go1", "device=cpu", "env.num_envs=2", "steps=5", f"checkpoint={stale}"]) == 0
    capsys.readouterr()
    args = ["task=velocity-go1", "device=cpu", "env.num_envs=2", "agent.max_iterations=1",
            f"log_root={tmp_path / 'logs'}", f"resume={stale}"]
    assert train_main(args) == 2
    assert "is not a checkpoint of task 'velocity-go1'" in capsys.readouterr().err


def test_load_policy_names_a_missing_or_foreign_file(tmp_path):
    """Evaluation scripts call ``load_policy`` without the CLI's checks; a wrong path must still read as
    a missing file, and a file of tensors as not a training checkpoint, not as a size mismatch."""
    from legged_lab.config import ConfigError
    from legged_lab.runner import load_policy, make_env

    cfg = load_run_cfg(["task=velocity-go1", "device=cpu", "env.num_envs=2"])
    env = make_env(cfg)
    with pytest.raises(ConfigError, match=r"checkpoint: checkpoint file '.*absent\.pt' not found"):
        load_policy(env, cfg, str(tmp_path / "absent.pt"))
    torch.save({"weights": torch.zeros(2)}, tmp_path / "tensors.pt")
    with pytest.raises(ConfigError, match="is not a training checkpoint"):
        load_policy(env, cfg, str(tmp_path / "tensors.pt"))


def test_a_loaded_policy_leaves_the_random_stream_to_the_seed(tmp_path):
    """Building the runner draws both networks' initial weights; a rollout after ``load_policy`` must
    draw the same numbers whatever the critic's size, so evaluations of policies compare like with like."""
    from legged_lab.runner import load_policy, load_run_cfg, make_env

    run = _train(tmp_path)
    draws, actions = [], []
    for critic in ("[512,256,128]", "[64]"):
        cfg = load_run_cfg(["task=velocity-go1", "device=cpu", "env.num_envs=2", "seed=5",
                            f"agent.critic_hidden_dims={critic}"])
        env = make_env(cfg)
        policy = load_policy(env, cfg, str(run / "model_1.pt"))
        draws.append(torch.rand(4))
        actions.append(policy(env.get_observations()))
    assert torch.equal(draws[0], draws[1])
    assert torch.equal(actions[0], actions[1])  # the same actor either way
    torch.manual_seed(5)
    assert torch.equal(draws[0], torch.rand(4))
