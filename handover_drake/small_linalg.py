"""Dense linear algebra for the compiled kernels' small matrices (at most 14 x 14), in loops.

Inside a Numba kernel, ``A @ B`` and ``np.linalg.solve`` go out to BLAS and LAPACK: a call each,
with its checks, copies and a large routine tuned for big matrices.  On the contact controller's
~25 such products and four solves a tick, loops over these sizes were measured faster:
hot, the tick's kernel went from 17.7 to 13.6 µs; inside the running hand-over, where the rest
of the diagram keeps evicting the libraries' code from the cache, from about 55 to 35 µs.

The results equal numpy's to rounding (the tests hold them to 1e-12 relative), not bit for bit:
sums are taken in a different order.

Its kernels follow :mod:`handover_drake.kernel_mode`'s pattern: constants through the arguments,
no other module's globals, runnable uncompiled (``HANDOVER_DRAKE_KERNELS=reference``); a cache
holding an edited callee's old code is deleted before use, and ``handover-drake compile``
deletes every cache first.
"""

from __future__ import annotations

import numpy as np

from handover_drake.kernel_mode import kernel


@kernel
def matmul(A, B):  # pragma: no cover (compiled)
    """A @ B for 2-D A (n x k) and B (k x m)."""
    n, k = A.shape
    m = B.shape[1]
    C = np.zeros((n, m))
    for i in range(n):
        for l in range(k):
            a = A[i, l]
            if a != 0.0:  # the kernels' templates and projections are sparse
                for j in range(m):
                    C[i, j] += a * B[l, j]
    return C


@kernel
def matvec(A, x):  # pragma: no cover (compiled)
    """A @ x for 2-D A (n x k) and 1-D x (k)."""
    n, k = A.shape
    y = np.empty(n)
    for i in range(n):
        s = 0.0
        for l in range(k):
            s += A[i, l] * x[l]
        y[i] = s
    return y


@kernel
def solve(A, B):  # pragma: no cover (compiled)
    """A^{-1} B for square A (n x n) and 2-D B (n x m): Gaussian elimination with partial
    pivoting (as LAPACK's dgesv).  A and B are not modified.  A zero pivot (A singular, where
    dgesv reports an error) gives NaN everywhere, in both kernel modes (a compiled division by
    zero would raise instead)."""
    n = A.shape[0]
    U = A.copy()
    X = B.copy()
    m = X.shape[1]
    for c in range(n):
        p = c
        largest = abs(U[c, c])
        for r in range(c + 1, n):
            if abs(U[r, c]) > largest:
                largest = abs(U[r, c])
                p = r
        if p != c:
            for j in range(n):
                U[c, j], U[p, j] = U[p, j], U[c, j]
            for j in range(m):
                X[c, j], X[p, j] = X[p, j], X[c, j]
        pivot = U[c, c]
        if pivot == 0.0:
            X[:, :] = np.nan
            return X
        for r in range(c + 1, n):
            f = U[r, c] / pivot
            if f != 0.0:
                for j in range(c, n):
                    U[r, j] -= f * U[c, j]
                for j in range(m):
                    X[r, j] -= f * X[c, j]
    for c in range(n - 1, -1, -1):
        pivot = U[c, c]
        for j in range(m):
            s = X[c, j]
            for k in range(c + 1, n):
                s -= U[c, k] * X[k, j]
            X[c, j] = s / pivot
    return X


@kernel
def solve_vector(A, b):  # pragma: no cover (compiled)
    """A^{-1} b for square A (n x n) and 1-D b (n); see :func:`solve`."""
    return solve(A, b.copy().reshape((b.shape[0], 1)))[:, 0]
