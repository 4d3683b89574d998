"""Do IPOPT's globalization and inertia-correction options make the network setup's obstacle starts
cheaper? Counted, not timed: iterations, MUMPS factorizations and back-solves per solve.

    python experiments/jump_warmstart/ipopt_option_scan.py [--kind obstacle] [--setup network] [--variants a,b,...]

The counts are deterministic (the same on any CPU, however loaded), and the factorizations are
where a solve's time goes (MUMPS and its BLAS are ~60% of a warm start, README session 6b), so
they judge an option where a timing on a shared machine cannot. The commands are the benchmark's
own (seeds 1,000,000..1,000,499 of ``--kind``), solved as its ``network`` setup does (network guess,
multiplier network, ``DUAL_WARM_START_OPTIONS``) with each variant's options on top, or
(``--setup heuristic``) from the heuristic start with ``IPOPT_OPTIONS`` and the variant, to see
whether an option would help the baseline as much. The counts come
from IPOPT's own log (``file_print_level`` 7 writes one line per MUMPS call). Writes
``ipopt_option_scan.json`` (``ipopt_option_scan_heuristic.json``) here.
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import sys
import tempfile
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
BENCHMARK_SEEDS = range(1_000_000, 1_000_500)  # run_benchmark.py's 500 commands
VARIANTS = {
    "current": {},
    "max_soc 0": {"ipopt.max_soc": 0},  # no second-order corrections
    "max_soc 1": {"ipopt.max_soc": 1},
    "first_hessian_perturbation 1e-2": {"ipopt.first_hessian_perturbation": 1e-2},
    "max_soc 0 + first_hessian_perturbation 1e-2": {"ipopt.max_soc": 0, "ipopt.first_hessian_perturbation": 1e-2},
    "perturb_inc_fact_first 10": {"ipopt.perturb_inc_fact_first": 10},
    "perturb_dec_fact 0.1": {"ipopt.perturb_dec_fact": 0.1},
    "max_soc 0 + perturb_inc_fact_first 10": {"ipopt.max_soc": 0, "ipopt.perturb_inc_fact_first": 10},
}


def count_calls(log_text: str) -> tuple[int, int]:
    """(numerical factorizations, back-solves) in an IPOPT log written at ``file_print_level`` 7."""
    return log_text.count("Calling MUMPS-2"), log_text.count("Calling MUMPS-3")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--kind", choices=("obstacle", "flat"), default="obstacle")
    ap.add_argument("--setup", choices=("network", "heuristic"), default="network",
                    help="network: as the benchmark's network setup; heuristic: the heuristic start")
    ap.add_argument("--variants", default=",".join(VARIANTS), help="comma-separated names of VARIANTS")
    ap.add_argument("--out", default=None,
                    help="default: ipopt_option_scan.json (network), ipopt_option_scan_heuristic.json (heuristic)")
    a = ap.parse_args(argv)
    names = list(dict.fromkeys(n.strip() for n in a.variants.split(",") if n.strip()))
    unknown = [n for n in names if n not in VARIANTS]
    if unknown:
        ap.error(f"--variants: unknown {unknown}; known {list(VARIANTS)}")
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    from tools.trajopt.solve import JumpSolver
    from tools.warmstart import evaluate as ev
    from tools.warmstart.sampling import as_array, command_for_seed

    ev._init(str(HERE / "net.pt"), 1, None, str(HERE / "duals.pt"))
    cmds = [command_for_seed(s) for s in BENCHMARK_SEEDS]
    cmds = [c for c in cmds if c.has_obstacle == (a.kind == "obstacle")]
    script = "experiments/jump_warmstart/ipopt_option_scan.py"
    report = {"command": shlex.join(["python", script, *(argv or sys.argv[1:])]),
              "kind": a.kind,
              "commands": f"the {len(cmds)} {a.kind} commands of the benchmark's seeds 1,000,000..1,000,499",
              "setup": ("network (network guess + multiplier network, DUAL_WARM_START_OPTIONS + the variant)"
                        if a.setup == "network" else "heuristic (heuristic guess, IPOPT_OPTIONS + the variant)"),
              "per_solve_means": {}}
    with tempfile.TemporaryDirectory() as tmp:
        for name in names:
            log = Path(tmp) / f"ipopt_{len(report['per_solve_means'])}.log"
            start = ev.DUAL_WARM_START_OPTIONS if a.setup == "network" else {}
            options = {**start, **VARIANTS[name], "ipopt.output_file": str(log),
                       "ipopt.file_print_level": 7}
            solver = JumpSolver(ev._W["model"], ipopt_options=options, compiled=True)
            iters, facts, solves, converged, seen = [], [], [], 0, 0
            for cmd in cmds:
                if a.setup == "network":
                    plan = solver.solve(cmd, guess=ev.network_plan(cmd),
                                        lam_g0=ev._W["duals"].predict(as_array(cmd)))
                else:
                    plan = solver.solve(cmd)
                with log.open() as fh:  # CasADi keeps one IPOPT application: the log grows solve by solve
                    fh.seek(seen)
                    f, s = count_calls(fh.read())
                    seen = fh.tell()
                iters.append(plan.iterations)
                facts.append(f)
                solves.append(s)
                converged += plan.success
            row = {"options": VARIANTS[name], "iterations": float(np.mean(iters)),
                   "factorizations": float(np.mean(facts)), "back_solves": float(np.mean(solves)),
                   "converged": converged, "of": len(cmds)}
            report["per_solve_means"][name] = row
            print(f"{name:40s} iterations {row['iterations']:6.2f}  factorizations {row['factorizations']:6.2f}  "
                  f"back-solves {row['back_solves']:6.2f}  converged {converged}/{len(cmds)}", flush=True)
    default_name = "ipopt_option_scan.json" if a.setup == "network" else "ipopt_option_scan_heuristic.json"
    out = a.out or str(HERE / default_name)
    Path(out).write_text(json.dumps(report, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(HERE.parents[1]))
    sys.exit(main())
