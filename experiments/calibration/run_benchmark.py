"""Synthetic benchmark of the calibrator (tools.calibrate) on tools.calibrate.synth cases.

    python experiments/calibration/run_benchmark.py [--device cpu|cuda] [--duration S] [--cases A B ...]
        [--timing]   # also time one 60 s @ 500 Hz recording end to end

For each case: generate the fit and holdout recordings (cached under data/), run the calibrator
end to end through its Python API (the same code path as the CLI, outputs in runs/<case>/), score
effect type + joints and parameter error (within 20 %), and record the holdout gap before/after.
Per-case results go to cases/<case>.json; results.json and results.md aggregate every case file
present, so cases can be run in several invocations.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1]))

from tools.calibrate.diagnose import round_floats  # noqa: E402

DEFAULT_CASES = ["null", "null_noiseless", "null_floor", "coulomb_friction", "viscous_damping", "armature",
                 "backlash", "encoder_offset", "motor_strength", "torque_speed_limit", "actuator_latency",
                 "pd_gain_scale", "payload", "foot_friction", "concealed_small_friction",
                 "concealed_latency_one_joint", "concealed_holdout_excitation", "concealed_time_offset",
                 "concealed_small_backlash", "concealed_encoder_offset_stand", "compound_offset_strength"]


def _flat(typ, params):
    """name -> value (floats or vectors) of an effect's params."""
    out = {}
    for k, v in params.items():
        if isinstance(v, dict):
            for kk, vv in v.items():
                out[f"{k}.{kk}"] = vv
        else:
            out[k] = v
    return out


def score(truth: list[dict], verdict: list[dict]) -> dict:
    tt = {e["type"]: e for e in truth}
    vt = {e["type"]: e for e in verdict}
    type_ok = set(tt) == set(vt)
    joints_ok = type_ok and all(sorted(tt[t]["joints"]) == sorted(vt[t]["joints"]) for t in tt)
    errs = {}
    if type_ok:
        for t in tt:
            a, b = _flat(t, tt[t]["params"]), _flat(t, vt[t]["params"])
            for k, v in a.items():
                if k not in b:
                    errs[f"{t}.{k}"] = None
                    continue
                x, y = np.atleast_1d(np.asarray(v, float)), np.atleast_1d(np.asarray(b[k], float))
                errs[f"{t}.{k}"] = float(np.linalg.norm(y - x) / max(np.linalg.norm(x), 1e-12))
    max_err = max([e for e in errs.values() if e is not None], default=0.0) if errs else (0.0 if not truth else None)
    if any(e is None for e in errs.values()):
        max_err = None
    return {"type_ok": type_ok, "joints_ok": joints_ok, "param_rel_error": errs, "max_param_rel_error": max_err,
            "params_within_20pct": bool(joints_ok and max_err is not None and max_err <= 0.2),
            "identified": bool(joints_ok and (not truth or (max_err is not None and max_err <= 0.2)))}


def run_case(name: str, duration: float, device: str, seed: int, tag: str = "") -> dict:
    from tools.calibrate.diagnose import Options, calibrate
    from tools.calibrate.io import write_outputs
    from tools.calibrate.synth.cases import get_case
    from tools.calibrate.synth.generate import generate_case

    case = get_case(name)
    data = HERE / "data" / f"{name}_{int(duration)}s"
    if not (data / "truth.json").exists():
        generate_case(case, data, duration_s=duration)
    truth = json.loads((data / "truth.json").read_text())["truth"]
    t0 = time.perf_counter()
    res = calibrate([str(data / "fit.mcap")], [str(data / "holdout.mcap")], None,
                    Options(seed=seed, device=device), log=lambda m: print(f"  [{name} {time.perf_counter() - t0:6.1f}s] {m}", flush=True))
    write_outputs(res, HERE / "runs" / f"{name}{tag}")
    sec = time.perf_counter() - t0
    d = res.diagnosis
    verdict = [{k: e[k] for k in ("type", "joints", "params")} for e in d["effects"]]
    s = score(truth, verdict)
    before, after = d["metric"]["nominal"]["holdout"], d["metric"]["calibrated"]["holdout"]
    return {"case": name, "setup": case.setup, "duration_s": duration, "truth": truth, "verdict": verdict,
            **s, "holdout_gap_before": before, "holdout_gap_after": after,
            "holdout_gap_reduction": (1 - after / before) if before > 0 else 0.0,
            "noise_floor": d["metric"]["noise_floor"],
            "rejected": [{k: r.get(k) for k in ("type", "joints", "holdout_improvement")} for r in d["rejected"]],
            "seconds": sec, "device": device}


def aggregate(device_timing: dict | None = None):
    rows = [json.loads(p.read_text()) for p in sorted((HERE / "cases").glob("*.json"))]
    order = {n: i for i, n in enumerate(DEFAULT_CASES)}
    rows.sort(key=lambda r: order.get(r["case"], 99))
    prev = json.loads((HERE / "results.json").read_text()) if (HERE / "results.json").exists() else {}
    timing = prev.get("timing", {})
    if device_timing:
        timing.update(device_timing)
    out = {
        "cases": len(rows),
        "identified": sum(r["identified"] for r in rows),
        "non_null_halved": sum(1 for r in rows if r["truth"] and r["holdout_gap_reduction"] >= 0.5),
        "non_null": sum(1 for r in rows if r["truth"]),
        "cpu_seconds_60s_recording": timing.get("cpu"),
        "gpu_seconds_60s_recording": timing.get("cuda"),
        "timing": timing,
        "results": rows,
    }
    (HERE / "results.json").write_text(json.dumps(out, indent=2))
    L = ["# Calibrator benchmark", "",
         f"{out['identified']} of {out['cases']} cases identified (type, joints and every parameter within 20 %); "
         f"{out['non_null_halved']} of {out['non_null']} non-null cases halve the holdout gap. "
         f"60 s @ 500 Hz recording end to end: CPU {timing.get('cpu')} s, GPU {timing.get('cuda')} s.", "",
         "| case | setup | truth | verdict | max param error | identified | holdout gap before | after | reduction | s |",
         "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        fmt = lambda es: "; ".join(f"{e['type']} {','.join(j.replace('_joint', '') for j in e['joints']) or 'all'} "
                                   f"{json.dumps(round_floats(e['params'], 3))}" for e in es) or "none"
        err = r["max_param_rel_error"]
        L.append(f"| {r['case']} | {r['setup']} | {fmt(r['truth'])} | {fmt(r['verdict'])} | "
                 f"{'-' if err is None else f'{err:.1%}'} | {'yes' if r['identified'] else 'NO'} | "
                 f"{r['holdout_gap_before']:.3f} | {r['holdout_gap_after']:.3f} | {r['holdout_gap_reduction']:.0%} | {r['seconds']:.0f} |")
    L += ["", "Gap: aligned excess RMS error in sensor-noise units (see tools/calibrate/metrics.py); recordings "
          f"of {rows[0]['duration_s'] if rows else '?'} s fit + the same holdout, device {rows[0]['device'] if rows else '?'}.",
          "Wall seconds per case (and the 60 s timing run) were measured on the 2-core CPU while three "
          "benchmark processes (one torch thread each) and other users' jobs shared it, so they are upper bounds "
          "for a machine running one."]
    if timing.get("cuda") is not None:
        L.append(f"GPU: the 60 s recording ({timing.get('cuda_case')}) end to end on {timing.get('cuda_device')} in "
                 f"{timing['cuda']} s (identified: {timing.get('cuda_identified')}), after a "
                 f"{timing.get('cuda_warmup_seconds') or 0:.1f} s one-off compile of the MuJoCo Warp kernels on the fresh "
                 f"machine (Warp caches them on disk, so later runs skip it; gpu_run.sh, "
                 f"{timing.get('cuda_results_dir', 'gpu_results')}/).")
    (HERE / "results.md").write_text("\n".join(L) + "\n")
    return out




def fold_gpu(folder: Path) -> dict:
    """The ``timing`` entries of a ``gpu_run.sh`` output folder (``timing_<case>.json``)."""
    files = sorted(folder.glob("timing_*.json"))
    files = [f for f in files if not f.name.endswith(("_diagnosis.json", "_progress.json"))]
    if not files:
        raise SystemExit(f"--fold-gpu: no timing_<case>.json in {folder}")
    r = json.loads(files[0].read_text())
    return {"cuda": round(r["seconds"], 1), "cuda_case": r["case"], "cuda_identified": r["identified"],
            "cuda_device": r.get("device_name"), "cuda_warmup_seconds": r.get("warmup_seconds"),
            "cuda_duration_s": r["duration_s"], "cuda_results_dir": folder.name}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--duration", type=float, default=30.0, help="s per fit (and holdout) recording")
    ap.add_argument("--cases", nargs="*", default=None)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--timing", action="store_true", help="time one 60 s @ 500 Hz recording end to end")
    ap.add_argument("--timing-case", default="coulomb_friction")
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--fold-gpu", metavar="DIR", default=None,
                    help="fold the GPU timing of gpu_run.sh (DIR/timing_*.json) into results.json/md and exit")
    args = ap.parse_args()
    if args.fold_gpu:
        out = aggregate(fold_gpu(Path(args.fold_gpu)))
        print(f"gpu_seconds_60s_recording = {out['gpu_seconds_60s_recording']}")
        return
    import torch

    torch.set_grad_enabled(False)
    if args.threads:
        torch.set_num_threads(args.threads)
    device = "cuda" if args.device.startswith("cuda") else "cpu"
    (HERE / "cases").mkdir(exist_ok=True)
    for name in args.cases if args.cases is not None else DEFAULT_CASES:
        r = run_case(name, args.duration, args.device, args.seed)
        (HERE / "cases" / f"{name}.json").write_text(json.dumps(r, indent=2))
        print(f"{name}: identified={r['identified']} verdict={r['verdict']} gap {r['holdout_gap_before']:.3f} -> "
              f"{r['holdout_gap_after']:.3f} ({r['seconds']:.0f} s)", flush=True)
        aggregate()
    timing = None
    if args.timing:
        r = run_case(args.timing_case, 60.0, args.device, args.seed, tag="_60s")
        timing = {device: round(r["seconds"], 1), f"{device}_case": args.timing_case,
                  f"{device}_identified": r["identified"]}
        print(f"timing 60 s recording on {device}: {r['seconds']:.1f} s", flush=True)
    out = aggregate(timing)
    print(f"identified {out['identified']} / {out['cases']}")


if __name__ == "__main__":
    main()
