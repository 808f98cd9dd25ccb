"""How late the controller yields to a sneeze: per rollout, the time from the neck force's rise to the attenuation of
k_d1 (the applied main-task stiffness along the probe axis, K1z) by a_f, split into the links of the chain
    true ᴱf_z → F/T reading (noise, 1st-order low-pass) → a_f → K1z target → √k filter → tank → K1z applied,
and the controller's press K1z·x̃1z at the neck force's peak against what it would be if K1z followed a_f of the
true force at once.  Writes OUT/latency.json (per rollout) and prints the Markdown table of docs/results.md.

Each link's delay is the time between two stiffness curves crossing the same level, halfway between K1z before the
sneeze and its least value during it (of the ideal curve):
  - the F/T's: K1z target from a_f(true ᴱf_z) (computed here) against K1z target from the recorded a_f;
  - the √k filter's: that target filtered (stiffness.filtered, the rollout's time constants, computed here) against
    the target;
  - the tank's: K1z applied (recorded) against the filtered target (0 when the tank applies every decrease at once).
    python scripts/sneeze_latency.py N OUT [KEY=VALUE ...]
(KEY=VALUE: config overrides on top of the sneeze-only scenario, e.g. controller.stiffness_filter=0.005)"""
import json
import os
import sys

import jax.numpy as jnp
import numpy as np

from hicjax.control import factors, modes, stiffness
from hicjax.core import config
from hicjax.cycle import plan
from hicjax.cycle.batch import run_batch

SNEEZE_ONLY = {  # a quiet patient who sneezes once, 1.5-4.5 s in, during a 4 s scan; every record cycle kept
    "scenario.duration": 6.0, "scenario.scan_T": 4.0, "scenario.sneeze.prob": 1.0,
    **{f"scenario.{e}.prob": 0.0 for e in ("push", "sway", "lean", "turn", "grasp", "approach", "contact")},
    "run.stride": 1,
}


def _crossing(t, x, level, after):
    """The first time ≥ after at which x falls to or below level (linear between cycles); nan if never."""
    i = np.flatnonzero((t >= after) & (x <= level))
    if len(i) == 0 or i[0] == 0:
        return np.nan
    j = i[0]
    return t[j - 1] + (t[j] - t[j - 1]) * (x[j - 1] - level) / (x[j - 1] - x[j] + 1e-12)


def _filtered(K_target, K0, T_fall, T_rise, dt):
    out, K = np.empty_like(K_target), K0
    for i, k in enumerate(K_target):
        K = float(stiffness.filtered(jnp.asarray(k), jnp.asarray(K), T_fall, T_rise, dt))
        out[i] = K
    return out


def main(n: str, out: str, *sets: str) -> None:
    cfg = config.load("configs/default.yaml", {**SNEEZE_ONLY, **config.parse_overrides(list(sets))})
    pl = plan.make_plan(cfg)
    b = pl.batch(int(n), cfg.run.seed)
    tr = run_batch(pl.rollout, pl.params, b, strategy="loop")
    fp, c = pl.params.factors, cfg.controller
    K1g_z, dt = float(pl.params.controller.K1g[2]), pl.spec.dt
    ev = b.scenarios.events["sneeze"]
    rows = []
    for r in range(int(n)):
        t, t0, dur = np.asarray(tr.t[r]), float(ev.t0[r]), float(ev.dur[r])
        scanning_before = np.asarray(tr.mode[r])[np.searchsorted(t, t0) - 1] == modes.SCANNING
        a_h, a_f_meas = np.asarray(tr.a[r][:, 0]), np.asarray(tr.a[r][:, 2])
        f_true, f_neck = np.asarray(tr.f_contact[r]), np.asarray(tr.neck_f_peak[r])
        a_f_true = np.asarray(factors.a_f(jnp.asarray(f_true), fp))
        K_ideal = (1 - a_h) * (1 - a_f_true) * K1g_z  # the target if a_f saw the true force at once
        K_target = (1 - a_h) * (1 - a_f_meas) * K1g_z
        K_applied = np.asarray(tr.K1[r][:, 2])
        i0, i1 = np.searchsorted(t, t0), np.searchsorted(t, t0 + dur + 0.2)
        K_filt = np.concatenate([K_applied[:i0], _filtered(K_target[i0:i1], K_applied[i0 - 1], c.stiffness_filter,
                                                           c.stiffness_rise, dt)])
        pre = slice(max(i0 - 50, 0), i0)
        K_pre, K_min = float(np.mean(K_ideal[pre])), float(np.min(K_ideal[i0:i1]))
        level = 0.5 * (K_pre + K_min)
        times = {name: _crossing(t[:i1], x[:i1], level, t0) for name, x in
                 (("ideal", K_ideal), ("target", K_target), ("filtered", K_filt), ("applied", K_applied))}
        k_peak = i0 + int(np.argmax(f_neck[i0:i1]))
        x1z = np.asarray(tr.x1_err[r][:, 2])
        rows.append({
            "rollout": r, "t0": t0, "dur": dur, "mag": float(ev.mag[r]), "scanning": bool(scanning_before),
            "f_pre": float(np.mean(f_neck[pre])), "f_peak": float(f_neck[k_peak]), "K_pre": K_pre, "K_min": K_min,
            "attenuation": (K_pre - K_min) / K_pre if K_pre > 0 else 0.0,
            "delay_ft_ms": 1e3 * (times["target"] - times["ideal"]),
            "delay_filter_ms": 1e3 * (times["filtered"] - times["target"]),
            "delay_tank_ms": 1e3 * (times["applied"] - times["filtered"]),
            "delay_total_ms": 1e3 * (times["applied"] - times["ideal"]),
            "press_peak": float(-K_applied[k_peak] * x1z[k_peak]),  # the spring's push along the probe axis [N]
            "press_ideal": float(-K_ideal[k_peak] * x1z[k_peak]),
            "over_s": float(dt * np.sum(f_neck[i0:i1] > cfg.scenario.force_limit)),
        })
    os.makedirs(out, exist_ok=True)
    with open(os.path.join(out, "latency.json"), "w") as fh:
        json.dump({"n": int(n), "seed": cfg.run.seed, "overrides": list(sets), "rows": rows}, fh, indent=1, default=float)
    ok = [x for x in rows if x["scanning"] and x["attenuation"] > 0.2 and np.isfinite(x["delay_total_ms"])]
    print(f"{len(ok)} of {n} rollouts sneeze while scanning with K1z attenuated by > 20 % ({' '.join(sets)})")
    print("| link | median delay [ms] | 10–90 % [ms] |\n|---|---|---|")
    for k, name in (("delay_ft_ms", "F/T reading (noise, low-pass)"), ("delay_filter_ms", "√k filter"),
                    ("delay_tank_ms", "tank"), ("delay_total_ms", "total")):
        v = np.array([x[k] for x in ok])
        print(f"| {name} | {np.median(v):.1f} | {np.percentile(v, 10):.1f} – {np.percentile(v, 90):.1f} |")
    for k in ("f_peak", "press_peak", "press_ideal", "over_s"):
        v = np.array([x[k] for x in ok])
        print(f"{k}: mean {v.mean():.3g}, max {v.max():.3g}")


if __name__ == "__main__":
    main(*sys.argv[1:])
