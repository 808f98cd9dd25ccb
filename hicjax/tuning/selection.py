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
