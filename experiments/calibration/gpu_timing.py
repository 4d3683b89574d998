"""GPU timing of the calibrator, for ``gpu_run.sh``: one case end to end, results written flat into a folder.

    python3 experiments/calibration/gpu_timing.py --out DIR [--case coulomb_friction] [--duration 60]
        [--device cuda] [--tag timing]

Generates the case's fit and holdout recordings (``tools.calibrate.synth``, plain MuJoCo on the CPU;
not timed), then times ``tools.calibrate`` end to end on them (the benchmark's ``run_case``: the CLI's
code path) and writes ``DIR/<tag>_<case>.json`` (the benchmark's case record plus the device, its name,
the generation time and the provenance) and the calibrator's ``diagnosis.json`` / ``report.md`` as
``DIR/<tag>_<case>_diagnosis.json`` / ``..._report.md``. Everything goes flat into ``DIR``. With
``--warmup`` a tiny replay first compiles the MuJoCo Warp kernels (``warmup_seconds``), so that
``seconds`` is the calibrator itself, as on a machine that has run it before.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1]))
sys.path.insert(0, str(HERE))


def warmup(recording: Path, device: str) -> float:
    """Seconds to build and run one tiny replay on ``device``: Warp compiles (or loads from its
    cache) the MuJoCo Warp kernels here, so the timed run that follows measures the calibrator, not
    a cold kernel cache."""
    from legged_lab.io import read_recording
    from tools.calibrate import effects as fx
    from tools.calibrate.replay import Replayer, Segment, prepare_trial
    from tools.calibrate.robot import load_robot

    t = time.perf_counter()
    rec = read_recording(recording)
    robot = load_robot(rec.robot)
    tr = prepare_trial(rec)
    rp = Replayer(robot, rec.setup, [tr], rec.base_pos, rec.base_quat, device, chunk=4, seg_len=20)
    rp.run([(fx.nominal_params(rp.mj_model, robot, rp.dadr), Segment(0, 0, 20))])
    return time.perf_counter() - t


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", required=True)
    ap.add_argument("--case", default="coulomb_friction")
    ap.add_argument("--duration", type=float, default=60.0, help="s per fit (and holdout) recording")
    ap.add_argument("--device", default="cuda")
    ap.add_argument("--tag", default="timing")
    ap.add_argument("--warmup", action="store_true", help="compile the kernels in a tiny replay first (timed apart)")
    args = ap.parse_args()
    import run_benchmark as rb
    import torch

    from tools.calibrate.synth.cases import get_case
    from tools.calibrate.synth.generate import generate_case

    torch.set_grad_enabled(False)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    if args.device.startswith("cuda") and not torch.cuda.is_available():
        raise SystemExit("gpu_timing: --device cuda but torch sees no CUDA device")
    t0 = time.perf_counter()
    data = HERE / "data" / f"{args.case}_{int(args.duration)}s"
    if not (data / "truth.json").exists():
        generate_case(get_case(args.case), data, duration_s=args.duration)
    gen_s = time.perf_counter() - t0
    warm_s = warmup(data / "fit.mcap", args.device) if args.warmup else None
    name = f"{args.tag}_{args.case}" if args.tag else args.case
    # written before the timed run, so that a run cut short still tells where its time went
    (out / f"{name}_progress.json").write_text(json.dumps(
        {"case": args.case, "device": args.device, "generate_seconds": gen_s, "warmup_seconds": warm_s}))
    tag = f"_{args.tag}" if args.tag else ""
    r = rb.run_case(args.case, args.duration, args.device, 0, tag=tag)
    r["generate_seconds"] = gen_s
    r["warmup_seconds"] = warm_s
    r["device_name"] = torch.cuda.get_device_name(0) if args.device.startswith("cuda") else "cpu"
    r["torch"] = torch.__version__
    r["provenance"] = rb.provenance(args.device)
    (out / f"{name}.json").write_text(json.dumps(r, indent=2))
    run_dir = HERE / "runs" / f"{args.case}{tag}"
    for f in ("diagnosis.json", "report.md"):
        if (run_dir / f).exists():
            shutil.copy(run_dir / f, out / f"{name}_{f}")
    print(f"{name}: {r['seconds']:.1f} s on {r['device_name']} (generation {gen_s:.1f} s, warm-up "
          f"{warm_s if warm_s is None else round(warm_s, 1)} s), identified={r['identified']}", flush=True)


if __name__ == "__main__":
    main()
