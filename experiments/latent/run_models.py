"""Latent motion models on the MIMOC go1 multi-gait data: train all four types, evaluate, export the style model.

    python experiments/latent/run_models.py --steps 3000 [--out logs/latent/mimoc] [--device cpu]

Needs the training data (``tasks/latent_style/data/train``) and the held-out test set
(``experiments/latent/data/test``; ``results.json["settings"]["test_data"]`` says how to get it).
Trains ``ae``, ``vae``, ``vqvae``, ``cvae_prior`` (categorical VAE + co-trained prior, the prior seeing
m_0 and the velocity command) and ``cvae_prior_contacts`` (the same, foot contacts weighted) on the
training data with ``tools.latent.train`` (same settings for all: window T = 24 steps = 0.48 s at
50 Hz, ``STYLE_FEATURES``), evaluates each on the test set (another seed of the generator, random
commands only: no window repeats training, see ``test_overlap``) with ``tools.latent.evaluate``, fits
the foot-contact gait classifier on the training data and scores it on the test data, and writes

- ``results.json`` (``models`` per type: recon_mse, perplexity, dead_codes, nmi, ari, ...; ``planner``:
  best-of-K vs K=1; ``gait_classifier``; ``policy`` is filled in by ``process_gpu.py``), with each
  section's provenance under ``provenance``,
- ``OUT/plots/<model>_*.png`` (latent clusters, reconstruction, losses; decoded plans for cvae_prior),
- ``tasks/latent_style/data/style_go1.pt`` (``STYLE_SOURCE``, the cvae_prior trained with the foot
  contacts weighted 3x, packed with normalization, gait code libraries and the classifier: what
  ``latent-style-go1`` loads; its entry in ``provenance.json`` beside it) and ``OUT/gait_classifier.json``.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import time
from pathlib import Path

import numpy as np
import torch

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
sys.path.insert(0, str(ROOT))
from tools.latent import CLASSIFIER_WINDOW, STYLE_FEATURES, contact_windows  # noqa: E402

TRAIN_DATA = ROOT / "tasks" / "latent_style" / "data" / "train"
TEST_DATA = HERE / "data" / "test"
STYLE_FILE = ROOT / "tasks" / "latent_style" / "data" / "style_go1.pt"
COMMON = {"features": STYLE_FEATURES, "window": 24, "val_frac": 0.2, "hidden": 256, "layers": 2, "batch_size": 256,
          "lr": 1e-3, "progress": False, "val_every": 500, "log_every": 50}
MODELS = {
    "ae": {"latent_dim": 16},
    "vae": {"latent_dim": 16, "beta": 1e-2, "beta_anneal_steps": 1000},
    "vqvae": {"n_tokens": 2, "code_dim": 16, "n_embed": 64},
    "cvae_prior": {"n_codes": 4, "n_classes": 8, "command_key": "command", "tau_anneal_steps": 2000},
    # The same model with the foot contacts weighted 3x (9x in the loss): without it the encoder names a
    # gait from the joints and the trunk and all but ignores the contacts.
    "cvae_prior_contacts": {"model": "cvae_prior", "n_codes": 4, "n_classes": 8, "command_key": "command",
                            "tau_anneal_steps": 2000, "feature_weights": "foot_contact=3"},
}
STYLE_SOURCE = "cvae_prior_contacts"  # the model packed into style_go1.pt for latent-style-go1


@torch.no_grad()
def style_reward_oracle(style_file, data_dir, draws: int = 32) -> dict:
    """What the task's style reward would pay motion that is exactly the held-out data: for windows of
    gait g and codes drawn from gait h's library, the mean of ``tasks.latent_style.mdp.style_agreement``'s
    value (encoder probability of the commanded class, averaged over slots), and, as ``cluster/g/h``,
    the task's reward now (``style_cluster_agreement`` without the gate: the best code of h's library,
    geometric mean over slots). A usable style reward pays g == h clearly more than g != h. Returns
    {"g/h": value, "cluster/g/h": value, "stand/h": value}."""
    from tasks.latent_style.mdp import best_code_agreement
    from tools.latent import StyleModel, load_episodes

    m = StyleModel.load(style_file)
    norm_names = ",".join(m.feature_names)
    out = {}
    gen = torch.Generator().manual_seed(0)
    for g in m.gait_names:
        eps = load_episodes(str(Path(data_dir) / f"go1_{g}.npz"), norm_names, None, None)
        x = torch.cat([torch.as_tensor(f) for f in eps.feats])
        starts = torch.cat([torch.arange(0, len(f) - m.T + 1) + o for f, o in
                            zip(eps.feats, np.cumsum([0] + [len(f) for f in eps.feats[:-1]]))])
        win = x[starts[:, None] + torch.arange(m.T)]
        log_probs = torch.log_softmax(m.encode_logits(win), -1)  # (N, n_codes, n_classes)
        probs = log_probs.exp()
        for h in m.gait_names:
            vals = [(probs * m.sample_library(torch.full((len(win),), m.gait_index(h)), gen)).sum(-1).mean().item()
                    for _ in range(draws // 8)]
            out[f"{g}/{h}"] = float(np.mean(vals))
            hi = m.gait_index(h)
            codes = m.library[hi].expand(len(win), -1, -1)
            valid = (m.library_weights[hi] > 0).expand(len(win), -1)
            out[f"cluster/{g}/{h}"] = float(best_code_agreement(log_probs, codes, valid).mean())
        if g == m.gait_names[0]:
            stand = standing_window(eps, m)
    # A robot standing still (the first frame of the data held, no velocity, four feet down), which
    # no gait's data holds: what the reward pays a policy that does not move its feet at all.
    probs = torch.softmax(m.encode_logits(stand[None]), -1)
    for h in m.gait_names:
        vals = [(probs * m.sample_library(torch.full((1,), m.gait_index(h)), gen)).sum(-1).mean().item()
                for _ in range(draws * 8)]
        out[f"stand/{h}"] = float(np.mean(vals))
    return out


def standing_window(eps, m) -> torch.Tensor:
    """(T, D) raw features of standing still at the pose of the data's first frame."""
    frame = torch.as_tensor(eps.feats[0][0]).clone()
    for name in m.feature_names:
        if name in ("joint_vel", "base_ang_vel_b", "base_lin_vel_b"):
            frame[m.feature_slice(name)] = 0.0
        elif name == "foot_contact":
            frame[m.feature_slice(name)] = 1.0
    return frame.expand(m.T, -1)


def raw_windows(path, T: int) -> torch.Tensor:
    """(N, T * D) float64 every T-step window inside one data piece of ``path``, raw units."""
    with np.load(path) as z:
        x = np.concatenate([z[k].reshape(len(z[k]), -1) for k in
                            ("joint_pos", "joint_vel", "base_ang_vel_b", "projected_gravity", "foot_contact")], 1)
        ep = z["episode"]
    pieces = [x[ep == e] for e in np.unique(ep)]
    w = [p[s : s + T].ravel() for p in pieces for s in range(len(p) - T + 1)]
    return torch.as_tensor(np.stack(w), dtype=torch.float64)


@torch.no_grad()
def test_train_overlap(train_dir, test_dir, T: int, tol: float = 1e-6) -> dict:
    """Per data file, the share of held-out test windows that (nearly) repeat a training window: mean
    squared difference per element under ``tol`` in raw units. Every generator seed starts with the same
    stand and, unless ``sweep=0``, the same axis sweep, so a test set made the default way repeats training."""
    out = {}
    for test in sorted(Path(test_dir).glob("*.npz")):
        a, b = raw_windows(test, T), raw_windows(Path(train_dir) / test.name, T)
        d = torch.cat([torch.cdist(chunk, b).min(1).values for chunk in a.split(512)]).pow(2) / a.shape[1]
        out[test.stem] = {"test_windows": len(a), "repeating_train": float((d < tol).float().mean())}
    return out


def main(argv=None) -> int:
    a = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    a.add_argument("--steps", type=int, default=4000)
    a.add_argument("--out", default="logs/latent/mimoc")
    a.add_argument("--device", default="cpu")
    a.add_argument("--threads", type=int, default=1)
    a.add_argument("--seed", type=int, default=0)
    a.add_argument("--models", default=",".join(MODELS))
    a.add_argument("--K", type=int, default=16)
    a.add_argument("--eval-only", action="store_true", help="re-evaluate the checkpoints in --out (no training)")
    args = a.parse_args(argv)
    from tools.latent import GaitClassifier, export_style, git_state, write_provenance
    from tools.latent.evaluate import evaluate
    from tools.latent.train import train

    train_dir, test_dir = TRAIN_DATA, TEST_DATA
    for d in (train_dir, test_dir):
        if not any(d.glob("*.npz")):
            raise SystemExit(f"{d}: no data; see results.json['settings'] for how to make or restore it")
    out = Path(args.out)
    plots = out / "plots"
    plots.mkdir(parents=True, exist_ok=True)
    results_path = HERE / "results.json"
    results: dict = {"models": {}}
    commit, changed = git_state(ROOT, "tools/latent")
    command = "python experiments/latent/run_models.py " + " ".join(sys.argv[1:] if argv is None else argv)
    provenance = {"git_commit": commit, "code_changed_since_commit": changed, "device": args.device,
                  "command": command, "date": time.strftime("%Y-%m-%d")}
    log = lambda m: print(f"[run_models {time.strftime('%H:%M:%S')}] {m}", file=sys.stderr, flush=True)

    # Gait classifier on foot contacts: fit on train windows, scored on held-out test windows.
    dt = 0.02
    clf = GaitClassifier.fit(contact_windows(train_dir, CLASSIFIER_WINDOW), dt)
    test_w = contact_windows(test_dir, CLASSIFIER_WINDOW)
    acc = {g: float((clf.predict(w) == clf.names.index(g)).float().mean()) for g, w in test_w.items()}
    clf.save(out / "gait_classifier.json")
    results["gait_classifier"] = {"window_s": CLASSIFIER_WINDOW * dt, "test_window_accuracy": acc,
                                  "centroids": dict(zip(clf.names, clf.centroids.tolist())),
                                  "features": list(clf.to_dict()["features"])}
    log(f"gait classifier test accuracy per gait: {acc}")
    results["test_overlap"] = test_train_overlap(train_dir, test_dir, COMMON["window"])
    log(f"test windows that repeat a training window: {results['test_overlap']}")

    for name in args.models.split(","):
        ckpt = out / name
        t0 = time.time()
        previous = json.loads(results_path.read_text()).get("models", {}).get(name, {}) if results_path.exists() else {}
        if not args.eval_only:
            train({**COMMON, "model": name, **MODELS[name], "data": str(train_dir), "out": str(ckpt),
                   "steps": args.steps, "device": args.device, "threads": args.threads, "seed": args.seed}, log)
        m = evaluate(ckpt, str(test_dir), ckpt / "eval", {"K": args.K, "device": args.device, "threads": args.threads,
                                                         "eval_windows": 6000, "plan_states": 1024}, log)
        m["train_s"] = previous.get("train_s") if args.eval_only else time.time() - t0
        m["train_steps"] = previous.get("train_steps") if args.eval_only else args.steps
        m["command"] = f"python experiments/latent/run_models.py --models {name} --steps {m['train_steps']} --seed {args.seed}"
        results["models"][name] = m
        for png in (ckpt / "eval").glob("*.png"):
            shutil.copy(png, plots / f"{name}_{png.name}")
        log(f"{name}: recon {m['recon_mse']:.4f}, nmi {m.get('nmi', float('nan')):.3f}, "
            f"perplexity {m.get('perplexity', '-')}, dead {m.get('dead_codes', '-')}")
        if name == STYLE_SOURCE:
            stats = export_style(ckpt, str(train_dir), STYLE_FILE, classifier=clf)
            write_provenance(STYLE_FILE.parent / "provenance.json", STYLE_FILE.name,
                             {**provenance, "command": m["command"]})
            results["style_library"] = {"model": name, **stats}
            results["style_reward_oracle"] = style_reward_oracle(STYLE_FILE, test_dir)
            log(f"style reward of held-out data windows vs library codes: {results['style_reward_oracle']}")
        if name == "cvae_prior":
            keys = [k for k in m if k.startswith(("plan_", "ood_", "mismatch_", "distinct_", "prior_"))]
            results["planner"] = {k: m[k] for k in ["K"] + keys}
    results["settings"] = {"common": COMMON, "models": MODELS, "steps": args.steps, "seed": args.seed,
                           "train_data": "tasks/latent_style/data/train (go1 trot/pace/bound, 60 s each, seed 0)",
                           "test_data": "experiments/latent/data/test (go1 trot/pace/bound, 30 s each, seed 1, random commands only: "
                                        "make_data.py --seed 1 --duration 32 --sweep 0 --skip 2 --split test --out experiments/latent/data; "
                                        "the committed set, 0.6 MB, is kept out of the tree: git restore --source=2a21e52 experiments/latent/data/test)",
                           }
    sections = ["gait_classifier", "test_overlap", "settings", *(["planner"] if "planner" in results else []),
                *(["style_library", "style_reward_oracle"] if "style_library" in results else [])]
    # Merge into what is there (the models may be trained by separate processes, --models a,b).
    merged = json.loads(results_path.read_text()) if results_path.exists() else {}
    results_models = results.pop("models")
    models = {**merged.get("models", {}), **results_models}
    merged.update(results)
    merged["models"] = {k: models[k] for k in MODELS if k in models}
    merged.setdefault("provenance", {}).update({k: provenance for k in sections})
    for name in results_models:
        merged["provenance"][f"models/{name}"] = provenance
    results_path.write_text(json.dumps(merged, indent=1))
    log(f"wrote {results_path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
