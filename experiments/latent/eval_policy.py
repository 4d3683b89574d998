"""Score a latent-style-go1 policy: for each gait, commanded codes from that gait's cluster.

    python experiments/latent/eval_policy.py --checkpoint experiments/latent/policy/latent_style_go1.pt \
        --out policy_eval.json [--num-envs 768] [--steps 500] [--device cuda] [--settle 2.0] [--seed 123]

``tasks.latent_style.evaluation.evaluate_policy`` (its docstring defines every figure) writes the flat
JSON ``--out``, plus ``eval_wall_s``; the headline figures are printed.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path


def main(argv=None) -> int:
    a = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    a.add_argument("--checkpoint", required=True)
    a.add_argument("--task", default="latent-style-go1", help="the task the checkpoint trained on")
    a.add_argument("--out", required=True)
    a.add_argument("--num-envs", type=int, default=768)
    a.add_argument("--steps", type=int, default=500)
    a.add_argument("--settle", type=float, default=2.0, help="s of each rollout ignored by the classifier")
    a.add_argument("--device", default="auto")
    a.add_argument("--seed", type=int, default=123)
    a.add_argument("overrides", nargs="*", help="extra key=value task overrides")
    args = a.parse_args(argv)
    sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
    from tasks.latent_style.evaluation import evaluate_policy

    t0 = time.time()
    try:
        res = evaluate_policy(args.checkpoint, args.task, args.num_envs, args.steps, args.settle, args.device,
                              args.seed, args.overrides)
    except ValueError as e:
        raise SystemExit(str(e)) from None
    res["eval_wall_s"] = time.time() - t0
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(res, indent=1))
    detail = ("confusion", "contact_features", "classifier_centroids", "duty_factor")
    print(json.dumps({k: v for k, v in res.items() if not k.startswith(detail)}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
