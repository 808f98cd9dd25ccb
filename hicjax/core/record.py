"""Recording: a rollout's per-cycle records folded into windows of ``stride`` cycles inside one ``lax.scan``.

A record type is a NamedTuple whose fields declare their window aggregation in their annotation:
``Last`` (the value at the window's last cycle), ``Peak`` (the window's maximum), ``Least`` (its minimum),
``Count`` and ``Sum`` (the window's sum: counts of events, sums of a quantity) and ``Mean`` (the window's mean).  ``scan`` runs a cycle function over all cycles
and returns the final carry and one record per window, shapes (T, ...) with T = cycles / stride.

The buffers of the whole record live in the scan's carry and each cycle writes its window's row: nested
scans (an inner one per window) ran ~30× slower per cycle on the CPU backend (docs/performance.md), and unrolling the
inner one compiled for minutes.  ``fold=True`` keeps no buffers: the whole rollout is one window (T = 1), the
accumulators alone ride in the carry (a few hundred bytes per rollout, what a sweep needs), and float
sums are compensated (Kahan) so that 10⁴–10⁵ cycles of float32 sum as accurately as the windowed record's sums.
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


def _compensated(how: str, x) -> bool:
    """Float sums are folded with a Kahan compensation term in the folded record."""
    return how in ("sum", "mean") and jnp.issubdtype(x.dtype, jnp.floating)


def _kahan(total, comp, x, first):
    """One compensated addition total + x (comp carries the low-order bits lost so far); restarts at ``first``."""
    y = jnp.where(first, x, x - comp)
    t = jnp.where(first, x, total + y)
    return t, jnp.where(first, jnp.zeros_like(x), (t - total) - y)


def scan(cycle: Callable, carry0, steps: int, stride: int, record_type: type, *, remat: bool = False,
         grad_window: int = 0, fold: bool = False):
    """Runs ``cycle(carry, k) -> (carry, record)`` for k = 0 … steps − 1 and folds the records by window.

    remat: ``jax.checkpoint`` each cycle (reverse-mode gradients keep one carry per cycle).
    grad_window: > 0 cuts the carry's gradient every this many cycles (truncated backpropagation).
    fold: the whole rollout as one window (no per-window buffers; float sums compensated).
    Returns (final carry, record_type of (steps // stride, ...) arrays; (1, ...) with ``fold``).
    """
    how = aggregation(record_type)
    rec0 = jax.eval_shape(lambda c: cycle(c, jnp.int32(0))[1], carry0)
    window = steps if fold else stride
    bufs = {} if fold else {n: jnp.zeros((steps // stride,) + x.shape, x.dtype) for n, x in rec0._asdict().items()}
    acc0 = {n: jnp.zeros(x.shape, x.dtype) for n, x in rec0._asdict().items()}
    comp0 = {n: jnp.zeros(x.shape, x.dtype) for n, x in rec0._asdict().items() if fold and _compensated(how[n], x)}

    def body(state, k):
        carry, acc, comp, bufs = state
        if grad_window:
            cut = (k % grad_window) == 0
            carry = jax.tree_util.tree_map(lambda x: jnp.where(cut, jax.lax.stop_gradient(x), x), carry)
        carry, rec = cycle(carry, k)
        first = (k % window) == 0
        new, comp = {}, dict(comp)
        for n, x in rec._asdict().items():
            if n in comp:
                new[n], comp[n] = _kahan(acc[n], comp[n], x, first)
            else:
                new[n] = _fold(how[n], acc[n], x, first)
        w = k // stride
        bufs = {n: b.at[w].set(new[n]) for n, b in bufs.items()}
        return (carry, new, comp, bufs), None

    (final, acc, _, bufs), _ = jax.lax.scan(jax.checkpoint(body) if remat else body, (carry0, acc0, comp0, bufs),
                                            jnp.arange(steps, dtype=jnp.int32))
    if fold:
        bufs = {n: x[None] for n, x in acc.items()}
    return final, record_type(**{n: b / window if how[n] == "mean" else b for n, b in bufs.items()})
