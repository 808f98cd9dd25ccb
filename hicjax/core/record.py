"""Recording: a rollout's per-cycle records folded into windows of ``stride`` cycles inside one ``lax.scan``.

A record type is a NamedTuple whose fields declare their window aggregation in their annotation:
``Last`` (the value at the window's last cycle), ``Peak`` (the window's maximum), ``Least`` (its minimum),
``Count`` and ``Sum`` (the window's sum: counts of events, sums of a quantity) and ``Mean`` (the window's mean).  ``scan`` runs a cycle function over all cycles
and returns the final carry and one record per window, shapes (T, ...) with T = cycles / stride.

The buffers of the whole record live in the scan's carry and each cycle writes its window's row: nested
scans (an inner one per window) ran ~30× slower per cycle on the CPU backend (docs/performance.md), and unrolling the
inner one compiled for minutes.
"""

from __future__ import annotations

import typing
from typing import Annotated, Callable

import jax
import jax.numpy as jnp

Last = Annotated[jax.Array, "last"]
Peak = Annotated[jax.Array, "max"]
Count = Annotated[jax.Array, "sum"]  # counts of events
Sum = Annotated[jax.Array, "sum"]  # sums of a quantity (a mean is a Sum over a Count)
Least = Annotated[jax.Array, "min"]
Mean = Annotated[jax.Array, "mean"]


def aggregation(record_type: type) -> dict[str, str]:
    """{field: "last" | "max" | "min" | "sum" | "mean"} of a record type."""
    hints = typing.get_type_hints(record_type, include_extras=True)
    out = {}
    for name in record_type._fields:
        meta = getattr(hints[name], "__metadata__", ())
        if not meta:
            raise TypeError(f"{record_type.__name__}.{name} declares no aggregation (Last, Peak, Least, Count or Mean)")
        out[name] = meta[0]
    return out


def _fold(how: str, acc, x, first):
    if how == "max":
        return jnp.where(first, x, jnp.maximum(acc, x))
    if how == "min":
        return jnp.where(first, x, jnp.minimum(acc, x))
    if how in ("sum", "mean"):  # a mean is summed here and divided by the stride at the end
        return jnp.where(first, x, acc + x)
    return x


def scan(cycle: Callable, carry0, steps: int, stride: int, record_type: type, *, remat: bool = False,
         grad_window: int = 0):
    """Runs ``cycle(carry, k) -> (carry, record)`` for k = 0 … steps − 1 and folds the records by window.

    remat: ``jax.checkpoint`` each cycle (reverse-mode gradients keep one carry per cycle).
    grad_window: > 0 cuts the carry's gradient every this many cycles (truncated backpropagation).
    Returns (final carry, record_type of (steps // stride, ...) arrays).
    """
    how = aggregation(record_type)
    rec0 = jax.eval_shape(lambda c: cycle(c, jnp.int32(0))[1], carry0)
    bufs = {n: jnp.zeros((steps // stride,) + x.shape, x.dtype) for n, x in rec0._asdict().items()}
    acc0 = {n: jnp.zeros(x.shape, x.dtype) for n, x in rec0._asdict().items()}

    def body(state, k):
        carry, acc, bufs = state
        if grad_window:
            cut = (k % grad_window) == 0
            carry = jax.tree_util.tree_map(lambda x: jnp.where(cut, jax.lax.stop_gradient(x), x), carry)
        carry, rec = cycle(carry, k)
        first = (k % stride) == 0
        acc = {n: _fold(how[n], acc[n], x, first) for n, x in rec._asdict().items()}
        w = k // stride
        bufs = {n: b.at[w].set(acc[n]) for n, b in bufs.items()}
        return (carry, acc, bufs), None

    (final, _, bufs), _ = jax.lax.scan(jax.checkpoint(body) if remat else body, (carry0, acc0, bufs),
                                       jnp.arange(steps, dtype=jnp.int32))
    return final, record_type(**{n: b / stride if how[n] == "mean" else b for n, b in bufs.items()})
