"""Faster NLP evaluations for IPOPT: simple-bound detection of our own, and compiled C functions.

Why our own simple bounds: CasADi's ``detect_simple_bounds`` (constraints on one variable become
variable bounds, see ``solve``) works only on the symbolic NLP, so it cannot be combined with an
NLP loaded from a compiled library. ``SimpleBounds`` finds the same rows (``g_i = a x_j + b(p)``
with a constant ``a``), builds the reduced NLP, and maps the numeric bounds and multipliers between
the full constraint vector and the reduced one.

Why compiled functions: IPOPT spends about a fifth of a solve evaluating the Hessian and Jacobian
in CasADi's SX virtual machine; the generated C code, compiled with ``-O1``, evaluates them 2.5x
faster. Compiling the 13 MB of C takes about a minute, so the library is cached under a content
hash of the C source (``cache_dir``), behind a file lock so that parallel workers compile it once.
Without a C compiler (or with ``TRAJOPT_COMPILE=0``), or when compiling fails, ``compiled_nlpsol``
returns None and the caller keeps the interpreted solver: the same NLP, the same optimum.
``compiled_function`` does the same for any CasADi function (the heuristic's IK chain).
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import casadi as ca
import numpy as np

CACHE_ENV = "TRAJOPT_COMPILE_CACHE"
SWITCH_ENV = "TRAJOPT_COMPILE"  # "0" turns compiling off (interpreted SX functions)
DEFAULT_CACHE = Path(__file__).resolve().parent / ".compile_cache"  # ignored by git (tools/trajopt/.gitignore)
FLAGS = ("-O1", "-fPIC", "-shared")  # -O2 compiles 2x longer for a few percent; -O0 gains 25% instead of 60%
COMPILE_TIMEOUT = 900.0  # s


class SimpleBounds:
    """The rows of ``g(x, p)`` that are ``a x_j + b(p)`` with a constant ``a != 0``, as variable bounds."""

    def __init__(self, x: ca.SX, p: ca.SX, g: ca.SX):
        jac = ca.jacobian(g, x)
        rows, cols = jac.sparsity().get_triplet()
        nz = jac.nonzeros()
        count = np.bincount(np.asarray(rows, dtype=int), minlength=g.numel())
        simple_row, simple_var, coef = [], [], []
        for k, (i, j) in enumerate(zip(rows, cols)):
            if count[i] == 1 and nz[k].is_constant():
                a = float(nz[k])
                if a != 0.0:
                    simple_row.append(i)
                    simple_var.append(j)
                    coef.append(a)
        order = np.argsort(simple_row, kind="stable")
        self.rows = np.asarray(simple_row, dtype=int)[order]
        self.var = np.asarray(simple_var, dtype=int)[order]
        self.coef = np.asarray(coef)[order]
        self.keep = np.setdiff1d(np.arange(g.numel()), self.rows)
        self.n_x, self.n_g = x.numel(), g.numel()
        # offset b(p) = g_i(x = 0, p) of the simple rows (they are affine in x_j)
        offset = ca.substitute(g[self.rows.tolist()], x, ca.DM.zeros(x.numel()))
        self._offset = ca.Function("simple_bound_offset", [p], [offset])
        from .buffered import Buffered

        self._offset_buf = Buffered(self._offset)  # per solve: no DM conversions

    def reduced(self, g: ca.SX) -> ca.SX:
        return g[self.keep.tolist()]

    def split(self, p: np.ndarray, lbg: np.ndarray, ubg: np.ndarray):
        """Full numeric lbg / ubg -> (lbx, ubx, lbg of the kept rows, ubg of the kept rows, bound rows).

        ``bound rows`` (2, n_x): the simple row that sets each variable's lower / upper bound (-1: none),
        to map multipliers back."""
        b = self._offset_buf(p)[0]
        lo_g, hi_g = lbg[self.rows], ubg[self.rows]
        pos = self.coef > 0
        lo = np.where(pos, (lo_g - b) / self.coef, (hi_g - b) / self.coef)
        hi = np.where(pos, (hi_g - b) / self.coef, (lo_g - b) / self.coef)
        lbx, ubx = np.full(self.n_x, -np.inf), np.full(self.n_x, np.inf)
        np.maximum.at(lbx, self.var, lo)
        np.minimum.at(ubx, self.var, hi)
        which = np.full((2, self.n_x), -1)
        idx = np.arange(len(self.rows))
        at_lo, at_hi = lo == lbx[self.var], hi == ubx[self.var]
        which[0, self.var[at_lo]] = idx[at_lo]
        which[1, self.var[at_hi]] = idx[at_hi]
        return lbx, ubx, lbg[self.keep], ubg[self.keep], which

    def lam_to_full(self, lam_g: np.ndarray, lam_x: np.ndarray, which: np.ndarray) -> np.ndarray:
        """Multipliers of the reduced problem -> multipliers of the full constraint vector.

        A variable's bound multiplier goes to the row that set the active bound (lam_x < 0: the
        lower one, CasADi's sign convention), divided by the row's coefficient (d g_i / d x_j = a)."""
        full = np.zeros(self.n_g)
        full[self.keep] = lam_g
        j = np.flatnonzero(lam_x)
        r = which[np.where(lam_x[j] < 0, 0, 1), j]
        r = np.where(r < 0, which.max(axis=0)[j], r)  # no row on that side (e.g. a one-sided row)
        ok = r >= 0
        full[self.rows[r[ok]]] = lam_x[j[ok]] / self.coef[r[ok]]
        return full

    def lam_from_full(self, lam_g_full: np.ndarray):
        """Full constraint multipliers -> (lam_g of the kept rows, lam_x)."""
        lam_x = np.zeros(self.n_x)
        np.add.at(lam_x, self.var, self.coef * lam_g_full[self.rows])
        return lam_g_full[self.keep], lam_x


def compiler() -> str | None:
    """The C compiler to use (``CC``, else cc / gcc / clang on the PATH), or None."""
    for name in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if name and shutil.which(name):
            return shutil.which(name)
    return None


def enabled() -> bool:
    return os.environ.get(SWITCH_ENV, "1") not in ("0", "false", "no", "off")


def cache_dir() -> Path:
    return Path(os.environ.get(CACHE_ENV) or DEFAULT_CACHE)


def compile_library(solver: ca.Function, name: str, folder: Path | None = None, flags=None,
                    build: bool = True) -> Path | None:
    """The NLP functions of ``solver`` (nlp_f, nlp_g, their derivatives) as a cached shared library.

    Returns its path, or None without a compiler, when compiling fails, or (``build=False``) when
    it is not cached yet."""
    return _cached_build(name, lambda c_file: solver.generate_dependencies(c_file), folder, flags, build)


def compiled_function(fn: ca.Function, folder: Path | None = None) -> ca.Function | None:
    """``fn`` as compiled C (the same numbers to round-off, fewer instructions per evaluation), loaded
    from the cache (compiled on first use), or None: no compiler, compiling turned off, or a failure."""
    if not enabled() or compiler() is None:
        return None
    name = fn.name()
    try:
        lib = _cached_build(name, lambda c_file: fn.generate(c_file), folder)
        return None if lib is None else ca.external(name, str(lib))
    except RuntimeError:
        return None


def _cached_build(name: str, write_source, folder: Path | None = None, flags=None, build: bool = True) -> Path | None:
    """Compile the C file ``write_source(f"{name}.c")`` writes (into the working directory, as CasADi's
    generators do) to ``folder/{name}_{hash}.so``; the hash covers the source, compiler, flags and
    CasADi version, so a changed function gets a new library."""
    cc, flags = compiler(), FLAGS if flags is None else flags
    if cc is None:
        return None
    folder = Path(folder or cache_dir())
    folder.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=folder) as tmp:
        here = os.getcwd()
        try:
            os.chdir(tmp)  # CasADi's code generators write into the working directory
            write_source(f"{name}.c")
        finally:
            os.chdir(here)
        src = Path(tmp) / f"{name}.c"
        key = hashlib.sha256(src.read_bytes() + " ".join((cc, *flags)).encode() + ca.__version__.encode()).hexdigest()[:16]
        lib = folder / f"{name}_{key}.so"
        if lib.exists() or not build:
            return lib if lib.exists() else None
        import fcntl

        with open(folder / f"{name}_{key}.lock", "w") as lock:
            fcntl.flock(lock, fcntl.LOCK_EX)  # a parallel worker may be compiling the same library
            if lib.exists():
                return lib
            out = Path(tmp) / f"{name}.so"
            try:
                subprocess.run([cc, *flags, str(src), "-o", str(out), "-lm"], check=True, capture_output=True,
                               timeout=COMPILE_TIMEOUT)
            except (subprocess.SubprocessError, OSError):
                return None
            os.replace(out, lib)  # atomic: a reader sees the whole library or none
    return lib


def compiled_nlpsol(name: str, nlp: dict, options: dict, folder: Path | None = None) -> ca.Function | None:
    """IPOPT on ``nlp`` (SX, no parameters in the bounds) with compiled NLP functions, or None (no
    compiler, compiling turned off, or a failure): the caller then keeps the interpreted solver."""
    if not enabled() or compiler() is None:
        return None
    try:
        lib = compile_library(ca.nlpsol(name, "ipopt", nlp, options), name, folder)
        return None if lib is None else ca.nlpsol(name, "ipopt", str(lib), options)
    except RuntimeError:
        return None


def cached_library(solver: ca.Function, name: str, folder: Path | None = None) -> Path | None:
    """The cached library of ``solver``'s NLP functions, or None: never compiles."""
    return compile_library(solver, name, folder, build=False)


if __name__ == "__main__":
    # build the jump NLP's library into the cache (what the first ``JumpSolver(compiled=True)`` does)
    import sys
    import time

    from .model import load
    from .solve import JumpSolver

    t0 = time.perf_counter()
    s = JumpSolver(load(sys.argv[1] if len(sys.argv) > 1 else "mini_cheetah"), compiled=True)
    print(f"compiled={s.compiled} in {time.perf_counter() - t0:.1f} s, cache {cache_dir()}")
