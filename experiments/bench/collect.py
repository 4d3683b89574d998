"""Fold bench outputs into experiments/bench/results.json.

    python experiments/bench/collect.py [DIR ...] [--commit HASH] [--out experiments/bench/results.json]

Each DIR (default: this folder) holds what ``legged_lab.bench`` wrote (``bench_TASK_N_DEVICE*.json``)
and, from ``gpu_bench.sh mjlab``, ``mjlab_4096_cuda.json`` beside our velocity-go1 row of the same
machine. Bench rows replace the rows of results.json that measure the same thing (device, task,
worlds, step layout, torch.compile, ``env.scene.*`` settings); the others stay. Provenance: the
commit is this checkout's HEAD (the GPU call carried its tree) unless ``--commit`` names another,
the date is each file's (UTC; unpacked results keep the GPU machine's).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1]))  # the checkout's packages, not an installed copy

from tools.bench import bench_row, file_date, git_commit, merge_rows, mjlab_comparison, update_section  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("dirs", nargs="*", type=Path, default=[HERE])
    ap.add_argument("--commit", default=None, help="the commit whose tree ran the bench (default: HEAD)")
    ap.add_argument("--out", type=Path, default=HERE / "results.json")
    a = ap.parse_args(argv)
    commit = a.commit or git_commit(HERE)
    files = [p for d in a.dirs for p in sorted(d.glob("bench_*.json"))]
    if not files:
        print(f"error: no bench_*.json in {', '.join(map(str, a.dirs))}", file=sys.stderr)
        return 2
    rows = [bench_row(json.loads(p.read_text()), commit, file_date(p)) for p in files]
    doc = json.loads(a.out.read_text()) if a.out.exists() else {}
    update_section(a.out, "bench", merge_rows(doc.get("bench", []), rows))
    for d in a.dirs:
        mjlab, ours = d / "mjlab_4096_cuda.json", d / "bench_velocity-go1_4096_cuda.json"
        if mjlab.exists() and ours.exists():
            update_section(a.out, "mjlab", mjlab_comparison(json.loads(mjlab.read_text()), json.loads(ours.read_text()),
                                                            commit, file_date(mjlab)))
    for r in rows:
        print(f"{r['provenance']['device']} {r['task']} {r['num_envs']} {r['step']}/{r['torch_compile']} "
              f"{' '.join(r['settings'])}: ratio {r['overhead_ratio']:.2f}, env {r['env_steps_per_s']:.3g}, "
              f"PPO {r['ppo_env_steps_per_s']:.3g} env-steps/s")
    print(f"-> {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
