"""MIMOC multi-gait motion data for the latent models and the latent-style task (go1: trot, pace, bound).

    python experiments/latent/make_data.py                                  # train: 60 s per gait, seed 0
    python experiments/latent/make_data.py --seed 1 --duration 32 --sweep 0 --skip 2 --split test \
        --out experiments/latent/data                                       # held-out test set

Runs the reference generator CLI (``python -m tools.reference robot=go1 gait=G duration=D``) for each
gait unless its raw dataset already exists under ``--raw``, then converts the 100 Hz log to the 50 Hz
policy rate of ``latent-style-go1`` (``tools.latent.convert_reference_log``: the quantities the env
measures too) into ``OUT/SPLIT/go1_GAIT.npz``. Every seed starts with the same stand and, by
default, the same axis sweep (24 s of identical commands): the held-out set runs without the sweep
(``--sweep 0``) and drops its first stand (``--skip 2``), so that none of its windows repeats a
training window (``run_models.py`` counts the ones that do).

``OUT/provenance.json`` gets an entry SPLIT: the commit the generator ran at, whether
``tools/reference`` had uncommitted changes, and this command.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
GAITS = ("trot", "pace", "bound")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--duration", type=float, default=60.0, help="seconds of reference motion per gait")
    p.add_argument("--raw", default="out/reference", help="folder of the generator's raw datasets")
    p.add_argument("--out", default="tasks/latent_style/data")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--rate", type=float, default=50.0, help="output rate, Hz (the task's policy rate)")
    p.add_argument("--chunk", type=float, default=10.0, help="piece length for the episode split, s")
    p.add_argument("--split", default="train", help="subfolder of --out the files go to")
    p.add_argument("--sweep", type=int, choices=(0, 1), default=1, help="1: the generator's axis sweep first; 0: random commands only")
    p.add_argument("--skip", type=float, default=0.0, help="seconds dropped at the start of the log (the first stand)")
    a = p.parse_args(argv)
    sys.path.insert(0, str(ROOT))
    from tools.latent import convert_reference_log, git_state, write_provenance
    from tools.reference import dataset_paths

    raw, out = Path(a.raw), Path(a.out)
    for gait in GAITS:
        base = raw / f"go1_{gait}_seed{a.seed}_{a.duration:g}s{'' if a.sweep else '_nosweep'}"
        npz, meta_json = dataset_paths(base)
        if not npz.exists():
            cmd = [sys.executable, "-m", "tools.reference", "robot=go1", f"gait={gait}", f"duration={a.duration}",
                   f"out={base}", f"seed={a.seed}", f"sweep={a.sweep}", "quiet=1"]
            print(" ".join(cmd), file=sys.stderr)
            subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
        meta = json.loads(meta_json.read_text())
        rate = float(meta["rates"]["log_hz"])
        step = max(1, round(rate / a.rate))
        arrays = convert_reference_log(npz, gait, step, max(1, round(a.chunk * rate / step)), round(a.skip * rate))
        dest = out / a.split / f"go1_{gait}.npz"
        dest.parent.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(dest, **arrays)
        print(f"{dest}: {len(arrays['episode'])} steps at {rate / step:.0f} Hz, "
              f"{len(np.unique(arrays['episode']))} pieces", file=sys.stderr)
    commit, changed = git_state(ROOT, "tools/reference")
    args = sys.argv[1:] if argv is None else list(argv)
    write_provenance(out / "provenance.json", a.split,
                     {"git_commit": commit, "generator_changed_since_commit": changed,
                      "command": " ".join(["python experiments/latent/make_data.py", *args])})
    return 0


if __name__ == "__main__":
    sys.exit(main())
