"""The closed-loop cycle's operations per source file, from its jaxpr (no device needed).

On a GPU, XLA ends a fused kernel at every batched dot and reduce (and a library call: Cholesky, triangular
solve), so their number per cycle bounds the cycle's kernel count from below; at large batches the cycle's
cost follows that count (docs/performance.md).  Counted: every equation inside the rollout's scan body
(one cycle), attributed to the innermost hicjax or MJX source frame that made it.

    python scripts/cycle_ops.py
"""

from __future__ import annotations

import collections

import jax

from hicjax import bench

ENDS_KERNEL = {"dot_general", "reduce_sum", "reduce_max", "reduce_min", "reduce_and", "reduce_or", "reduce_prod",
               "argmin", "argmax", "cumsum", "cholesky", "triangular_solve", "lu", "eigh", "svd", "qr", "sort"}
INDEXING = {"gather", "scatter", "scatter-add", "dynamic_slice", "dynamic_update_slice"}


def _origin(eqn, parent: str) -> str:
    tb = eqn.source_info.traceback
    for f in tb.frames if tb is not None else ():
        if "/hicjax/" in f.file_name:
            return "hicjax/" + f.file_name.split("/hicjax/")[-1]
        if "/mujoco/mjx/" in f.file_name:
            return "mjx"
    return parent  # inside a jitted library function: where it was called


def count(jaxpr) -> dict[str, collections.Counter]:
    """{source file: Counter(primitive name)} over one cycle (the body of the outermost scan)."""
    out = collections.defaultdict(collections.Counter)

    def walk(jp, in_cycle: bool, parent: str):
        for e in jp.eqns:
            where = _origin(e, parent)
            if e.primitive.name == "scan" and not in_cycle:
                walk(e.params["jaxpr"].jaxpr, True, where)
                continue
            if in_cycle:
                out[where][e.primitive.name] += 1
            for v in e.params.values():
                for s in v if isinstance(v, (tuple, list)) else (v,):
                    inner = getattr(s, "jaxpr", s)
                    if hasattr(inner, "eqns"):
                        walk(inner, in_cycle, where)

    walk(jaxpr.jaxpr, False, "?")
    return out


def main() -> None:
    pl, progs = bench.programs(20)
    b = pl.batch(1, 0)
    one = jax.tree_util.tree_map(lambda x: x[0], (b.scenarios, b.variations, b.keys))
    per_file = count(jax.make_jaxpr(progs["closed"])(*one))
    print(f"{'source':24s} {'ops':>6s} {'end a kernel':>13s} {'indexing':>9s}  kernel-ending ops")
    tot = collections.Counter()
    for where, c in sorted(per_file.items(), key=lambda kv: -sum(kv[1][p] for p in ENDS_KERNEL)):
        ends, idx = sum(c[p] for p in ENDS_KERNEL), sum(c[p] for p in INDEXING)
        tot.update({"ops": sum(c.values()), "ends": ends, "idx": idx})
        print(f"{where:24s} {sum(c.values()):6d} {ends:13d} {idx:9d}  "
              + " ".join(f"{p}:{n}" for p, n in c.most_common() if p in ENDS_KERNEL))
    print(f"{'total':24s} {tot['ops']:6d} {tot['ends']:13d} {tot['idx']:9d}")


if __name__ == "__main__":
    main()
