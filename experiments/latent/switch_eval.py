"""Style switches during a rollout: does the gait follow the commanded style's gait segment by segment?

    python experiments/latent/switch_eval.py --checkpoint experiments/latent/policy/latent_style_go1.pt \
        [--schedule "trot@0;bound@5;pace@10"] [--steps 750] [--num-envs 32] [--vx 0.5] [--device cpu]

``tasks.latent_style.evaluation.evaluate_switch`` (its docstring says what is scored) writes ``--out``
(default ``switch_eval.json``): per segment the commanded gait and the share of windows classified as
each gait (and "none"), the fall count, and this command.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def main(argv=None) -> int:
    a = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    a.add_argument("--checkpoint", required=True)
    a.add_argument("--schedule", default="trot@0;bound@5;pace@10")
    a.add_argument("--steps", type=int, default=750)
    a.add_argument("--num-envs", type=int, default=32)
    a.add_argument("--vx", type=float, default=0.5, help="forward command, m/s")
    a.add_argument("--settle", type=float, default=1.0, help="s after a switch before windows count")
    a.add_argument("--device", default="cpu")
    a.add_argument("--seed", type=int, default=7)
    a.add_argument("--out", default="switch_eval.json")
    args = a.parse_args(argv)
    sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
    from tasks.latent_style.evaluation import evaluate_switch

    res = evaluate_switch(args.checkpoint, args.schedule, args.steps, args.num_envs, args.vx, args.settle,
                          args.device, args.seed)
    res["command"] = "python experiments/latent/switch_eval.py " + " ".join(argv if argv is not None else sys.argv[1:])
    Path(args.out).write_text(json.dumps(res, indent=1))
    print(json.dumps(res, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
