"""What the controller's own crossings of 20 N are made of: chosen rollouts of the default mix rerun with every
cycle recorded, and per rollout, over its cycles that the attribution books to the controller
(``rollout.neck_force_causes``: its share, the neck's force less the patient's and the doctor's, alone over the
limit), the modes they fall in, the applied K1z as a share of its goal (median and largest), the main-task
spring's own force along the probe axis |K1z x̃1z| at its largest, the neck's force and the patient's share there,
when the first and the last of them fall [s] and when the patient's push (if any) ended [s], and, at the
neck's force's largest, both forces again.  Writes OUT (CSV, one row a rollout) and prints it.

    python scripts/own_crossings.py SEED OUT INDEX[,INDEX…] [KEY=VALUE …]"""
import sys

import jax
import numpy as np

from hicjax.control.modes import MODE_NAMES
from hicjax.core import config
from hicjax.core.helpers import write_csv
from hicjax.cycle import plan
from hicjax.cycle.batch import take

FIELDS = ["rollout", "neck_stiffness", "own_cycles", "modes", "K1z_share_median", "K1z_share_max", "spring_z_peak",
          "neck_force_at", "patient_at", "t_first_own", "t_last_own", "push_end", "neck_force_peak", "patient_at_peak"]


def main(seed: str, out: str, idx: str, *sets: str) -> None:
    cfg = config.load("configs/default.yaml", {"run.stride": 1, **config.parse_overrides(list(sets))})
    pl = plan.make_plan(cfg)
    run, K1g_z, rows = jax.jit(pl.rollout), float(pl.params.controller.K1g[2]), []
    for i in (int(x) for x in idx.split(",")):
        sc, var, key = take(pl.batch(1, int(seed), i), 0)
        tr = jax.tree_util.tree_map(np.asarray, run(pl.params, sc, var, key)[1])
        own = np.flatnonzero(tr.neck_over_cycles[:, 2] > 0)
        if not len(own):
            print(f"rollout {i}: no cycle booked to the controller, skipped", flush=True)
            continue
        spring = np.abs(tr.K1[:, 2] * tr.x1_err[:, 2])
        k = own[np.argmax(spring[own])]
        top, push = int(np.argmax(tr.neck_f_peak)), sc.events["push"]
        share = tr.K1[own, 2] / K1g_z
        rows.append({"rollout": i, "neck_stiffness": round(float(var.neck_stiffness), 3), "own_cycles": len(own),
                     "modes": "+".join(sorted({MODE_NAMES[m] for m in tr.mode[own]})),
                     "K1z_share_median": round(float(np.median(share)), 4),
                     "K1z_share_max": round(float(np.max(share)), 4),
                     "spring_z_peak": round(float(spring[k]), 2), "neck_force_at": round(float(tr.neck_f_peak[k]), 2),
                     "patient_at": round(float(tr.patient_f_peak[k]), 2),
                     "t_first_own": round(float(tr.t[own[0]]), 3), "t_last_own": round(float(tr.t[own[-1]]), 3),
                     "push_end": round(float(push.t0 + push.dur), 3) if bool(push.on) else "",
                     "neck_force_peak": round(float(tr.neck_f_peak[top]), 2),
                     "patient_at_peak": round(float(tr.patient_f_peak[top]), 2)})
        print(*(f"{f}={rows[-1][f]}" for f in FIELDS), flush=True)
    write_csv(out, rows, FIELDS)


if __name__ == "__main__":
    main(*sys.argv[1:])
