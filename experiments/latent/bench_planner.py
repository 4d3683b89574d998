"""What the latent-style step's style-model calls cost: the best-of-K planner over every world against
the planner over ``planner_batch`` of them, and one encoder pass over every world's window.

    python experiments/latent/bench_planner.py [--num-envs 4096] [--device cpu] [--threads 1] \
        [--out bench_planner.json]

Median of ``--repeats`` timed calls after one warm-up, in ms; on CUDA each timing is synchronized.
``results.json["planner_bench"]`` holds the CPU and H100 figures.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import time
from pathlib import Path

import torch

ROOT = Path(__file__).resolve().parents[2]


def median_ms(fn, repeats: int, device: torch.device) -> float:
    fn()
    times = []
    for _ in range(repeats):
        if device.type == "cuda":
            torch.cuda.synchronize(device)
        t0 = time.perf_counter()
        fn()
        if device.type == "cuda":
            torch.cuda.synchronize(device)
        times.append(time.perf_counter() - t0)
    return 1e3 * statistics.median(times)


def main(argv=None) -> int:
    a = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    a.add_argument("--num-envs", type=int, default=4096)
    a.add_argument("--device", default="cpu")
    a.add_argument("--threads", type=int, default=1, help="torch CPU threads (CPU only)")
    a.add_argument("--repeats", type=int, default=7)
    a.add_argument("--out", default="bench_planner.json")
    args = a.parse_args(argv)
    sys.path.insert(0, str(ROOT))
    from tasks.latent_style.command import LatentStyleCommandCfg
    from tools.latent import StyleModel

    torch.manual_seed(0)
    if args.device == "cpu":
        torch.set_num_threads(args.threads)
    device = torch.device(args.device)
    cfg = LatentStyleCommandCfg()
    model = StyleModel.load(cfg.style_file, device)
    n = args.num_envs
    batch = min(n, math.ceil(cfg.planner_batch * n))
    feat = torch.randn(n, model.D, device=device) * model.std + model.mean
    command = torch.zeros(n, 3, device=device)
    window = torch.randn(n, model.T, model.D, device=device) * model.std + model.mean
    with torch.no_grad():
        plan_all = median_ms(lambda: model.plan(feat, command, K=cfg.planner_k), args.repeats, device)
        plan_batch = median_ms(lambda: model.plan(feat[:batch], command[:batch], K=cfg.planner_k),
                               args.repeats, device)
        encode = median_ms(lambda: model.encode_logits(window), args.repeats, device)
    result = {
        "num_envs": n, "device": str(device), "threads": args.threads if device.type == "cpu" else None,
        "gpu": torch.cuda.get_device_name(device) if device.type == "cuda" else "",
        "planner_k": cfg.planner_k, "planner_batch_share": cfg.planner_batch, "planner_batch_worlds": batch,
        "plan_every_world_ms": plan_all, "plan_batch_ms": plan_batch, "encode_every_window_ms": encode,
        "plan_every_world_per_encode": plan_all / encode, "speedup_plan_batch": plan_all / plan_batch,
        "repeats": args.repeats, "statistic": "median",
    }
    Path(args.out).write_text(json.dumps(result, indent=1) + "\n")
    print(json.dumps(result, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
