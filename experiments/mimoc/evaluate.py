"""Turn GPU trainings' files into results.json, results.md and plots (CPU).

    python experiments/mimoc/evaluate.py --results DIR [DIR ...] --dest DEST [--snapshot-stride 2]

``--results`` takes one or more folders of runs' files (``{tag}_summary.json``, ``_metrics.jsonl``,
``_policy.onnx``, ``_snapshots.pt``; ``gpu_run.sh`` writes them); each run is read from the first
folder that holds it, so runs of different GPU calls are evaluated (or, with ``--plots-only``,
redrawn) together.

1. Time to threshold: every actor snapshot of each run is rolled out deterministically in plain
   C MuJoCo on the training model (``sim2sim.py`` setting ``train``, no pushes) over the command
   schedule of the dataset's range; the first snapshot under 0.1 m/s planar RMS error gives
   ``iterations`` and ``wall_time_s`` (training wall time on the GPU at that snapshot). The
   training-rollout metric's first crossing is reported beside it.
2. Ablation and MPC comparison: the final policies (with / without the torque term) and the MPC
   controller, on the same commands and the same pushes, in the ``train`` and the ``sim2sim``
   settings (different integrator, timestep and actuator model): velocity error, torque
   smoothness, falls under pushes, ground-reaction-force profiles.

Writes ``results.json``, ``results.md`` (the tables) and ``plots/*.png`` under ``--dest``. Reading
the runs' files, the time to threshold, the summaries and the tables are
``tasks.mimoc.evaluation``'s; the rollouts are ``sim2sim``'s.
"""

from __future__ import annotations

import argparse
import functools
import json
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1]))
sys.path.insert(0, str(HERE))

import sim2sim  # noqa: E402

from tasks.mimoc.evaluation import (  # noqa: E402
    EQUAL_ITERATIONS,
    RUNS,
    THRESHOLD,
    metrics_of,
    read_metrics,
    run_folders,
    summarize,
    tables,
    training_record,
)


@functools.lru_cache(maxsize=4)
def load_snapshots(path: Path) -> dict:
    """{iteration: {"wall_time_s", "state"}} of a run (tens of MB: the curve and the ablation share one read)."""
    import torch

    return torch.load(path, map_location="cpu", weights_only=False)["snapshots"]


def snapshot_curve(results: Path, tag: str, task: str, robot: str, duration: float, every: int) -> list[dict]:
    snaps = load_snapshots(results / f"{tag}_snapshots.pt")
    make_for, _ = sim2sim.snapshot_factory(task, next(iter(snaps.values()))["state"])
    its = sorted(snaps)
    chosen = [it for i, it in enumerate(its) if i % every == 0 or it == its[-1]]
    curve = []
    for it in chosen:
        res = sim2sim.evaluate(robot, make_for(snaps[it]["state"]), sim2sim.SETTINGS["train"], duration, 0.0, 3.0, seed=0)
        curve.append({"iteration": it, "wall_time_s": snaps[it]["wall_time_s"], "vel_rms_error_mps": res["vel_rms_error_mps"],
                      "falls": res["falls"]})
        print(f"  {tag} it {it}: {res['vel_rms_error_mps']:.3f} m/s, falls {res['falls']}", flush=True)
    return curve


def equal_iteration_snapshot(run_dirs: dict[str, Path], training: dict, robot: str) -> dict | None:
    """The torque-term run's snapshot at the no-torque run's iteration count, when the two differ.

    The ablation is only fair at equal samples: when the runs got different shares of the GPU (or
    different budgets), their final policies saw different numbers of iterations. Returns None when
    the counts already agree within one snapshot interval or a run or its snapshots are missing.
    """
    by_variant = {r["variant"]: (tag, r) for tag, r in training.items() if r["robot"] == robot}
    if "torque_term" not in by_variant or "no_torque_term" not in by_variant:
        return None
    tag, run = by_variant["torque_term"]
    target = by_variant["no_torque_term"][1]["iterations_total"]
    path = run_dirs[tag] / f"{tag}_snapshots.pt"
    if not path.is_file():
        return None
    snaps = load_snapshots(path)
    nearest = min(snaps, key=lambda it: abs(it + 1 - target))
    if abs(run["iterations_total"] - target) <= abs(nearest + 1 - target) + 1:
        return None
    make_for, _ = sim2sim.snapshot_factory(run["task"], snaps[nearest]["state"])
    return {"factory": make_for(snaps[nearest]["state"]), "run": tag, "iterations": nearest + 1,
            "wall_time_s": snaps[nearest]["wall_time_s"], "no_torque_iterations": target}


def compare(robot: str, factories: dict, duration: float, push: float, seeds: list[int]) -> dict:
    """{setting: {controller: metrics averaged over seeds (falls summed), and per-seed}}."""
    out = {}
    for sname in ("train", "sim2sim"):
        out[sname] = {}
        for cname, factory in factories.items():
            runs = {}
            for label, p in (("no_push", 0.0), ("push", push)):
                rs = [sim2sim.evaluate(robot, factory, sim2sim.SETTINGS[sname], duration, p, 3.0, seed=s) for s in seeds]
                runs[label] = {
                    "vel_rms_error_mps": float(np.sqrt(np.mean([r["vel_rms_error_mps"] ** 2 for r in rs]))),
                    "yaw_rate_rms_error_radps": float(np.sqrt(np.mean([r["yaw_rate_rms_error_radps"] ** 2 for r in rs]))),
                    "falls": int(sum(r["falls"] for r in rs)), "minutes": len(rs) * duration / 60.0,
                    "torque_rms_Nm": float(np.mean([r["torque_rms_Nm"] for r in rs])),
                    "torque_rate_rms_Nm_per_s": float(np.mean([r["torque_rate_rms_Nm_per_s"] for r in rs])),
                    "grf_z_peak_N": np.max([r["grf_z_peak_N"] for r in rs], axis=0).tolist(),
                    "grf_z_profile_N": np.mean([r["grf_z_profile_N"] for r in rs], axis=0).round(2).tolist(),
                    "push_mps": p,
                }
                runs[label]["falls_per_min"] = runs[label]["falls"] / runs[label]["minutes"]
                print(f"  {robot} {sname} {cname} {label}: vel {runs[label]['vel_rms_error_mps']:.3f} m/s, falls "
                      f"{runs[label]['falls']}, torque rate {runs[label]['torque_rate_rms_Nm_per_s']:.0f} N·m/s", flush=True)
            out[sname][cname] = runs
    return out


def save_png(fig, path: Path) -> None:
    """``fig`` as a 64-colour palette PNG: line plots look the same at a quarter of the bytes."""
    import io

    from PIL import Image

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    Image.open(buf).convert("RGB").quantize(colors=64, method=Image.Quantize.MEDIANCUT,
                                            dither=Image.Dither.NONE).save(path, optimize=True)


def plots(dest: Path, results: dict, metrics: dict) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    (dest / "plots").mkdir(parents=True, exist_ok=True)
    written = []
    # By wall time (what the issue asks) and by iteration (equal samples: runs that shared the GPU
    # have longer wall times for the same learning).
    fig, ax = plt.subplots(1, 3, figsize=(16, 4))
    for tag, rows in metrics.items():
        line, = ax[0].plot([r["wall_time_s"] for r in rows], [r["vel_rms_error_mps"] for r in rows],
                           label=f"{tag} (training rollouts)")
        ax[1].plot([r["iteration"] for r in rows], [r["vel_rms_error_mps"] for r in rows], color=line.get_color(),
                   label=f"{tag} (training rollouts)")
        curve = results["training"].get(tag, {}).get("snapshot_curve", [])
        if curve:
            ax[0].plot([c["wall_time_s"] for c in curve], [c["vel_rms_error_mps"] for c in curve], "o--",
                       color=line.get_color(), label=f"{tag} (deterministic, MuJoCo C)")
            ax[1].plot([c["iteration"] + 1 for c in curve], [c["vel_rms_error_mps"] for c in curve], "o--",
                       color=line.get_color(), label=f"{tag} (deterministic, MuJoCo C)")
        ax[2].plot([r["iteration"] for r in rows], [r["mean_episode_length"] or 0 for r in rows], color=line.get_color(),
                   label=tag)
    for a, xlabel in ((ax[0], "training wall time, s (device: see results.json)"), (ax[1], "iteration")):
        a.axhline(THRESHOLD, color="k", lw=0.8, ls=":")
        a.set_xlabel(xlabel)
        a.set_ylabel("planar velocity RMS error, m/s")
        a.set_ylim(0, 0.8)
        a.legend(fontsize=6)
    ax[2].set_xlabel("iteration")
    ax[2].set_ylabel("mean episode length, steps")
    ax[2].legend(fontsize=7)
    fig.tight_layout()
    save_png(fig, dest / "plots" / "training.png")
    written.append("plots/training.png")
    plt.close(fig)
    for robot, comp in results.get("comparison", {}).items():
        for sname, ctrls in comp.items():
            fig, axes = plt.subplots(1, 4, figsize=(14, 3.2), sharey=True)
            for cname, runs in ctrls.items():
                prof = np.array(runs["no_push"]["grf_z_profile_N"])
                x = (np.arange(prof.shape[1]) + 0.5) / prof.shape[1]
                for i in range(prof.shape[0]):
                    axes[i].plot(x, prof[i], label=cname)
            for i, name in enumerate(("FR", "FL", "RR", "RL")):
                axes[i].set_title(f"{robot} {sname}: {name} foot")
                axes[i].set_xlabel("gait phase")
            axes[0].set_ylabel("mean vertical GRF, N")
            axes[0].legend(fontsize=7)
            fig.tight_layout()
            name = f"plots/grf_{robot}_{sname}.png"
            save_png(fig, dest / name)
            written.append(name)
            plt.close(fig)
    return written


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--results", nargs="+", default=[str(HERE / "gpu_results")],
                    help="folders of runs' files; each run is read from the first that holds it")
    ap.add_argument("--dest", default=str(HERE))
    ap.add_argument("--curve-duration", type=float, default=24.0, help="s per snapshot rollout (the axis sweep takes 24 s)")
    ap.add_argument("--snapshot-stride", type=int, default=1, help="evaluate every n-th snapshot")
    ap.add_argument("--duration", type=float, default=30.0, help="s per comparison rollout")
    ap.add_argument("--push", type=float, default=0.5, help="push size, m/s (every 3 s)")
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--tags", default=",".join(RUNS))
    ap.add_argument("--label", default="GPU", help="what the run was (written into results.json)")
    ap.add_argument("--mpc-robots", default="", help="robots to run the MPC comparison for even without a policy")
    ap.add_argument("--note", default="", help="why runs are missing, if any (written for each missing run)")
    ap.add_argument("--plots-only", action="store_true",
                    help="redraw plots/ from --dest's results.json and --results' metrics; no rollouts")
    a = ap.parse_args(argv)
    results_dirs, dest = [Path(r) for r in a.results], Path(a.dest)
    named = ", ".join(str(r) for r in results_dirs)
    if a.plots_only:
        if not (dest / "results.json").is_file():
            print(f"error: --plots-only: {dest / 'results.json'} does not exist (run without --plots-only first, "
                  f"or point --dest at a folder that has one)", file=sys.stderr)
            return 2
        done = json.loads((dest / "results.json").read_text())
        try:
            metrics = metrics_of(done, results_dirs, dest / "results.json")
        except ValueError as e:
            print(f"error: {e}", file=sys.stderr)
            return 2
        print("\n".join(plots(dest, done, metrics)))
        return 0
    try:
        run_dirs = run_folders(results_dirs, a.tags.split(","))
    except ValueError as e:
        if not a.mpc_robots:  # would replace the committed tables with empty ones
            print(f"error: {e}", file=sys.stderr)
            return 2
        run_dirs = {}
    t0 = time.time()
    out: dict = {"threshold_mps": THRESHOLD, "source": named, "label": a.label, "training": {}, "comparison": {},
                 "settings": {k: vars(v) for k, v in sim2sim.SETTINGS.items()},
                 "sim2sim_actuator": {"no_load_scale": sim2sim.NO_LOAD_SCALE, "delay_s": sim2sim.DELAY_S,
                                      "motor_strength": sim2sim.MOTOR_STRENGTH}}
    metrics = {}
    tags = list(run_dirs)
    for tag in tags:
        robot, task, variant = RUNS[tag]
        results_dir = run_dirs[tag]
        summary = json.loads((results_dir / f"{tag}_summary.json").read_text())
        rows = read_metrics(results_dir / f"{tag}_metrics.jsonl")
        metrics[tag] = rows
        print(f"{tag}: {summary['iterations']} iterations in {summary['wall_time_s']} s", flush=True)
        if (results_dir / f"{tag}_snapshots.pt").is_file():
            curve = snapshot_curve(results_dir, tag, task, robot, a.curve_duration, a.snapshot_stride)
        else:  # the snapshots did not come back: the final exported policy only
            print(f"  {tag}: no snapshots; evaluating the final policy only", flush=True)
            res = sim2sim.evaluate(robot, sim2sim.policy_factory(str(results_dir / f"{tag}_policy.onnx"))[0],
                                   sim2sim.SETTINGS["train"], a.curve_duration, 0.0, 3.0, seed=0)
            curve = [{"iteration": summary["iterations"] - 1, "wall_time_s": summary["wall_time_s"],
                      "vel_rms_error_mps": res["vel_rms_error_mps"], "falls": res["falls"], "final_only": True}]
        out["training"][tag] = training_record(tag, summary, rows, curve)
    policies = {tag: run_dirs[tag] / f"{tag}_policy.onnx" for tag in tags}
    for robot in sorted({RUNS[t][0] for t in tags} | {r for r in a.mpc_robots.split(",") if r}):
        factories = {}
        for tag in tags:
            if RUNS[tag][0] == robot:
                factories[f"mimoc_{RUNS[tag][2]}"] = sim2sim.policy_factory(str(policies[tag]))[0]
        matched = equal_iteration_snapshot(run_dirs, out["training"], robot)
        if matched:
            factories[EQUAL_ITERATIONS] = matched["factory"]
            out.setdefault("ablation_equal_iterations", {})[robot] = {k: v for k, v in matched.items() if k != "factory"}
        factories["mpc"] = lambda model, rb, dt: sim2sim.MPCController(model, rb, "trot", dt)
        out["comparison"][robot] = compare(robot, factories, a.duration, a.push, list(range(a.seeds)))
    summarize(out, tags, a.note)
    out["eval_wall_s"] = round(time.time() - t0, 1)
    out["plots"] = plots(dest, out, metrics)
    (dest / "results.json").write_text(json.dumps(out, indent=2))
    (dest / "results.md").write_text(tables(out))
    print(tables(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
