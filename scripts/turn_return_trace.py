"""One rollout of the default mix recorded every cycle (docs/results.md, "A recovery that waits for the neck"):
rollout INDEX of seed 20270101, 12 s, with config overrides KEY=VALUE (e.g. modes.descent_gate=false,
factors.f_lead=0.0).  Prints each interval in which the neck's force is over 20 N, with its peak and modes.

    python scripts/turn_return_trace.py INDEX [KEY=VALUE ...]"""
import sys

import jax
import numpy as np

from hicjax.core import config
from hicjax.cycle import plan
from hicjax.cycle.batch import take

idx = int(sys.argv[1])
cfg = config.load("configs/default.yaml", {"run.stride": 1, **config.parse_overrides(sys.argv[2:])})
pl = plan.make_plan(cfg)
sc, var, key = take(pl.batch(1, 20270101, idx), 0)
_, tr = jax.jit(pl.rollout)(pl.params, sc, var, key)
t, f, mode = np.asarray(tr.t), np.asarray(tr.neck_f_peak), np.asarray(tr.mode)
edges = np.flatnonzero(np.diff(np.r_[0, (f > 20.0).astype(int), 0]))
print(f"rollout {idx}: neck stiffness {float(var.neck_stiffness):.3g} × nominal; the neck's force peaks at {f.max():.1f} N")
for a, b in zip(edges[::2], edges[1::2]):
    print(f"  over 20 N {t[a]:.3f}–{t[b - 1]:.3f} s, peak {f[a:b].max():.1f} N, modes {sorted(set(mode[a:b].tolist()))}")
