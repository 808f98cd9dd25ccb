"""One stiff-neck rollout recorded every cycle at a given tissue damping (docs/results.md, "The neck's tissue is the
contact"): rollout INDEX of seed 20270101 of the fibrotic necks (scenario.neck_population: stiff_neck), 6 s.

    python scripts/neck_damping_trace.py INDEX NECK_DAMPING OUT.npz

Writes t, the neck's force, the true and the measured ᴱf_z, K1z, the mode and the five factors per cycle, and prints
the force's mean, spread and range per second."""
import sys

import jax
import numpy as np

from hicjax.core import config
from hicjax.cycle import plan
from hicjax.cycle.batch import take

idx, damping, out = int(sys.argv[1]), float(sys.argv[2]), sys.argv[3]
cfg = config.load("configs/default.yaml", {"scenario.neck_population": "stiff_neck", "scenario.neck_damping": damping,
                                           "run.stride": 1, "scenario.duration": 6.0})
pl = plan.make_plan(cfg)
sc, var, key = take(pl.batch(1, 20270101, idx), 0)
_, tr = jax.jit(pl.rollout)(pl.params, sc, var, key)
rec = dict(t=tr.t, f_neck=tr.neck_f_peak, fz=tr.f_contact, fmeas=tr.f_z, K1z=tr.K1[:, 2], mode=tr.mode, a=tr.a)
rec = {k: np.asarray(v) for k, v in rec.items()}
np.savez_compressed(out, **rec)
print(f"rollout {idx}: neck stiffness {float(var.neck_stiffness):.3g} × nominal, damping {float(var.neck_damping):.3g} N s/m")
for t0 in range(1, 6):
    f = rec["f_neck"][(rec["t"] >= t0) & (rec["t"] < t0 + 1)]
    print(f"  [{t0}, {t0 + 1}) s: the neck's force {f.mean():.2f} ± {f.std():.2f} N, {f.min():.2f}–{f.max():.2f} N")
