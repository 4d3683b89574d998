"""Why a jump policy's episodes end: one deterministic episode per world.

``diagnose(env, policy)`` runs each world's first episode from reset and records the first step at
which each end condition holds (obstacle contact, illegal ground contact, tilt, off the plan, the
jump's last frame), whether the robot then stands in the landing zone, and how far it got along
the plan (base x travelled over the plan's). The summary splits obstacle and flat jumps.

``main`` is the CLI, in the grammar of ``legged_lab.play`` (``out=`` is its own key; every other
key is the run's config, on CPU)::

    python -m tasks.jumping.diagnosis checkpoint=RUN/jump-mini_cheetah_model.pt out=diagnosis.json \\
        [task=jump-mini_cheetah] [env.num_envs=48] [seed=3] [key=value ...]

Pass ``env.terminations.off_reference.params.max_base_pos_error=100
env.terminations.jump_end.params.max_base_pos_error=100`` to see a policy trained without the
off-reference termination under the rules it trained with.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import torch

from tasks.jumping import mdp
from tasks.jumping.env_cfg import MAX_BASE_POS_ERROR

REASONS = ("obstacle", "illegal", "tilt", "off_reference", "end")
LANDING = (0.12, 0.35, 0.15)  # mdp.landed's tolerances: position m, yaw rad, height m


def _end_flags(env) -> dict[str, torch.Tensor]:
    """{reason: (num_envs,) bool}: which end conditions hold now."""
    return {"obstacle": mdp.obstacle_contact(env),
            "illegal": (env.body_contact & env.illegal_contact_body_mask).any(-1),
            "tilt": env.projected_gravity_b[:, 2] > -math.cos(0.5),
            "off_reference": mdp.off_reference(env, MAX_BASE_POS_ERROR),
            "end": env.command.at_end()}


def diagnose(env, policy) -> dict:
    """Each world's first episode under ``policy`` (obs -> actions). Returns the JSON-ready report:
    ``obstacle_jumps`` / ``flat_jumps`` summaries and one ``episodes`` entry per world."""
    ref = env.command
    obs = env.reset()
    jump = ref.jump.clone()
    has_obstacle = ref.library_commands[jump, 2] > 0
    start_x = env.base_pos_w[:, 0].clone()
    plan_dx = ref.final_base_xy[jump, 0] - start_x
    n = env.num_envs
    first = {r: torch.full((n,), -1, dtype=torch.long) for r in REASONS}
    done_once = torch.zeros(n, dtype=torch.bool)
    end_step = torch.full((n,), -1, dtype=torch.long)
    landed_at_end = torch.zeros(n, dtype=torch.bool)
    progress = torch.zeros(n)
    with torch.inference_mode():
        for t in range(ref.T + 2):
            flags = _end_flags(env)
            live = ~done_once
            for r, f in flags.items():
                first[r] = torch.where(live & f & (first[r] < 0), torch.full_like(first[r], t), first[r])
            landed = mdp.landed(env, *LANDING)
            progress = torch.where(live, (env.base_pos_w[:, 0] - start_x) / plan_dx, progress)
            obs, _, done, _ = env.step(policy(obs))
            new = done.bool() & live
            end_step = torch.where(new, torch.full_like(end_step, t), end_step)
            landed_at_end |= new & landed & flags["end"]
            done_once |= new
            if done_once.all():
                break

    def summarize(sel: torch.Tensor) -> dict:
        k = int(sel.sum())
        if k == 0:
            return {"episodes": 0}
        return {"episodes": k, "landed": int((landed_at_end & sel).sum()),
                "mean_progress_along_plan": round(float(progress[sel].mean()), 3),
                "episodes_where_it_held": {r: int(((first[r] >= 0) & sel).sum()) for r in REASONS}}

    return {"obstacle_jumps": summarize(has_obstacle), "flat_jumps": summarize(~has_obstacle),
            "episodes": [{"world": i, "obstacle": bool(has_obstacle[i]), "end_step": int(end_step[i]),
                          "landed": bool(landed_at_end[i]), "progress_along_plan": round(float(progress[i]), 3),
                          "first_step": {r: int(first[r][i]) for r in REASONS if first[r][i] >= 0}} for i in range(n)]}


DEFAULTS = {"task": "jump-mini_cheetah", "env.num_envs": "48", "seed": "3"}


def main(argv=None) -> int:
    from legged_lab.config import ConfigError
    from legged_lab.runner import load_policy, load_run_cfg, make_env
    from legged_lab.utils.cli_args import check_creatable

    argv = sys.argv[1:] if argv is None else list(argv)
    given = {a.split("=", 1)[0] for a in argv}
    out = next((a.split("=", 1)[1] for a in argv if a.startswith("out=")), "")
    config_args = [a for a in argv if not a.startswith("out=")]
    config_args += [f"{k}={v}" for k, v in DEFAULTS.items() if k not in given] + ["device=cpu", "eval_steps=0"]
    try:
        if not out:
            raise ConfigError("out: missing; give out=FILE.json for the report")
        cfg = load_run_cfg(config_args)
        if not cfg.checkpoint:
            raise ConfigError("checkpoint: missing; give checkpoint=PATH.pt (or a run folder) of a jump task's policy")
        check_creatable(out, "out", error=ConfigError)
        torch.manual_seed(cfg.seed)
        env = make_env(cfg)
        policy = load_policy(env, cfg, cfg.checkpoint)
    except ConfigError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    report = diagnose(env, policy)
    result = {"checkpoint": cfg.checkpoint, "task": cfg.task, "num_envs": env.num_envs, "seed": cfg.seed,
              "overrides": config_args, **report}
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    Path(out).write_text(json.dumps(result, indent=1))
    print(json.dumps({k: result[k] for k in ("obstacle_jumps", "flat_jumps")}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
