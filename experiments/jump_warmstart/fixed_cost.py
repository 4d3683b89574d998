"""Where the fixed milliseconds of a flat network-initialized solve go (a diagnostic, not the benchmark).

    .venv/bin/python experiments/jump_warmstart/fixed_cost.py [--commands 40] [--repeats 3]

On the first ``--commands`` flat validation commands (seeds 5,000,000+, never the benchmark's), in
one process with one thread, process CPU time, best of ``--repeats`` passes: the whole ``network``
setup (as ``tools.warmstart.evaluate`` runs it), its pieces (heuristic reference, network and
multiplier network, the Python work in ``JumpSolver.solve`` around the IPOPT call, the IPOPT call)
and IPOPT's own per-call floor (the same call with ``max_iter`` 0: CasADi's and IPOPT's set-up, the
first function evaluations, no factorization). Writes ``--out`` (``fixed_cost.json`` here).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--commands", type=int, default=40)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", default=str(HERE / "fixed_cost.json"), help="JSON written (default: fixed_cost.json here)")
    a = ap.parse_args(argv)
    os.environ["OMP_NUM_THREADS"] = "1"
    import casadi as ca
    import numpy as np

    from tools.trajopt.buffered import Buffered
    from tools.trajopt.heuristic import initialize
    from tools.warmstart import evaluate as ev
    from tools.warmstart.sampling import as_array, command_for_seed

    ev._init(str(HERE / "net.pt"), 1, None, str(HERE / "duals.pt"))
    seeds = [s for s in range(5_000_000, 5_001_000) if not command_for_seed(s).has_obstacle][:a.commands]
    cmds = [command_for_seed(s) for s in seeds]
    solver, model = ev._W["solver_dual"], ev._W["model"]
    nlp_buf = solver._nlp_buf
    run = nlp_buf.run
    spent = [0.0]

    def timed_run():
        c0 = time.process_time()
        out = run()
        spent[0] += time.process_time() - c0
        return out

    def best(fn):
        times = []
        for _ in range(a.repeats):
            c0 = time.process_time()
            for c in cmds:
                fn(c)
            times.append((time.process_time() - c0) / len(cmds) * 1e3)
        return min(times)

    out = {"commands": f"the first {len(cmds)} flat commands of seeds 5,000,000+", "repeats": a.repeats,
           "cpu_model": ev.cpu_model(), "compiled_nlp_functions": bool(solver.compiled)}
    out["network_setup_ms"] = best(lambda c: ev._network_solve(c, ev.network_plan(c)))
    out["heuristic_reference_ms"] = best(lambda c: initialize(model, c, solver.schedule))
    out["networks_ms"] = best(lambda c: (ev.network_plan(c), ev._W["duals"].predict(as_array(c))))
    nlp_buf.run = timed_run
    try:
        spent[0] = 0.0
        c0 = time.process_time()
        iters, args = [], []
        for c in cmds:
            iters.append(ev._network_solve(c, ev.network_plan(c)).iterations)
            args.append([x.copy() for x in nlp_buf.inputs])
        total = (time.process_time() - c0) / len(cmds) * 1e3
    finally:
        nlp_buf.run = run
    out["ipopt_call_ms"] = spent[0] / len(cmds) * 1e3
    out["rest_of_setup_ms"] = total - out["ipopt_call_ms"] - out["heuristic_reference_ms"] - out["networks_ms"]
    out["mean_iterations"] = float(np.mean(iters))
    # IPOPT's per-call floor: the same NLP and arguments, max_iter 0
    opts = {**__import__("tools.trajopt.solve", fromlist=["IPOPT_OPTIONS"]).IPOPT_OPTIONS,
            **ev.DUAL_WARM_START_OPTIONS, "ipopt.max_iter": 0}
    lib = _compiled_library(solver)
    floor = Buffered(ca.nlpsol("jump0", "ipopt", str(lib), opts)) if lib else None
    if floor is not None:
        def call0(i):
            for j, x in enumerate(args[i]):
                floor.inputs[j][:] = x
            floor.run()
        times = []
        for _ in range(a.repeats):
            c0 = time.process_time()
            for i in range(len(args)):
                call0(i)
            times.append((time.process_time() - c0) / len(args) * 1e3)
        out["ipopt_call_max_iter_0_ms"] = min(times)
    Path(a.out).write_text(json.dumps(out, indent=2))
    print(json.dumps(out, indent=2))
    return 0


def _compiled_library(solver):
    from tools.trajopt import compiled

    if not solver.compiled:
        return None
    libs = sorted(compiled.cache_dir().glob("jump_*.so"))
    return libs[0] if len(libs) == 1 else None


if __name__ == "__main__":
    sys.path.insert(0, str(HERE.parents[1]))
    sys.exit(main())
