"""Turn a training run's summary.json into experiments/velocity/results.json and results.md.

    python experiments/velocity/collect.py RUN_DIR/summary.json "COMMAND"
"""

import json
import sys
from pathlib import Path

here = Path(__file__).parent
summary = json.loads(Path(sys.argv[1]).read_text())
command = sys.argv[2] if len(sys.argv) > 2 else ""
history = summary["history"]
reached = next((h for h in history if h["lin_vel_error_mps"] < 0.2), None)
results = {
    "task": summary["task"],
    "iterations": summary["iterations"],
    "wall_time_s": round(summary["wall_time_s"], 1),
    "env_steps_per_s": round(summary["env_steps_per_s"]),
    "lin_vel_error_mps": round(summary["eval"]["lin_vel_error_mps"], 4),
    "ang_vel_error_radps": round(summary["eval"]["ang_vel_error_radps"], 4),
    "falls_per_env_minute": round(summary["eval"]["falls_per_env_minute"], 4),
    "train_lin_vel_error_last_iteration_mps": round(history[-1]["lin_vel_error_mps"], 4) if history else None,
    "first_iteration_train_error_below_0.2": reached["iteration"] if reached else None,
    "time_to_train_error_below_0.2_s": round(reached["wall_time_s"], 1) if reached else None,
    "num_envs": summary["num_envs"],
    "gpu": summary.get("gpu", ""),
    "command": command,
}
(here / "results.json").write_text(json.dumps(results, indent=2) + "\n")
rows = "\n".join(f"| {k} | {v} |" for k, v in results.items())
(here / "results.md").write_text(f"# velocity-go1 training run\n\n| key | value |\n|---|---|\n{rows}\n")
print(json.dumps(results, indent=2))
