"""SYNTHETIC sanity benchmark: train every model on the toy multi-gait set and evaluate on a toy set of
another seed. Numbers from this are a pipeline sanity check, not results.

    python -m tools.latent.toy_bench out=logs/latent/toy_bench steps=1500 [device=cpu] [key=value ...]

Writes ``<out>/<model>/`` checkpoints with ``eval/`` and ``<out>/summary.json`` / ``summary.md``.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from .config import parse_kv
from .evaluate import evaluate
from .train import train

MODELS = ("ae", "vae", "vqvae", "cvae_prior")
COLUMNS = ("recon_mse", "perplexity", "dead_codes", "nmi", "ari", "nmi_codes", "prior_agreement",
           "plan_err_single", "plan_err_best_of_k", "plan_err_oracle", "ood_rate_single", "ood_rate_best_of_k",
           "mismatch_rate_single", "mismatch_rate_best_of_k",
           "distinct_codes", "plan_spread", "plan_err_single_hot", "plan_err_best_of_k_hot", "ood_rate_single_hot",
           "ood_rate_best_of_k_hot", "mismatch_rate_single_hot", "mismatch_rate_best_of_k_hot", "distinct_codes_hot", "plan_spread_hot")


def run(out="logs/latent/toy_bench", models=MODELS, eval_data="toy:1000", log=print, **overrides) -> dict:
    out = Path(out)
    rows = {}
    for name in models:
        t0 = time.perf_counter()
        train({"data": "toy", **overrides, "model": name, "out": str(out / name)}, log)
        ev = {k: overrides[k] for k in ("device", "threads", "K") if k in overrides}
        rows[name] = evaluate(out / name, data=eval_data, overrides=ev, log=log)
        rows[name]["seconds"] = time.perf_counter() - t0
    (out / "summary.json").write_text(json.dumps(rows, indent=1))
    lines = ["SYNTHETIC toy data (tools/latent/toy.py): sanity check only, not results.", "",
             "| model | " + " | ".join(COLUMNS) + " |", "|---" * (len(COLUMNS) + 1) + "|"]
    fmt = lambda v: "-" if v is None else (f"{v:.3f}" if isinstance(v, float) else str(v))
    for name, m in rows.items():
        lines.append(f"| {name} | " + " | ".join(fmt(m.get(c)) for c in COLUMNS) + " |")
    (out / "summary.md").write_text("\n".join(lines) + "\n")
    log("\n".join(lines))
    return rows


if __name__ == "__main__":
    kv = parse_kv(sys.argv[1:])
    models = kv.pop("models", ",".join(MODELS))
    run(models=[m for m in str(models).split(",") if m], **kv)
