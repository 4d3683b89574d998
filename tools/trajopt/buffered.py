"""CasADi functions evaluated through their buffers (``Function.buffer``), for the per-solve calls.

A ``Function`` call from Python converts every argument to a ``DM`` and every result back
(~30 us an argument for the small functions, ~0.1-0.3 ms for the NLP solver's six results of
2000 entries); a buffered evaluation reads and writes preallocated numpy arrays in place. The
numbers are the same: the same function is evaluated, only the conversions are gone (tested).
"""

from __future__ import annotations

import casadi as ca
import numpy as np


class Buffered:
    """``fn`` evaluated on numpy inputs, its outputs written into preallocated arrays.

    ``inputs`` / ``outputs``: the flat (column-major nonzeros) arrays the buffer reads and writes;
    ``__call__(*args)`` copies the args in (any array-like with the input's number of entries, in
    column-major order for matrices: pass ``a.ravel(order="F")`` or use ``set``), runs ``fn`` and
    returns the dense outputs as flat arrays (column-major), overwritten by the next call."""

    def __init__(self, fn: ca.Function):
        self.fn = fn
        self._buf, self._run = fn.buffer()
        self.inputs, self._dense_in = [], []
        for i in range(fn.n_in()):
            sp = fn.sparsity_in(i)
            if not sp.is_dense():
                raise ValueError(f"Buffered({fn.name()}): input {fn.name_in(i)} is sparse")
            a = np.zeros(sp.nnz())
            self._buf.set_arg(i, memoryview(a))
            self.inputs.append(a)
        self.outputs, self._nz, self._find = [], [], []
        for i in range(fn.n_out()):
            sp = fn.sparsity_out(i)
            nz = np.zeros(sp.nnz())
            self._buf.set_res(i, memoryview(nz))
            self._nz.append(nz)
            if sp.is_dense():
                self.outputs.append(nz)
                self._find.append(None)
            else:  # structural zeros: scatter the nonzeros into a dense (column-major) vector
                self.outputs.append(np.zeros(sp.numel()))
                self._find.append(np.asarray(sp.find(), dtype=np.intp))

    def set(self, i: int, value) -> None:
        """Input ``i`` from a matrix (its column-major entries) or a scalar / vector."""
        a = np.asarray(value, dtype=float)
        self.inputs[i][:] = a.ravel(order="F") if a.ndim > 1 else a

    def run(self) -> list[np.ndarray]:
        self._run()
        for nz, out, find in zip(self._nz, self.outputs, self._find):
            if find is not None:
                out[find] = nz
        return self.outputs

    def __call__(self, *args) -> list[np.ndarray]:
        for i, a in enumerate(args):
            self.set(i, a)
        return self.run()

    def stats(self) -> dict:
        """``fn``'s statistics of the buffer's last evaluation (its own memory, not ``fn.stats()``'s)."""
        return self._buf.stats()
