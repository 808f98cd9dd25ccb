"""Small dense linear algebra of fixed size (n ≤ 8), written out in elementwise operations.

On a GPU, a batched ``jnp.linalg`` solve, determinant or eigendecomposition of 6×6 matrices is a library
call of its own (cuSOLVER/cuBLAS) that XLA cannot fuse with the arithmetic around it, and at thousands of
rollouts those calls cost more than the arithmetic; these forms fuse into the surrounding kernels.  The same
holds, less severely, for small products: XLA lowers each batched ``dot``/``einsum``/``sum`` to a reduction
that ends a kernel, so a chain of 3×3 and 7×7 products becomes a chain of kernels whose cost at 32k rollouts
is the launch and the round trip to memory, not the arithmetic; ``einsum`` and ``mm`` add the products up
instead, and XLA fuses them with their neighbours.  All are exact (no iteration) and differentiable in both
modes.
"""

from __future__ import annotations

import functools
import itertools
import operator
from typing import Callable

import jax
import jax.numpy as jnp
import numpy as np


def einsum(subscripts: str, *operands: jax.Array) -> jax.Array:
    """``jnp.einsum`` (explicit ``->``, no ellipsis) for small operands, summed by additions: every product of
    the broadcast operands is formed and the summed indices are added up slice by slice, so the result is
    one elementwise expression (no dot or reduce op).  Meant for contractions of a few hundred terms."""
    inputs, out = subscripts.replace(" ", "").split("->")
    terms = inputs.split(",")
    if len(terms) != len(operands):
        raise ValueError(f"einsum {subscripts!r} names {len(terms)} operands, got {len(operands)}")
    if not set(out) <= set("".join(terms)):
        raise ValueError(f"einsum {subscripts!r}: every output index must name an operand's axis")
    summed = sorted(set("".join(terms)) - set(out))
    order = out + "".join(summed)  # the product's axes: the output's, then the summed ones
    prod = None
    for term, x in zip(terms, operands):
        if len(set(term)) != len(term) or x.ndim != len(term):
            raise ValueError(f"einsum operand {term!r} does not match shape {x.shape}")
        x = jnp.transpose(x, sorted(range(len(term)), key=lambda a: order.index(term[a])))
        x = jnp.expand_dims(x, [i for i, c in enumerate(order) if c not in term])
        prod = x if prod is None else prod * x
    for _ in summed:  # add up the last axis, a summed one
        prod = functools.reduce(operator.add, [prod[..., i] for i in range(prod.shape[-1])])
    return prod


def mm(A: jax.Array, B: jax.Array) -> jax.Array:
    """A @ B for small A (m, n) or (n,) and B (n, k) or (n,), summed by additions (see ``einsum``)."""
    return einsum(f"{'i' if A.ndim == 2 else ''}j,j{'k' if B.ndim == 2 else ''}->"
                  f"{'i' if A.ndim == 2 else ''}{'k' if B.ndim == 2 else ''}", A, B)


def fold(op: Callable, x: jax.Array) -> jax.Array:
    """``op`` (jnp.add, jnp.maximum, jnp.minimum, jnp.logical_or, ...) over all entries of a small array, as
    a chain of elementwise ops: () — the sum, max, min or any without a reduce op (see ``einsum``)."""
    return functools.reduce(op, [x[i] for i in np.ndindex(x.shape)])


def safe_norm(x: jax.Array) -> jax.Array:
    """‖x‖ with a zero (not NaN) derivative at x = 0."""
    sq = fold(jnp.add, x**2)
    return jnp.where(sq > 0, jnp.sqrt(jnp.where(sq > 0, sq, 1.0)), 0.0)


@functools.cache
def _minor_levels(n: int) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Laplace-expansion tables for the minors of rows 0..k−1 over every k-subset of n columns, k = 2..n−1.

    Level k lists the k-subsets S (lexicographic) and, for each S and each position t in it, the index of
    S without S_t among the (k−1)-subsets, the column S_t and the sign (−1)^(k−1+t):
      det A[:k, S] = Σ_t (−1)^(k−1+t) A[k−1, S_t] det A[:k−1, S∖S_t].
    """
    levels = []
    prev = {s: i for i, s in enumerate(itertools.combinations(range(n), 1))}
    for k in range(2, n):
        subsets = list(itertools.combinations(range(n), k))
        idx = np.array([[prev[s[:t] + s[t + 1:]] for t in range(k)] for s in subsets], dtype=np.int32)
        col = np.array(subsets, dtype=np.int32)
        sign = np.array([[(-1.0) ** (k - 1 + t) for t in range(k)] for _ in subsets])
        levels.append((idx, col, sign))
        prev = {s: i for i, s in enumerate(subsets)}
    return levels


def cofactors(A: jax.Array) -> jax.Array:
    """z (n,) with z_i = (−1)^i det(A without column i) for A of shape (n−1, n): the generalized cross
    product of A's rows (A z = 0, and z ≠ 0 when A has full rank).

    A polynomial in A, built row by row from the minors of the rows so far (Laplace expansion along the
    newest row): 434 multiply-adds for a 6×7 matrix, against seven 6×6 LU factorizations.
    """
    m, n = A.shape
    if m != n - 1:
        raise ValueError(f"cofactors needs an (n-1, n) matrix, got {A.shape}")
    minors = A[0]
    for k, (idx, col, sign) in enumerate(_minor_levels(n), start=1):
        # a fresh array of A's dtype: jax caches constants of a reused NumPy array, which goes wrong when
        # jax_enable_x64 changes within a process
        minors = sum(sign[:, t].astype(A.dtype) * minors[idx[:, t]] * A[k][col[:, t]] for t in range(k + 1))
    # the (n−1)-subsets in lexicographic order leave out column n−1, n−2, ..., 0
    return minors[::-1] * (-1.0) ** np.arange(n)


def cholesky(A: jax.Array) -> jax.Array:
    """Lower-triangular L (n, n) with L Lᵀ = A for a symmetric positive definite A (n, n), column by column
    (no pivoting: none is needed for a positive definite matrix)."""
    n = A.shape[0]
    cols = []
    for j in range(n):
        s = A[j:, j]
        for i, c in enumerate(cols):  # s −= L[j:, i] L[j, i]
            s = s - c[j:] * c[j]
        c = jnp.concatenate([jnp.zeros(j, A.dtype), s / jnp.sqrt(s[0])])
        cols.append(c)
    return jnp.stack(cols, axis=1)


def cho_solve(L: jax.Array, B: jax.Array) -> jax.Array:
    """X = A⁻¹ B for A = L Lᵀ (L from ``cholesky``), B (n,) or (n, k): forward then back substitution."""
    n = L.shape[0]
    y = []
    for i in range(n):  # L y = B
        r = B[i]
        for j in range(i):
            r = r - L[i, j] * y[j]
        y.append(r / L[i, i])
    x = [None] * n
    for i in reversed(range(n)):  # Lᵀ x = y
        r = y[i]
        for j in range(i + 1, n):
            r = r - L[j, i] * x[j]
        x[i] = r / L[i, i]
    return jnp.stack(x)


def compensated_add(s: jax.Array, c: jax.Array, x: jax.Array) -> tuple[jax.Array, jax.Array]:
    """(s, c) + x in compensated arithmetic (Neumaier's summation, renormalized): the running sum s rounded to
    the float width and the rounding c (|c| ≤ ½ ulp(s)) that float addition left out, so that a sum of N terms
    carries an error of a few ulps of its value rather than one that grows with N."""
    t = s + x
    err = jnp.where(jnp.abs(s) >= jnp.abs(x), (s - t) + x, (x - t) + s)  # exact: t + err = s + x
    c = c + err
    s_new = t + c
    return s_new, c - (s_new - t)
