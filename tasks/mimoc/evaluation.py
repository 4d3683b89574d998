"""Evaluation of mimoc trainings from their files: finding each run's files, time to threshold, the
result summaries and tables. No simulation here: the rollouts that give the numbers (snapshot
curves, the comparison of controllers) are the caller's.

A run's files, named by its tag: ``{tag}_summary.json`` (iterations, wall time, device, final
deterministic evaluation in the training env), ``{tag}_metrics.jsonl`` (one JSON row per
iteration: ``iteration``, ``wall_time_s``, ``vel_rms_error_mps``, ``mean_episode_length``, ...),
``{tag}_policy.onnx`` and ``{tag}_snapshots.pt`` (actor snapshots).
"""

from __future__ import annotations

import json
from pathlib import Path

THRESHOLD = 0.1
"""Planar-velocity RMS error (m/s) a policy must get under."""

RUNS = {  # tag: (robot, task, variant)
    "go1": ("go1", "mimoc-go1", "torque_term"),
    "go1_no_torque": ("go1", "mimoc-go1-no_torque", "no_torque_term"),
    "mini_cheetah": ("mini_cheetah", "mimoc-mini_cheetah", "torque_term"),
    "go1_term": ("go1", "mimoc-go1", "torque_term_per_term_widths"),
}
EQUAL_ITERATIONS = "mimoc_torque_term_at_equal_iterations"


def read_metrics(path: Path) -> list[dict]:
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def holding(folders: list[Path], name: str) -> Path | None:
    """The first of ``folders`` that holds the file ``name``."""
    return next((f for f in folders if (f / name).is_file()), None)


def run_folders(folders: list[Path], tags: list[str]) -> dict[str, Path]:
    """{tag: the first folder holding ``{tag}_summary.json``} for the tags found; a ``ValueError``
    when none is (evaluating nothing would replace committed tables with empty ones)."""
    found = {t: d for t in tags if (d := holding(folders, f"{t}_summary.json")) is not None}
    if not found:
        named = ", ".join(str(r) for r in folders)
        states = "; ".join(f"{r}: {'not a folder' if not r.is_dir() else 'nothing to evaluate'}" for r in folders)
        raise ValueError(f"--results: no {{tag}}_summary.json for any of --tags {','.join(tags)} in {named} "
                         f"({states}); nothing written")
    return found


def metrics_of(results: dict, folders: list[Path], source: Path) -> dict[str, list[dict]]:
    """{tag: per-iteration rows} of every run in ``results["training"]``, each from the first of
    ``folders`` that holds it; a ``ValueError`` naming the runs that none holds."""
    found = {tag: holding(folders, f"{tag}_metrics.jsonl") for tag in results["training"]}
    if missing := [tag for tag, d in found.items() if d is None]:
        named = ", ".join(str(r) for r in folders)
        raise ValueError(f"--results: no {', '.join(t + '_metrics.jsonl' for t in missing)} in {named} "
                         f"({source} has these runs); name every run's folder")
    return {tag: read_metrics(d / f"{tag}_metrics.jsonl") for tag, d in found.items()}


def first_below(rows: list[dict], key: str, threshold: float = THRESHOLD) -> dict | None:
    for r in rows:
        if r[key] is not None and r[key] < threshold:
            return r
    return None


def training_record(tag: str, summary: dict, rows: list[dict], curve: list[dict]) -> dict:
    """What ``results["training"][tag]`` holds: time to threshold from the snapshot ``curve``
    (rows with ``iteration``, ``wall_time_s``, ``vel_rms_error_mps``), the training metric's own
    first crossing from ``rows``, and the run's totals from ``summary``."""
    robot, task, variant = RUNS[tag]
    hit = first_below(curve, "vel_rms_error_mps")
    train_hit = first_below(rows, "vel_rms_error_mps")
    return {
        "robot": robot, "variant": variant, "task": task, "gpu": summary.get("gpu", ""), "num_envs": summary["num_envs"],
        "iterations_total": summary["iterations"], "wall_time_total_s": summary["wall_time_s"],
        "iterations": hit["iteration"] + 1 if hit else None,
        "wall_time_s": hit["wall_time_s"] if hit else None,
        "vel_rms_error_mps": curve[-1]["vel_rms_error_mps"],
        "reached_threshold": hit is not None,
        "training_metric_first_below": {"iteration": train_hit["iteration"] + 1, "wall_time_s": train_hit["wall_time_s"]}
        if train_hit else None,
        "final_training_metric_vel_rms_mps": rows[-1]["vel_rms_error_mps"],
        "final_eval_in_training_env": summary.get("final_eval_deterministic"),
        "env_steps_per_s": summary.get("env_steps_per_s"),
        "snapshot_curve": curve,
    }


def summarize(out: dict, tags: list[str], note: str = "") -> None:
    """Add ``per_robot``, ``ablation_torque_term`` and ``mpc_comparison`` to ``out`` (which holds
    ``training`` and ``comparison``): the same numbers under keys that say what they are."""
    out["per_robot"] = {}
    for r in out["training"].values():
        out["per_robot"].setdefault(r["robot"], {})[r["variant"]] = {
            k: r[k] for k in ("iterations", "wall_time_s", "vel_rms_error_mps", "reached_threshold", "iterations_total",
                              "wall_time_total_s", "gpu", "num_envs")}
    for tag, (robot, _task, variant) in RUNS.items():
        if tag not in tags:
            out["per_robot"].setdefault(robot, {})[variant] = {
                "iterations": None, "wall_time_s": None, "vel_rms_error_mps": None, "reached_threshold": None,
                "status": f"not trained here{': ' + note if note else ''}"}
    go1 = out["comparison"].get("go1", {})
    out["ablation_torque_term"] = {
        sname: {variant: {"vel_rms_error_mps": c["no_push"]["vel_rms_error_mps"],
                          "vel_rms_error_under_pushes_mps": c["push"]["vel_rms_error_mps"],
                          "falls_under_pushes_per_min": c["push"]["falls_per_min"],
                          "torque_rate_rms_Nm_per_s": c["no_push"]["torque_rate_rms_Nm_per_s"],
                          "torque_rms_Nm": c["no_push"]["torque_rms_Nm"],
                          "grf_z_peak_N": c["no_push"]["grf_z_peak_N"]}
                for variant, c in ctrls.items() if variant in ("mimoc_torque_term", "mimoc_no_torque_term", EQUAL_ITERATIONS)}
        for sname, ctrls in go1.items()}
    out["mpc_comparison"] = {
        robot: {sname: {name: {"vel_rms_error_mps": c["no_push"]["vel_rms_error_mps"],
                               "falls_under_pushes_per_min": c["push"]["falls_per_min"],
                               "torque_rate_rms_Nm_per_s": c["no_push"]["torque_rate_rms_Nm_per_s"]}
                        for name, c in ctrls.items() if name in ("mimoc_torque_term", "mpc")}
                for sname, ctrls in comp.items()}
        for robot, comp in out["comparison"].items()}


def fmt(v, nd=3):
    return "-" if v is None else (f"{v:.{nd}f}" if isinstance(v, float) else str(v))


def tables(out: dict) -> str:
    """The Markdown tables of ``out``: time to threshold per run, then every controller's rollouts."""
    lines = [f"Source: {out['source']} ({out['label']})", "",
             "| run | GPU | envs | iterations to < 0.1 m/s | wall time to < 0.1 m/s | final vel RMS (MuJoCo C) | training-metric first < 0.1 | total iterations / s |",
             "|---|---|---|---|---|---|---|---|"]
    for tag, r in out["training"].items():
        tm = r["training_metric_first_below"]
        lines.append(f"| {tag} | {r['gpu']} | {r['num_envs']} | {fmt(r['iterations'])} | {fmt(r['wall_time_s'], 1)} | "
                     f"{fmt(r['vel_rms_error_mps'])} | {'-' if not tm else str(tm['iteration']) + ' it, ' + fmt(tm['wall_time_s'], 1) + ' s'} | "
                     f"{r['iterations_total']} / {fmt(r['wall_time_total_s'], 1)} |")
    lines += ["", "| robot | setting | controller | vel RMS m/s | yaw RMS rad/s | falls (pushes) / min | vel RMS under pushes | torque RMS N·m | torque rate RMS N·m/s | peak GRF N |",
              "|---|---|---|---|---|---|---|---|---|---|"]
    for robot, comp in out["comparison"].items():
        for sname, ctrls in comp.items():
            for cname, runs in ctrls.items():
                n, p = runs["no_push"], runs["push"]
                lines.append(f"| {robot} | {sname} | {cname} | {fmt(n['vel_rms_error_mps'])} | {fmt(n['yaw_rate_rms_error_radps'])} | "
                             f"{p['falls']} ({fmt(p['falls_per_min'], 2)}) | {fmt(p['vel_rms_error_mps'])} | {fmt(n['torque_rms_Nm'], 2)} | "
                             f"{fmt(n['torque_rate_rms_Nm_per_s'], 0)} | {fmt(float(max(n['grf_z_peak_N'])), 0)} |")
    for robot, m in out.get("ablation_equal_iterations", {}).items():
        lines += ["", f"{robot}: `{EQUAL_ITERATIONS}` is run `{m['run']}` at its snapshot of iteration {m['iterations']} "
                  f"({fmt(m['wall_time_s'], 1)} s of its training), to match the no-torque run's {m['no_torque_iterations']} "
                  "iterations: the ablation at equal samples."]
    return "\n".join(lines) + "\n"
