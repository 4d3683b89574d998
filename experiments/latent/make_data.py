"""MIMOC multi-gait motion data for the latent models and the latent-style task (go1: trot, pace, bound).

    python experiments/latent/make_data.py                                  # train: 60 s per gait, seed 0
    python experiments/latent/make_data.py --seed 1 --duration 32 --sweep 0 --skip 2 --split test   # held-out test set

Runs the reference generator CLI (``python -m tools.reference robot=go1 gait=G duration=D``) for each
gait unless its raw dataset already exists under ``--raw``, then resamples the 100 Hz log to the
policy rate of ``latent-style-go1`` (50 Hz: every second step) and keeps only the per-step quantities
that the environment measures too, so a window of the policy's own motion is featurized exactly like
the data. Every seed starts with the same stand and, by default, the same axis sweep (24 s of
identical commands): the held-out set runs without the sweep (``--sweep 0``) and drops its first
stand (``--skip 2``), so that none of its windows repeats a training window (``run_models.py``
counts the ones that do):

    joint_pos (12) rad, joint_vel (12) rad/s, base_lin_vel_b (3) m/s, base_ang_vel_b (3) rad/s,
    projected_gravity (3, unit vector in the base frame), base_pos (3) m (base_height = z),
    foot_contact (4, 0/1, FR FL RR RL), command (3: vx m/s, vy m/s, yaw rate rad/s), episode, gait (str)

Each generator episode is cut into ``--chunk`` s pieces (new ``episode`` ids), so that the
train/validation split by whole episodes has pieces of every gait; windows never cross a piece.
``gait`` is the generator's schedule name. It is an evaluation label only: no model trains on it.

Beside the files, ``provenance.json`` records the commit the generator ran at and whether its code
had uncommitted changes: the reference controller changes between commits (the committed
``data/train`` predates the whole-body inverse-dynamics default), so a dataset names the code that made it.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

import numpy as np

GAITS = ("trot", "pace", "bound")


def projected_gravity(quat_wxyz: np.ndarray) -> np.ndarray:
    """(N, 4) base quaternions (w, x, y, z), world-to-base rotation of (0, 0, -1): (N, 3)."""
    w, x, y, z = quat_wxyz.T
    # Third row of R^T (R = rotation of the quaternion), negated: R^T @ (0, 0, -1).
    gx = 2.0 * (x * z - w * y)
    gy = 2.0 * (y * z + w * x)
    gz = 1.0 - 2.0 * (x * x + y * y)
    return -np.stack([gx, gy, gz], axis=-1)


def convert(raw_npz: Path, gait: str, step: int, chunk_steps: int, skip_steps: int = 0) -> dict[str, np.ndarray]:
    with np.load(raw_npz) as z:
        d = {k: z[k] for k in z.files}
    sl = slice(skip_steps, None, step)
    out = {
        "joint_pos": d["joint_pos"][sl], "joint_vel": d["joint_vel"][sl],
        "base_lin_vel_b": d["base_lin_vel_b"][sl], "base_ang_vel_b": d["base_ang_vel_b"][sl],
        "projected_gravity": projected_gravity(d["base_quat"][sl]), "base_pos": d["base_pos"][sl],
        "foot_contact": d["foot_contact"][sl].astype(np.float32), "command": d["command"][sl],
        "episode": d["episode"][sl],
    }
    # Pieces of chunk_steps inside each generator episode: id = episode * 1000 + piece.
    ep = out["episode"].astype(np.int64)
    start = np.concatenate([[0], np.flatnonzero(ep[1:] != ep[:-1]) + 1])
    first = start[np.searchsorted(start, np.arange(len(ep)), side="right") - 1]
    out["episode"] = ep * 1000 + (np.arange(len(ep)) - first) // chunk_steps
    out = {k: (v.astype(np.float32) if v.dtype.kind == "f" else v) for k, v in out.items()}
    out["gait"] = np.array(gait)
    return out


def provenance(root: Path, argv: list[str]) -> dict:
    """The git commit of ``root`` and whether ``tools/reference`` differs from it (None outside git)."""
    def git(*args: str) -> str | None:
        run = subprocess.run(["git", "-C", str(root), *args], capture_output=True, text=True)
        return run.stdout.strip() if run.returncode == 0 else None

    commit = git("rev-parse", "HEAD")
    changes = git("status", "--porcelain", "--", "tools/reference") if commit else None
    return {"git_commit": commit, "generator_changed_since_commit": bool(changes) if commit else None,
            "command": "python experiments/latent/make_data.py " + " ".join(argv)}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--duration", type=float, default=60.0, help="seconds of reference motion per gait")
    p.add_argument("--raw", default="out/reference", help="folder of the generator's raw datasets")
    p.add_argument("--out", default="experiments/latent/data")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--rate", type=float, default=50.0, help="output rate, Hz (the task's policy rate)")
    p.add_argument("--chunk", type=float, default=10.0, help="piece length for the episode split, s")
    p.add_argument("--split", default="train", help="name suffix of the output files (go1_GAIT_SPLIT.npz)")
    p.add_argument("--sweep", type=int, choices=(0, 1), default=1, help="1: the generator's axis sweep first; 0: random commands only")
    p.add_argument("--skip", type=float, default=0.0, help="seconds dropped at the start of the log (the first stand)")
    a = p.parse_args(argv)
    sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
    from tools.reference import dataset as ref_dataset

    raw, out = Path(a.raw), Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    for gait in GAITS:
        base = raw / f"go1_{gait}_seed{a.seed}_{a.duration:g}s{'' if a.sweep else '_nosweep'}"
        npz, meta_json = ref_dataset.paths(base)
        if not npz.exists():
            cmd = [sys.executable, "-m", "tools.reference", "robot=go1", f"gait={gait}", f"duration={a.duration}",
                   f"out={base}", f"seed={a.seed}", f"sweep={a.sweep}", "quiet=1"]
            print(" ".join(cmd), file=sys.stderr)
            subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
        meta = json.loads(meta_json.read_text())
        rate = float(meta["rates"]["log_hz"])
        step = max(1, round(rate / a.rate))
        arrays = convert(npz, gait, step, max(1, round(a.chunk * rate / step)), round(a.skip * rate))
        dest = out / a.split / f"go1_{gait}.npz"
        dest.parent.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(dest, **arrays)
        print(f"{dest}: {len(arrays['episode'])} steps at {rate / step:.0f} Hz, "
              f"{len(np.unique(arrays['episode']))} pieces", file=sys.stderr)
    root = Path(__file__).resolve().parents[2]
    info = provenance(root, sys.argv[1:] if argv is None else list(argv))
    (out / a.split / "provenance.json").write_text(json.dumps(info, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
