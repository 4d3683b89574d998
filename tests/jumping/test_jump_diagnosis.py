"""tasks.jumping.diagnosis: one verdict per world, and a clear refusal."""

import json

import torch

from tasks.jumping.diagnosis import main


def test_diagnosis_accounts_for_every_world(tmp_path):
    from legged_lab.runner import Runner, load_run_cfg, make_env

    torch.manual_seed(0)
    cfg = load_run_cfg(["task=jump-mini_cheetah", "env.num_envs=2", "device=cpu", "seed=0"])
    runner = Runner(make_env(cfg), cfg.agent, str(tmp_path / "logs"), "cpu", cfg.task)
    checkpoint = tmp_path / "logs" / "model_0.pt"
    checkpoint.parent.mkdir()
    runner.save(str(checkpoint))  # an untrained policy: it lands nothing
    out = tmp_path / "diagnosis.json"
    assert main([f"checkpoint={checkpoint}", "env.num_envs=6", f"out={out}"]) == 0
    d = json.loads(out.read_text())
    assert len(d["episodes"]) == 6
    assert d["obstacle_jumps"]["episodes"] + d["flat_jumps"]["episodes"] == 6
    for e in d["episodes"]:
        assert e["end_step"] >= 0 and not e["landed"]  # every world ended its first episode, none landed
        assert e["first_step"] and min(e["first_step"].values()) <= e["end_step"]  # and a reason was seen


def test_diagnosis_refuses_a_missing_checkpoint(tmp_path, capsys):
    assert main([f"checkpoint={tmp_path / 'none.pt'}", f"out={tmp_path / 'd.json'}"]) == 2
    assert "checkpoint: " in capsys.readouterr().err and not (tmp_path / "d.json").exists()
    assert main([f"out={tmp_path / 'd.json'}"]) == 2
    assert "checkpoint: missing" in capsys.readouterr().err
    assert main(["checkpoint=x.pt"]) == 2
    assert "out: missing" in capsys.readouterr().err
