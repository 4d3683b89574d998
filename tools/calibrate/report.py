"""The human report: report.md with PNG figures (matplotlib, Agg)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .metrics import CONTRACT_NAME, SIGNALS, joint_gap2

UNITS = {"q": "rad", "qd": "rad/s", "tau": "N·m"}


def _fig_gaps(extra, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = [n.replace("_joint", "") for n in extra["joint_names"]]
    e = extra["e"]
    fig, axes = plt.subplots(1, 3, figsize=(15, 3.6), sharey=False)
    x = np.arange(len(names))
    for ax, key in zip(axes, SIGNALS):
        nom = np.sqrt(np.maximum(e["nominal"]["holdout"][key], 0))
        cal = np.sqrt(np.maximum(e["calibrated"]["holdout"][key], 0))
        ax.bar(x - 0.2, nom, 0.4, label="nominal")
        ax.bar(x + 0.2, cal, 0.4, label="calibrated")
        ax.set_xticks(x, names, rotation=70, fontsize=7)
        ax.set_title(f"{CONTRACT_NAME[key]} holdout gap (noise units)", fontsize=9)
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def _worst_joints(extra, n=2):
    g = joint_gap2(extra["e"]["nominal"]["holdout"])
    return list(np.argsort(-g)[:n])


def _fig_traces(extra, joint, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    real = extra["real_hold"]
    tr = extra["traces"]
    nom = {k: tr["nominal"][k].cpu().numpy() for k in SIGNALS}
    cal = {k: tr["calibrated"][k].cpu().numpy() for k in SIGNALS}
    # the segment where the nominal effort error of this joint is largest
    err = np.nansum((nom["tau"][..., joint] - real.data["tau"][..., joint]) ** 2, axis=1)
    s = int(np.argmax(err))
    t = np.arange(real.data["q"].shape[1]) * 0.002
    fig, axes = plt.subplots(2, 3, figsize=(15, 6))
    for c, key in enumerate(SIGNALS):
        ax = axes[0, c]
        ax.plot(t, real.data[key][s, :, joint], "k.", ms=1.5, label="real")
        ax.plot(t, nom[key][s, :, joint], "r-", lw=1, label="nominal")
        ax.plot(t, cal[key][s, :, joint], "b-", lw=1, label="calibrated")
        ax.set_title(f"{extra['joint_names'][joint]} {CONTRACT_NAME[key]} [{UNITS[key]}]", fontsize=9)
        ax.set_xlabel("s from segment start", fontsize=8)
        ax = axes[1, c]
        r = real.data[key][..., joint]
        m = np.isfinite(r)
        series = [(r[m], "k", "real"), (nom[key][..., joint][m], "r", "nominal"),
                  (cal[key][..., joint][m], "b", "calibrated")]
        # One range over all three, so a model far off the data still shows; widened when the signal
        # is constant (a held joint), where equal edges would divide by zero.
        finite = np.concatenate([v[np.isfinite(v)] for v, _, _ in series])
        lo, hi = np.percentile(finite, [1, 99]) if finite.size else (0.0, 0.0)
        pad = 0.0 if hi > lo else max(1e-6, 1e-3 * abs(lo))
        bins = np.linspace(lo - pad, hi + pad, 60)
        for values, color, label in series:
            inside = values[(values >= bins[0]) & (values <= bins[-1])]
            if inside.size:  # density of an empty histogram is 0/0
                ax.hist(inside, bins, histtype="step", color=color, density=True, label=label)
        ax.set_title("distribution over all holdout segments", fontsize=9)
    axes[0, 0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def _summary(d) -> str:
    eff = d["effects"]
    m = d["metric"]
    if not eff:
        return (f"The nominal model matches the recordings: its holdout gap is {m['nominal']['holdout']:.3f} "
                f"(noise floor {m['noise_floor']:.3f}, in sensor-noise units), and no effect of the library "
                "lowered the holdout gap by clearly more than the noise allows. No physics was added.")
    parts = []
    for e in eff:
        joints = ", ".join(e["joints"]) if e["joints"] else ("all joints" if e["type"] == "actuator_latency" else "the whole robot")
        parts.append(f"**{e['type']}** on {joints} (removes {e['holdout_improvement']:.0%} of the holdout gap)")
    return (f"The nominal model leaves out {'; '.join(parts)}. With "
            f"{'it' if len(eff) == 1 else 'them'} added and fitted, the holdout gap falls from "
            f"{m['nominal']['holdout']:.3f} to {m['calibrated']['holdout']:.3f} sensor-noise units "
            f"(noise floor {m['noise_floor']:.3f}); the holdout data took no part in the fit.")


def write_report(result, out: Path) -> Path:
    d, x = result.diagnosis, result.extra
    figs = []
    try:
        _fig_gaps(x, out / "gap_per_joint.png")
        figs.append(("Holdout gap per joint and signal, before and after", "gap_per_joint.png"))
        for j in _worst_joints(x):
            name = f"traces_{x['joint_names'][j]}.png"
            _fig_traces(x, j, out / name)
            figs.append((f"Real, nominal and calibrated traces and distributions: {x['joint_names'][j]}", name))
    except Exception as e:  # a figure must not lose the diagnosis
        figs.append((f"figures failed: {e}", None))
    m = d["metric"]
    L = ["# Calibration report", "", f"Robot `{d['robot']}`, setup `{x['setup']}`.", "",
         "## Summary", "", _summary(d), "",
         "## Data", "", f"- fit: {', '.join(d['recordings']['fit'])}", f"- holdout: {', '.join(d['recordings']['holdout'])}",
         f"- run time {x['seconds']:.0f} s, {x['world_steps'] / 1e6:.2f} M simulated world-steps", "",
         "## Gap", "", f"Metric: {m['name']}.", "",
         "| model | fit | holdout |", "|---|---|---|",
         f"| nominal | {m['nominal']['fit']:.3f} | {m['nominal']['holdout']:.3f} |",
         f"| calibrated | {m['calibrated']['fit']:.3f} | {m['calibrated']['holdout']:.3f} |", "",
         f"Noise floor {m['noise_floor']:.3f} ({m.get('noise_floor_method', '')}).", "",
         "Sensor noise estimated from the recordings (4th differences): " + ", ".join(
             f"{CONTRACT_NAME[k]} {np.median(v):.3g}" for k, v in x["sigma"].items()), ""]
    for title, f in figs:
        L += [f"![{title}]({f})" if f else title, "", f"*{title}*", ""]
    dist = x.get("distributional")
    if dist:
        L += ["## Distributional gap (holdout, no time alignment)", "",
              "W1 per signal in sensor-noise units; sliced W1 and squared MMD (Gaussian kernel, median-heuristic "
              "bandwidth, unbiased) on standardized (q, qd, tau, q_cmd - q) per joint.", "",
              "| joint | " + " | ".join(f"W1 {CONTRACT_NAME[k]} nominal / calibrated" for k in SIGNALS)
              + " | sliced W1 nominal / calibrated | MMD² nominal / calibrated |",
              "|---|" + "---|" * (len(SIGNALS) + 2)]
        for j, name in enumerate(x["joint_names"]):
            cells = [f"{dist['nominal']['w1'][k][j]:.2f} / {dist['calibrated']['w1'][k][j]:.2f}" for k in SIGNALS]
            cells.append(f"{dist['nominal']['sliced_w1'][j]:.3f} / {dist['calibrated']['sliced_w1'][j]:.3f}")
            cells.append(f"{dist['nominal']['mmd2'][j]:.4f} / {dist['calibrated']['mmd2'][j]:.4f}")
            L.append(f"| {name} | " + " | ".join(cells) + " |")
        L += ["", f"Squared MMD of multi-joint transition windows: nominal {dist['nominal']['window_mmd2']:.4f}, "
                  f"calibrated {dist['calibrated']['window_mmd2']:.4f}.", ""]
    if d.get("excluded_samples"):
        L += ["## Excluded samples (gross outliers; each one's whole message left out)", "",
              "| file | topic | message | field | joint | value | reason |", "|---|---|---|---|---|---|---|"]
        L += [f"| {e['file']} | {e['topic']} | {e['index']} | {e['field']} | {e['joint']} | {e['value']:.6g} | "
              f"{e['reason']} |" for e in d["excluded_samples"]] + [""]
    L += ["## Accepted effects", ""]
    if d["effects"]:
        L += ["| type | joints | params | ± (spread of best CMA-ES candidates) | holdout improvement | "
              "beyond the others |", "|---|---|---|---|---|---|"]
        spreads = {a["cand"].type: a["cand"].spread for a in x["accepted"]}
        for e in d["effects"]:
            spread = spreads.get(e["type"]) if not e.get("discovered") else None
            spread_txt = "discovered" if spread is None else ", ".join(f"{s:.3g}" for s in np.atleast_1d(spread))
            beyond = e.get("holdout_improvement_beyond_others")
            L.append(f"| {e['type']} | {', '.join(e['joints']) or 'all'} | {_fmt(e['params'])} | {spread_txt} | "
                     f"{e['holdout_improvement']:.1%} | {'-' if beyond is None else f'{beyond:.1%}'} |")
        L.append("")
        for e in d["effects"]:
            L += [f"- **{e['type']}**: {e['evidence']}"]
    else:
        L.append("None.")
    for title, key in (("What the library's effects leave unexplained", "unexplained_by_library"),
                       ("Unexplained after every accepted effect", "unexplained")):
        rows = d.get(key) or []
        L += ["", f"## {title}", ""]
        if not rows:
            L.append("Nothing above the noise.")
            continue
        L += ["| signal | joint | regime | share of the nominal gap | signature |", "|---|---|---|---|---|"]
        for r in rows:
            signature = r["signature"].replace("|", "\\|")  # a law's abs() bars would end the cell
            L.append(f"| {r['signal']} | {r['joint'] or '-'} | {r['regime']} | {r['share_of_gap']:.1%} | {signature} |")
    L += ["", "## Hypotheses rejected", "", "| type | joints | holdout improvement | reason |", "|---|---|---|---|"]
    for r in d["rejected"]:
        L.append(f"| {r['type']} | {', '.join(r['joints']) or 'all'} | {r['holdout_improvement']:.3f} | {r['reason']} |")
    L += ["", "## Localized mismatch of the nominal model (worst first)", "",
          "| signal | joint | regime | score (noise units) |", "|---|---|---|---|"]
    for r in d["mismatch"][:15]:
        L.append(f"| {r['signal']} | {r['joint']} | {r['regime']} | {r['score']:.2f} |")
    L += ["", "## Screening (per round: best grid improvement of the squared fit gap per effect type)", ""]
    for rnd in x["rounds"]:
        L.append(f"- round {rnd['round']}: " + ", ".join(
            f"{n['type']} {n['screen_improvement']:.3f}" + (f" ({', '.join(n['joints'])})" if n["joints"] else "")
            for n in sorted(rnd["screening"], key=lambda n: -n["screen_improvement"])))
    path = out / "report.md"
    path.write_text("\n".join(L) + "\n")
    return path


def _fmt(p):
    if isinstance(p, dict):
        return ", ".join(f"{k}: {_fmt(v)}" for k, v in p.items())
    if isinstance(p, list):
        return "[" + ", ".join(_fmt(v) for v in p) + "]"
    if isinstance(p, float):
        return f"{p:.4g}"
    return str(p)
