"""Selection on the validation batch: a candidate's mean objective and, per hard limit, the validation rollouts
that cross it (``Validator``); a candidate is feasible when it crosses no limit in more rollouts than the base
config, and the best feasible one is picked (``better``).  Shared by the gradient run (``tune``) and the
baselines (``search``)."""

from __future__ import annotations

from typing import Callable

import numpy as np

from hicjax.tuning.engines import batch_values
from hicjax.tuning.objective import EVENTS
from hicjax.tuning.tunespec import Tune, TuneError


class Validator:
    """Scores parameters z on the fixed validation batch: the mean objective, and per hard limit the rollouts
    that cross it (``by_event``: each event of objective.EVENTS, a non-finite objective counting as
    ev_nonfinite) and their union (``events``).  ``values`` replaces the per-rollout evaluation (tests)."""

    def __init__(self, tu: Tune, strategy: str, values: Callable | None = None):
        self.tu = tu
        self.batch = tu.plan().batch(tu.val_rollouts, tu.val_seed)
        self.values = values or (lambda z, b: batch_values(tu, z, b, strategy))

    def __call__(self, z) -> dict:
        v, aux = self.values(z, self.batch)
        v = np.asarray(v, float)
        crossed = {k: np.asarray(aux[k]) > 0 if k in aux else np.zeros(v.shape, bool) for k in EVENTS}
        crossed["ev_nonfinite"] = crossed["ev_nonfinite"] | ~np.isfinite(v)
        return {"objective": float(np.nanmean(v)) if np.any(np.isfinite(v)) else float("inf"),
                "events": int(np.sum(np.any(list(crossed.values()), axis=0))),
                "by_event": {k: int(np.sum(x)) for k, x in crossed.items()}}


def feasible(cand: dict, base: dict) -> bool:
    """No hard limit crossed in more validation rollouts than the base config crosses it (each limit apart:
    fewer force-limit crossings do not buy a Franka stop)."""
    if "by_event" not in cand or "by_event" not in base:
        raise TuneError("a saved validation has no per-limit event counts (the tuning directory was written by an "
                        "older hicjax): rerun it with --force")
    return all(cand["by_event"][k] <= base["by_event"][k] for k in EVENTS)


def better(cand: dict, best: dict | None, base: dict) -> bool:
    """A validated candidate replaces the best one when it is feasible against the base config's validation
    ``base`` and has a lower validation objective."""
    return feasible(cand, base) and (best is None or cand["objective"] < best["objective"])


def best_of(records: list[dict], base: dict) -> dict:
    """What a method ships: the validation record with the lowest objective among the base config's ``base`` and
    the method's own ``records`` that are feasible against it (``better``); the base itself when none beats it.
    One rule for every method, the gradient's and the searches'."""
    best = base
    for r in records:
        if r is not base and better(r, best, base):
            best = r
    return best


def shipped(best: dict) -> bool:
    """Whether a method's best is a candidate of its own (not the base config's validation)."""
    return not best.get("base", False)


def events_text(r: dict) -> str:
    """'force/stop/joint/nonfinite' counts of a validation."""
    return "/".join(str(r["by_event"][k]) for k in EVENTS)


RMS_LOSS_MAX = 0.05  # [N] the RMS scan-force error a shipped config may lose against the base config


def held_out_refusals(rows: list[dict], name: str) -> list[str]:
    """Why the candidate ``name`` of a held-out table (tune.evaluate's rows, the base config first, corrected by
    tune.correct_for_methods) may not ship; empty when it may.  It must beat the base config with the interval
    corrected for the methods compared excluding zero, and lose at most RMS_LOSS_MAX of RMS scan-force error
    (FORCE_TOL √term_force_err over the held-out scenarios).  The table reports only: the candidate was picked
    on validation before it is asked."""
    from hicjax.tuning.objective import FORCE_TOL

    base, r = rows[0], next(x for x in rows if x["candidate"] == name)
    why = []
    if not (r["diff_mean"] < 0.0 and r["excludes_zero_corrected"]):
        lo, hi = r["diff_ci_corrected"]
        why.append(f"its objective's difference to the base config, corrected for {len(rows) - 1} methods, "
                   f"{r['diff_mean']:+.3g} [{lo:+.3g}, {hi:+.3g}], does not exclude zero on the better side")
    rms = lambda x: FORCE_TOL * float(np.sqrt(x["term_force_err"]))
    if rms(r) - rms(base) > RMS_LOSS_MAX:
        why.append(f"its RMS scan-force error {rms(r):.3g} N is {rms(r) - rms(base):.3g} N worse than the base "
                   f"config's {rms(base):.3g} N (at most {RMS_LOSS_MAX:g} N)")
    return why
