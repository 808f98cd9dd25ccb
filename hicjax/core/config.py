"""Typed configuration: the sections' defaults in code (``sections``), YAML overrides with dotted keys,
validation."""

from __future__ import annotations

import dataclasses
import math
import os
from typing import Any

import yaml

from hicjax.core.helpers import seed_problem, suggest
from hicjax.core.sections import CAM_LATE_MAX, EVENTS, FAULT_EPISODES_MAX, Config  # noqa: F401 (re-exported)


class ConfigError(ValueError):
    """A configuration problem; the message names the key and what would be valid."""


def fields(obj, prefix: str = "") -> dict:
    """{dotted key: (value, dataclasses.Field)} of every leaf field of a config (or of one section)."""
    out = {}
    for f in dataclasses.fields(obj):
        v = getattr(obj, f.name)
        key = prefix + f.name
        if dataclasses.is_dataclass(v):
            out.update(fields(v, key + "."))
        else:
            out[key] = (v, f)
    return out


def valid_keys() -> list[str]:
    return sorted(fields(Config()))


def static_keys() -> dict[str, str]:
    """{key: why it is static} of the fields that fix the compiled rollout."""
    return {k: f.metadata["static"] for k, (_, f) in fields(Config()).items() if f.metadata.get("static")}


def yaml_number_hint(value) -> str:
    """YAML 1.1 (PyYAML) reads 1.0e5 as text: say how to write it."""
    try:
        float(value)
    except (TypeError, ValueError):
        return ""
    return " (YAML reads an exponent without a sign as text: write 1.0e+5, not 1.0e5)"


def _coerce(key, value, f, current):
    meta = f.metadata
    kind = type(current)
    if kind is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{key}: expected true or false, got {value!r}")
    elif kind is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{key}: expected an integer, got {value!r}")
    elif kind is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{key}: expected a number, got {value!r}" + yaml_number_hint(value))
        value = float(value)
    elif kind is str:
        if not isinstance(value, str):
            raise ConfigError(f"{key}: expected one of {meta['choices']}, got {value!r}")
    elif kind is list:
        if not isinstance(value, list) or len(value) != len(current) or not all(
                isinstance(x, (int, float)) and not isinstance(x, bool) for x in value):
            raise ConfigError(f"{key}: expected a list of {len(current)} numbers, got {value!r}")
        value = [float(x) for x in value]
    vals = value if isinstance(value, list) else [value]
    if meta.get("choices") and value not in meta["choices"]:
        raise ConfigError(f"{key}: {value!r} is not one of {list(meta['choices'])}")
    if meta.get("positive") and any(isinstance(v, (int, float)) and not v > 0 for v in vals):
        raise ConfigError(f"{key}: must be > 0, got {value!r}")
    if meta.get("nonnegative") and any(isinstance(v, (int, float)) and not v >= 0 for v in vals):
        raise ConfigError(f"{key}: must be >= 0 ({meta['doc'].rsplit(';', 1)[-1].strip()}), got {value!r}")
    if meta.get("unit_interval") and any(not 0.0 <= v <= 1.0 for v in vals):
        raise ConfigError(f"{key}: must lie in [0, 1], got {value!r}")
    if any(isinstance(v, float) and not math.isfinite(v) for v in vals):
        raise ConfigError(f"{key}: must be finite, got {value!r}")
    return value


# keys of earlier versions and why they went: a config that still sets one is told what to do
RETIRED = {k: "the probe–neck contact is the neck's tissue since 2026-12-25 (hicjax/sim/tissue.py), with no MuJoCo "
              "contact to set; remove the key" for k in
           ("scenario.neck_tissue", "scenario.friction_cone", "scenario.contact_timeconst")}


def _set(cfg: Config, key: str, value: Any) -> None:
    flat = fields(cfg)
    if key in RETIRED:
        raise ConfigError(f"{key} is retired: {RETIRED[key]}")
    if key not in flat:
        raise ConfigError(f"unknown config key {key!r}; {suggest(key, sorted(flat))}")
    current, f = flat[key]
    value = _coerce(key, value, f, current)
    *path, name = key.split(".")
    obj = cfg
    for p in path:
        obj = getattr(obj, p)
    setattr(obj, name, value)


def dotted(tree: Any, prefix: str = "") -> dict:
    """{'a': {'b': 1}} -> {'a.b': 1}; an event section stays nested until its leaves."""
    if not isinstance(tree, dict):
        return {prefix[:-1]: tree}
    out = {}
    for k, v in tree.items():
        if not isinstance(k, str):
            raise ConfigError(f"config keys must be strings, got {k!r}")
        out.update(dotted(v, f"{prefix}{k}."))
    return out


def apply_overrides(cfg: Config, overrides: dict) -> Config:
    """Applies nested or dotted overrides in place and validates the whole config."""
    for key, value in dotted(overrides).items():
        _set(cfg, key, value)
    validate(cfg)
    return cfg


def validate(cfg: Config) -> None:
    """Checks relations between fields (single fields are checked when set)."""
    f = cfg.factors
    if not f.x_top > f.x_bottom:
        raise ConfigError(f"factors.x_top ({f.x_top}) must be greater than factors.x_bottom ({f.x_bottom})")
    t = cfg.tank
    if not t.T_min < t.T0 <= t.T_max:
        raise ConfigError(f"tank: need T_min < T0 <= T_max, got {t.T_min}, {t.T0}, {t.T_max}")
    s = cfg.sensing
    if not 0.0 <= s.camera_latency < 1.0 / s.camera_rate:
        raise ConfigError(f"sensing.camera_latency must lie in [0, 1/camera_rate = {1 / s.camera_rate:.4f}) s, "
                          f"got {s.camera_latency}")
    fc = cfg.faults
    for name in ("ft_dropout", "cmd_burst", "cam_loss", "cam_late", "cam_ghost"):
        lo, hi = getattr(fc, f"{name}_duration")
        if lo > hi:
            raise ConfigError(f"faults.{name}_duration: low {lo} is above high {hi}")
    from scipy.stats import poisson

    if fc.cam_late_extra > CAM_LATE_MAX:
        raise ConfigError(f"faults.cam_late_extra {fc.cam_late_extra} s is above the {CAM_LATE_MAX} s the camera's "
                          f"delay line holds (core/sections.py CAM_LATE_MAX); lower it")
    for name in ("ft_dropout", "ft_spike", "cmd_burst", "cam_loss", "cam_late", "cam_ghost"):
        mean = getattr(fc, f"{name}_rate") * cfg.scenario.duration / 60.0
        if poisson.sf(FAULT_EPISODES_MAX, mean) > 1e-3:
            raise ConfigError(f"faults.{name}_rate: {getattr(fc, f'{name}_rate')}/min over {cfg.scenario.duration} s "
                              f"would draw more than the {FAULT_EPISODES_MAX} episodes a rollout holds in "
                              f"{poisson.sf(FAULT_EPISODES_MAX, mean):.1%} of rollouts; lower the rate or shorten "
                              f"scenario.duration")
    sc = cfg.scenario
    for name in EVENTS:
        ev = getattr(sc, name)
        for rng in ("onset", "duration", "magnitude"):
            lo, hi = getattr(ev, rng)
            if lo > hi:
                raise ConfigError(f"scenario.{name}.{rng}: low {lo} is above high {hi}")
        if ev.duration[0] <= 0:
            raise ConfigError(f"scenario.{name}.duration must be > 0, got {ev.duration}")
    if sc.known_at[0] > sc.known_at[1]:
        raise ConfigError(f"scenario.known_at: low {sc.known_at[0]} is above high {sc.known_at[1]}")
    for name in ("neck_healthy_range", "neck_fibrotic_range"):
        lo, hi = getattr(sc, name)
        if lo > hi:
            raise ConfigError(f"scenario.{name}: low {lo} is above high {hi}")
    if not sc.neck_healthy_range[0] <= 1.0 <= sc.neck_healthy_range[1]:
        raise ConfigError(f"scenario.neck_healthy_range {sc.neck_healthy_range} must hold the nominal 1.0 (the healthy "
                          "necks are drawn about it)")
    if problem := seed_problem(cfg.run.seed, "run.seed"):
        raise ConfigError(problem)


def parse_overrides(items: list[str]) -> dict:
    """Command-line overrides ``key=value`` → {key: value}, each value read as YAML (``2``, ``1.5e+3``,
    ``true``, ``hard``, ``[1500, 1500, 1500, 100, 100, 100]``); the keys are validated when applied, exactly
    like a YAML file's."""
    out = {}
    for item in items:
        key, eq, text = item.partition("=")
        if not eq or not key.strip():
            raise ConfigError(f"expected an override KEY=VALUE (e.g. controller.K2g=80), got {item!r}")
        try:
            out[key.strip()] = yaml.safe_load(text) if text.strip() else ""
        except yaml.YAMLError as e:
            raise ConfigError(f"override {item!r}: the value is not valid YAML: {e}") from None
    return out


def load(path: str | None = None, overrides: dict | None = None) -> Config:
    """The default config, overridden by a YAML file (safe loading) and then by ``overrides``."""
    cfg = Config()
    if path is not None:
        if not os.path.isfile(path):
            raise ConfigError(f"config file {path!r} does not exist (configs/ has the shipped ones)")
        with open(path) as fh:
            try:
                data = yaml.safe_load(fh) or {}
            except yaml.YAMLError as e:
                raise ConfigError(f"config file {path!r} is not valid YAML: {e}") from None
        if not isinstance(data, dict):
            raise ConfigError(f"config file {path!r} must hold a mapping of keys, got {type(data).__name__}")
        apply_overrides(cfg, data)
    if overrides:
        apply_overrides(cfg, overrides)
    validate(cfg)
    return cfg


def to_dict(cfg: Config) -> dict:
    return dataclasses.asdict(cfg)
