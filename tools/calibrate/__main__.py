"""python -m tools.calibrate RECORDING.mcap [...] --out DIR [--holdout ...] [--robot NAME]
[--device cuda|cpu] [--seed N]  (contract: docs/formats/calibration.md)."""

from __future__ import annotations

import argparse
import sys
import time


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m tools.calibrate", description="Sim-to-real calibrator.")
    ap.add_argument("recordings", nargs="+", help="fit recordings (MCAP, docs/formats/recording.md)")
    ap.add_argument("--out", required=True, help="output folder")
    ap.add_argument("--holdout", nargs="+", default=None, help="holdout recordings (default: last 25%% of each)")
    ap.add_argument("--robot", default=None, help="robot asset name (overrides the recordings' metadata)")
    ap.add_argument("--device", default="cpu", help="cpu, cuda or cuda:N")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--quiet", action="store_true", help="no progress lines")
    args = ap.parse_args(argv)

    t0 = time.perf_counter()

    def log(msg):
        if not args.quiet:
            print(f"[calibrate {time.perf_counter() - t0:6.1f}s] {msg}", file=sys.stderr, flush=True)

    try:
        import torch

        from legged_lab.sim.simulation import resolve_device

        from .diagnose import InputError, Options, calibrate
        from .io import check_out_dir, write_outputs

        try:
            device = resolve_device(args.device)
        except ValueError as e:  # worded for key=value command lines: say it in this one's flags
            raise InputError(str(e).replace("device:", "--device:").replace("device=cpu", "--device cpu")) from None
        check_out_dir(args.out, InputError)  # before the minutes of fitting
        if device == "cpu":
            torch.set_num_threads(max(1, torch.get_num_threads()))
        result = calibrate(args.recordings, args.holdout, args.robot, Options(seed=args.seed, device=device), log)
        paths = write_outputs(result, args.out)
    except InputError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    for p in paths.values():
        log(f"wrote {p}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
