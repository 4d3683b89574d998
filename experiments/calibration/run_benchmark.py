"""Synthetic benchmark of the calibrator (tools.calibrate) on tools.calibrate.synth cases.

    python experiments/calibration/run_benchmark.py [--device cpu|cuda] [--duration S] [--cases A B ...]
        [--threads N] [--timing]   # --timing: also time one 60 s @ 500 Hz recording end to end
    python experiments/calibration/run_benchmark.py --table          # results.json as a Markdown table
    python experiments/calibration/run_benchmark.py --fold-gpu DIR   # gpu_run.sh's output into results.json

For each case: generate the fit and holdout recordings (cached under data/), run the calibrator
end to end through its Python API (the same code path as the CLI, outputs in runs/<case>/), score
effect type + joints and parameter error (within 20 %), and record the holdout gap before/after.
Each case row is written to cases/<case>.json (scratch, so that several processes can run cases at
once) and merged into results.json, the one tracked result: a new row replaces the case's old one,
and every row carries its provenance (commit, device, command, date).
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
                 "concealed_small_backlash", "concealed_encoder_offset_stand", "compound_offset_strength",
                 "open_quadratic_drag", "open_cable_spring", "open_cogging", "open_load_friction",
                 "compound_friction_drag", "compound_knees_strength_damping"]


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


# Concealed physics of the oracle -> the discovered type and params that state the same law.
AS_DISCOVERED = {
    "velocity_squared_drag": ("quadratic_drag", lambda p: {"quadratic_drag_Nms2_per_rad2": -p["drag"]}),
    "cable_spring": ("joint_spring", lambda p: {"stiffness_Nm_per_rad": -p["stiffness"],
                                                "position_reference_rad": p["rest_angle"]}),
    "load_friction": ("load_dependent_friction", lambda p: {"load_friction_1": -p["coefficient"]}),
}


def as_discovered(truth: list[dict]) -> list[dict]:
    """The truth with each concealed effect written as the discovered effect of the same law (a
    concealed law outside the basis, cogging, stays as it is and can only be located)."""
    out = []
    for e in truth:
        if e["type"] in AS_DISCOVERED:
            typ, law = AS_DISCOVERED[e["type"]]
            e = {"type": typ, "joints": e["joints"], "params": {j: law(p) for j, p in e["params"].items()}}
        out.append(e)
    return out


def score_open_world(truth: list[dict], d: dict) -> dict:
    """Physics outside the table (one joint): *located* when the worst row the library leaves
    unexplained is on the truth's joint and no effect is claimed on another joint; *modeled* when,
    besides, the holdout gap is halved with effects on that joint alone."""
    (joint,) = {j for e in truth for j in e["joints"]}
    rows = d.get("unexplained_by_library") or []
    claimed = {j for e in d["effects"] for j in (e["joints"] or ["(all)"])}
    located = bool(rows) and rows[0]["joint"] == joint and claimed <= {joint}
    before, after = d["metric"]["nominal"]["holdout"], d["metric"]["calibrated"]["holdout"]
    modeled = located and claimed == {joint} and after <= 0.5 * before
    return {"located": located, "modeled": modeled, "law_identified": False, "identified": modeled,
            "discovered": [e for e in d["effects"] if e.get("discovered")]}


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
    s = score(as_discovered(truth), verdict)
    if name.startswith("open_"):  # one concealed physics on one joint
        s.update(score_open_world(truth, d), law_identified=s["identified"])
    before, after = d["metric"]["nominal"]["holdout"], d["metric"]["calibrated"]["holdout"]
    return {"case": name, "setup": case.setup, "duration_s": duration, "truth": truth, "verdict": verdict,
            **s, "holdout_gap_before": before, "holdout_gap_after": after,
            "holdout_gap_reduction": (1 - after / before) if before > 0 else 0.0,
            "noise_floor": d["metric"]["noise_floor"],
            "rejected": [{k: r.get(k) for k in ("type", "joints", "holdout_improvement")} for r in d["rejected"]],
            "seconds": sec, "device": device}


def provenance(device: str) -> dict:
    """Commit (with ``+dirty`` for uncommitted changes), device, command and UTC date of this run."""
    import datetime
    import platform
    import subprocess

    def git(*a):
        r = subprocess.run(["git", *a], cwd=HERE, capture_output=True, text=True)
        return r.stdout.strip() if r.returncode == 0 else None

    commit = git("rev-parse", "HEAD")
    if commit and git("status", "--porcelain", "--untracked-files=no"):
        commit += "+dirty"
    if device.startswith("cuda"):
        import torch

        dev = f"{torch.cuda.get_device_name(0)}, torch {torch.__version__}"
    else:
        import os

        dev = f"cpu: {platform.processor() or platform.machine()}, {os.cpu_count()} cores"
    return {"commit": commit, "device": dev, "command": "python " + " ".join(sys.argv),
            "date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")}


def aggregate(device_timing: dict | None = None, gpu_cases: list[dict] | None = None) -> dict:
    """Merge the case rows in cases/ (and a new timing) into results.json; returns its content."""
    prev = json.loads((HERE / "results.json").read_text()) if (HERE / "results.json").exists() else {}
    rows = {r["case"]: r for r in prev.get("results", [])}
    rows.update({r["case"]: r for r in (json.loads(p.read_text()) for p in sorted((HERE / "cases").glob("*.json")))})
    order = {n: i for i, n in enumerate(DEFAULT_CASES)}
    rows = sorted(rows.values(), key=lambda r: order.get(r["case"], 99))
    timing = prev.get("timing", {})
    if device_timing:
        timing.update(device_timing)
    out = {
        "experiment": "calibrator benchmark: tools.calibrate on the synthetic cases of tools.calibrate.synth",
        "cases": len(rows),
        "identified": sum(r["identified"] for r in rows),
        "non_null_halved": sum(1 for r in rows if r["truth"] and r["holdout_gap_reduction"] >= 0.5),
        "non_null": sum(1 for r in rows if r["truth"]),
        "open_world_located": _count(rows, "open_", "located"),
        "open_world_modeled": _count(rows, "open_", "modeled"),
        "compound_identified": _count(rows, "compound_", "identified"),
        "null_false_positives": [sum(1 for r in rows if r["case"].startswith("null") and r["verdict"]),
                                 sum(1 for r in rows if r["case"].startswith("null"))],
        "cpu_seconds_60s_recording": timing.get("cpu"),
        "gpu_seconds_60s_recording": timing.get("cuda"),
        "timing": timing,
        "gpu_cases": gpu_cases if gpu_cases is not None else prev.get("gpu_cases", []),
        "results": rows,
    }
    (HERE / "results.json").write_text(json.dumps(out, indent=2) + "\n")
    return out


def _count(rows: list[dict], prefix: str, key: str) -> list[int]:
    """[passed, total] of ``key`` over the rows whose case name starts with ``prefix``."""
    sel = [r for r in rows if r["case"].startswith(prefix)]
    return [sum(bool(r.get(key)) for r in sel), len(sel)]


def table(out: dict) -> str:
    """The results as the Markdown table of the README."""
    fmt = lambda es: "; ".join(f"{e['type']} {','.join(j.replace('_joint', '') for j in e['joints']) or 'all'} "
                               f"{json.dumps(round_floats(e['params'], 3))}" for e in es) or "none"
    L = ["| case | setup | truth | verdict | max param error | identified | holdout gap before | after | reduction | s |",
         "|---|---|---|---|---|---|---|---|---|---|"]
    for r in out["results"]:
        err = r["max_param_rel_error"]
        L.append(f"| {r['case']} | {r['setup']} | {fmt(r['truth'])} | {fmt(r['verdict'])} | "
                 f"{'-' if err is None else f'{err:.1%}'} | {'yes' if r['identified'] else 'NO'} | "
                 f"{r['holdout_gap_before']:.3f} | {r['holdout_gap_after']:.3f} | {r['holdout_gap_reduction']:.0%} | {r['seconds']:.0f} |")
    return "\n".join(L)


def fold_gpu(folder: Path) -> tuple[dict, list[dict]]:
    """The ``timing`` entries and the extra cases of a ``gpu_run.sh`` output folder
    (``timing_<case>.json``, ``case_<case>.json``), each with the provenance gpu_timing.py wrote."""
    pick = lambda pattern: [f for f in sorted(folder.glob(pattern))
                            if not f.name.endswith(("_diagnosis.json", "_progress.json"))]
    files = pick("timing_*.json")
    if not files:
        raise SystemExit(f"--fold-gpu: no timing_<case>.json in {folder}")
    r = json.loads(files[0].read_text())
    timing = {"cuda": round(r["seconds"], 1), "cuda_case": r["case"], "cuda_identified": r["identified"],
              "cuda_device": r.get("device_name"), "cuda_warmup_seconds": r.get("warmup_seconds"),
              "cuda_duration_s": r["duration_s"], "cuda_provenance": r.get("provenance")}
    keys = ("case", "duration_s", "verdict", "identified", "holdout_gap_before", "holdout_gap_after", "seconds",
            "device_name", "provenance")
    cases = [{k: c.get(k) for k in keys} for c in (json.loads(f.read_text()) for f in pick("case_*.json"))]
    return timing, cases


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--duration", type=float, default=30.0, help="s per fit (and holdout) recording")
    ap.add_argument("--cases", nargs="*", default=None)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--timing", action="store_true", help="time one 60 s @ 500 Hz recording end to end")
    ap.add_argument("--timing-case", default="coulomb_friction")
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--table", action="store_true", help="print results.json as a Markdown table and exit")
    ap.add_argument("--fold-gpu", metavar="DIR", default=None,
                    help="fold the GPU timing of gpu_run.sh (DIR/timing_*.json, DIR/case_*.json) into results.json and exit")
    args = ap.parse_args()
    if args.table:
        print(table(json.loads((HERE / "results.json").read_text())))
        return
    if args.fold_gpu:
        out = aggregate(*fold_gpu(Path(args.fold_gpu)))
        print(f"gpu_seconds_60s_recording = {out['gpu_seconds_60s_recording']}")
        return
    import torch

    torch.set_grad_enabled(False)
    if args.threads:
        torch.set_num_threads(args.threads)
    device = "cuda" if args.device.startswith("cuda") else "cpu"
    prov = provenance(args.device)
    (HERE / "cases").mkdir(exist_ok=True)
    for name in args.cases if args.cases is not None else DEFAULT_CASES:
        r = run_case(name, args.duration, args.device, args.seed)
        r["provenance"] = prov
        (HERE / "cases" / f"{name}.json").write_text(json.dumps(r, indent=2))
        print(f"{name}: identified={r['identified']} verdict={r['verdict']} gap {r['holdout_gap_before']:.3f} -> "
              f"{r['holdout_gap_after']:.3f} ({r['seconds']:.0f} s)", flush=True)
        aggregate()
    timing = None
    if args.timing:
        r = run_case(args.timing_case, 60.0, args.device, args.seed, tag="_60s")
        timing = {device: round(r["seconds"], 1), f"{device}_case": args.timing_case,
                  f"{device}_identified": r["identified"], f"{device}_provenance": prov}
        print(f"timing 60 s recording on {device}: {r['seconds']:.1f} s", flush=True)
    out = aggregate(timing)
    print(f"identified {out['identified']} / {out['cases']}")


if __name__ == "__main__":
    main()
