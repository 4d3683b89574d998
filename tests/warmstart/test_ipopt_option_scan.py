"""The option scan counts MUMPS calls from IPOPT's own log: the count must match the solve."""

import casadi as ca

SCRIPT = "experiments/jump_warmstart/ipopt_option_scan.py"


def test_counts_one_factorization_per_iteration_or_more(tmp_path, experiment_script):
    # Rosenbrock under a circle constraint: a handful of iterations, each with at least one
    # factorization of the KKT matrix and at least one back-solve
    x = ca.SX.sym("x", 2)
    nlp = {"x": x, "f": (1 - x[0]) ** 2 + 100 * (x[1] - x[0] ** 2) ** 2, "g": x[0] ** 2 + x[1] ** 2}
    log = tmp_path / "ipopt.log"
    solver = ca.nlpsol("s", "ipopt", nlp, {"ipopt.output_file": str(log), "ipopt.file_print_level": 7,
                                           "ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes"})
    solver(x0=[-1.0, 1.0], lbg=-ca.inf, ubg=1.5)
    iterations = solver.stats()["iter_count"]
    factorizations, back_solves = experiment_script(SCRIPT).count_calls(log.read_text())
    assert iterations >= 3
    assert iterations <= factorizations < 10 * (iterations + 1)
    assert back_solves >= factorizations
    # a second solve appends to the same log (one IPOPT application per CasADi solver): the scan
    # counts only what was added
    before = len(log.read_text())
    solver(x0=[0.5, 0.5], lbg=-ca.inf, ubg=1.5)
    added, _ = experiment_script(SCRIPT).count_calls(log.read_text()[before:])
    again = solver.stats()["iter_count"]
    assert again <= added < 10 * (again + 1)
