"""python -m tools.latent train model=ae|vae|vqvae|cvae|cvae_prior data=PATH[,PATH]|toy out=DIR steps=N [key=value ...]
python -m tools.latent eval ckpt=DIR [data=PATH[,PATH]|toy:SEED] [out=DIR] [K=16] [device=cpu] [key=value ...]
python -m tools.latent toy out=FILE.npz [episodes=24] [len=200] [seed=0]   (SYNTHETIC multi-gait data)

Keys and defaults: tools/latent/config.py. Checkpoint folder: model.pt, config.json, normalization.json,
history.json, tb/ (TensorBoard); train stops rather than replace one that holds a model, unless
overwrite=1. Evaluation writes metrics.json and plots under ckpt/eval (or out=).
"""

from __future__ import annotations

import json
import sys
import time


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if not argv or argv[0] in ("-h", "--help", "help"):
        print(__doc__)
        return 0 if argv else 2
    cmd, rest = argv[0], argv[1:]
    t0 = time.perf_counter()
    log = lambda msg: print(f"[latent {time.perf_counter() - t0:6.1f}s] {msg}", file=sys.stderr, flush=True)
    try:
        from .config import parse_kv

        kv = parse_kv(rest)
        if cmd == "train":
            import os

            from legged_lab.utils.cli_args import refuse_to_replace

            from .config import DEFAULTS
            from .train import train

            refuse_to_replace([os.path.join(str(kv.get("out", DEFAULTS["out"])), "model.pt")], kv)
            kv.pop("overwrite", None)  # a command-line switch, not a model setting
            train(kv, log)
        elif cmd == "eval":
            from .evaluate import evaluate

            if "ckpt" not in kv:
                raise ValueError("eval: ckpt=DIR is required")
            ckpt, data, out = str(kv.pop("ckpt")), kv.pop("data", None), kv.pop("out", None)
            plots = str(kv.pop("plots", True)).lower() not in ("0", "false", "no")
            from .config import DEFAULTS

            unknown = sorted(set(kv) - set(DEFAULTS))
            if unknown:
                raise ValueError(f"eval: unknown keys {unknown}")
            m = evaluate(ckpt, None if data is None else str(data), out, kv, log, plots)
            print(json.dumps(m, indent=1))
        elif cmd == "toy":
            from . import toy

            if "out" not in kv:
                raise ValueError("toy: out=FILE.npz is required")
            from legged_lab.utils.cli_args import number

            p = toy.write(kv["out"], n_episodes=number(kv, "episodes", 24, integer=True, lowest=0),
                          episode_len=number(kv, "len", 200, integer=True, lowest=0),
                          seed=number(kv, "seed", 0, integer=True))
            log(f"wrote SYNTHETIC toy dataset {p}")
        else:
            raise ValueError(f"unknown command {cmd!r}; use train, eval or toy")
    except (ValueError, OSError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
