"""What the commands (run, sweep, tune, bench, report, render) share: reading YAML specs, resolving paths,
suggesting close keys, digests, atomic writes, CSV tables and progress lines.  Nothing here is traced.
"""

from __future__ import annotations

import argparse
import csv
import difflib
import hashlib
import io
import json
import math
import os
import shutil
import sys
import threading
from typing import Iterable

import yaml


def suggest(key, valid: Iterable[str], n: int = 3) -> str:
    """"did you mean a, b?" for the valid names close to ``key``, else the list of valid names."""
    valid = list(valid)
    close = difflib.get_close_matches(str(key), valid, n=n, cutoff=0.5)
    return f"did you mean {', '.join(close)}?" if close else f"valid: {', '.join(valid)}"


def read_yaml(path: str, what: str, error: type[Exception], where: str = "sweeps/"):
    """The YAML document of a file (safe loading: a file can never run code); ``error`` says what is wrong."""
    if not os.path.isfile(path):
        raise error(f"{what} {path!r} does not exist ({where} has the shipped ones)")
    with open(path) as fh:
        try:
            return yaml.safe_load(fh)
        except yaml.YAMLError as e:
            raise error(f"{what} {path!r} is not valid YAML: {e}") from None


def resolve_path(path: str, spec_path: str | None, error: type[Exception]) -> str:
    """A base config path as given, else relative to the spec's folder or its parent (the repository)."""
    tried = [path]
    if not os.path.isabs(path) and spec_path:
        d = os.path.dirname(os.path.abspath(spec_path))
        tried += [os.path.join(d, path), os.path.join(os.path.dirname(d), path)]
    for p in tried:
        if os.path.isfile(p):
            return p
    raise error(f"base config {path!r} does not exist (looked at {', '.join(tried)})")


def digest(obj) -> str:
    """A short content digest of a JSON-serializable object (identifies a spec on resume)."""
    return hashlib.sha256(json.dumps(obj, sort_keys=True).encode()).hexdigest()[:16]


def is_writer() -> bool:
    """Under ``jax.distributed`` every process holds the same results and only process 0 writes."""
    import jax

    return jax.process_index() == 0


def atomic_write(path: str, text: str) -> None:
    """Writes text to path through a temporary file and a rename (never a half-written file); only on
    the writing process."""
    if not is_writer():
        return
    tmp = path + ".tmp"
    with open(tmp, "w") as fh:
        fh.write(text)
    os.replace(tmp, path)


def unique_path(path: str) -> str:
    """``path``, or ``path-2``, ``path-3``, … : the first that does not exist."""
    n, out = 2, path
    while os.path.exists(out):
        out, n = f"{path}-{n}", n + 1
    return out


def claim_dir(out: str, *, force: bool, digest_: str | None = None, outputs: tuple = ()) -> bool:
    """Makes ``out`` the output directory of a command.  An absent or empty directory is created; a directory
    whose spec.yaml carries ``digest_`` is this command's own and is resumed (returns True); anything else is
    refused, unless ``force``: then the files a command writes (``outputs``, and spec.yaml) are removed first.
    Returns whether the directory is resumed."""
    if os.path.isdir(out) and os.listdir(out):
        spec = os.path.join(out, "spec.yaml")
        if digest_ is not None and os.path.isfile(spec):
            with open(spec) as fh:
                old = (yaml.safe_load(fh) or {}).get("digest")
            if old == digest_:
                return True
        if not force:
            what = ", ".join(sorted(os.listdir(out))[:5])
            raise FileExistsError(
                f"--out {out!r} is not empty (it holds {what}{', …' if len(os.listdir(out)) > 5 else ''})"
                + (" and is not this command's own directory to resume" if digest_ is not None else "")
                + "; choose another --out, or add --force to replace its results")
        for name in (*outputs, "spec.yaml"):
            path = os.path.join(out, name)
            if os.path.isdir(path):
                shutil.rmtree(path)
            elif os.path.exists(path):
                os.remove(path)
    os.makedirs(out, exist_ok=True)
    return False


def _cell(v):
    return json.dumps(v) if isinstance(v, (list, dict)) else v


def write_csv(path: str, rows: list[dict], fields: list[str]) -> None:
    """rows as CSV (lists and dicts as JSON), written atomically."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=fields)
    w.writeheader()
    w.writerows([{k: _cell(r.get(k, "")) for k in fields} for r in rows])
    atomic_write(path, buf.getvalue())


def parse_cell(v: str):
    """A CSV cell back to its value: JSON (numbers, lists, true/false), Python's True/False and nan."""
    if v in ("True", "False"):
        return v == "True"
    digits = v[1:] if v[:1] == "-" else v
    if digits.isascii() and digits.isdigit() and (digits == "0" or digits[0] != "0"):  # json.loads is 5× slower
        return int(v)
    if v[:1] in "-.0123456789nN" and v[:1]:
        try:
            return float(v)
        except ValueError:
            pass
    try:
        return json.loads(v)
    except (json.JSONDecodeError, TypeError):
        pass
    try:
        return float(v)
    except ValueError:
        return v


def read_csv(path: str, columns=None) -> list[dict]:
    """The rows of a CSV written by ``write_csv``, cells parsed (``parse_cell``); ``.xz`` compressed alike.
    ``columns``: only these (a KeyError names the first the file lacks), for a large table read in part."""
    import lzma

    with (lzma.open(path, "rt", newline="") if path.endswith(".xz") else open(path, newline="")) as fh:
        reader = csv.DictReader(fh)
        keep = list(reader.fieldnames or ()) if columns is None else list(columns)
        missing = [k for k in keep if k not in (reader.fieldnames or ())]
        if missing:
            raise KeyError(f"{path} has no column {missing[0]!r} (it has {len(reader.fieldnames or ())} columns)")
        return [{k: parse_cell(r[k]) for k in keep} for r in reader]


SEED_MAX = 2**32 - 1  # jax.random.PRNGKey keeps a seed's low 32 bits in 32-bit mode: 2**32 + 5 draws seed 5's scenarios


def seed_problem(seed, key: str, offset: int = 0) -> str:
    """What is wrong with a scenario seed (an empty string when nothing): an integer in [0, SEED_MAX] whose
    derived seeds (``offset`` above it) stay in range too."""
    if isinstance(seed, bool) or not isinstance(seed, int):
        return f"{key}: expected an integer seed, got {seed!r}"
    if not 0 <= seed <= SEED_MAX - offset:
        return (f"{key}: must lie in [0, {SEED_MAX - offset}], got {seed} (JAX draws from a seed's low 32 bits, so a "
                f"larger one would repeat a smaller one's scenarios" + (f"; {offset} above it are derived" if offset else "")
                + ")")
    return ""


def check_output_path(path: str, flag: str, *, file: bool = False) -> None:
    """Refuses, before anything runs or is written, an output path that cannot be made: a folder (with ``file``, the
    folder of a file) below an existing file, a file where a folder is asked for (or the reverse), or a folder this
    user may not write in.  Raises ValueError naming ``flag``."""
    target = os.path.abspath(path)
    if file:
        if os.path.isdir(target):
            raise ValueError(f"{flag} {path!r} is a folder; give a file name")
        target = os.path.dirname(target)
    elif os.path.exists(target) and not os.path.isdir(target):
        raise ValueError(f"{flag} {path!r} is a file, not a folder; choose another {flag}")
    probe = target
    while not os.path.exists(probe):
        probe = os.path.dirname(probe)
    if not os.path.isdir(probe):
        raise ValueError(f"{flag} {path!r}: {probe!r} is a file, so no folder can be made below it; choose another {flag}")
    if not os.access(probe, os.W_OK | os.X_OK):
        raise ValueError(f"{flag} {path!r}: this user may not write in {probe!r}; choose another {flag}")


def nonnegative_int(text: str) -> int:
    """An argparse type: an integer ≥ 0 (an index: Python's negative indices would pick from the end silently)."""
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if n < 0:
        raise argparse.ArgumentTypeError(f"must be 0 or more, got {n}")
    return n


def positive_int(text: str) -> int:
    """An argparse type: an integer ≥ 1."""
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {n}")
    return n


def positive_float(text: str) -> float:
    """An argparse type: a finite number > 0."""
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not (math.isfinite(x) and x > 0):
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {text}")
    return x


class Progress:
    """A progress display (tqdm) for a long run, a callback (done, total): until the first item is done it says
    what the wait is (``waiting``, e.g. "compiling the rollout"), then the items with their rate and an ETA from
    the items after the first (the compile left out; shown as unknown, never NaN, until it can be estimated).
    Silent where the stream is not a terminal (a log file, a pipe, a CI job) unless ``enabled`` says so."""

    def __init__(self, label: str, *, unit: str = "rollouts", waiting: str = "compiling the rollout",
                 stream=None, enabled: bool | None = None):
        from tqdm import tqdm

        self._tqdm, self.label, self.unit = tqdm, label, unit
        self.stream = sys.stderr if stream is None else stream
        self.enabled = self.stream.isatty() if enabled is None else enabled
        self.bar = tqdm(total=None, desc=f"{label}: {waiting}…", bar_format="{desc} {elapsed}", file=self.stream,
                        disable=not self.enabled, leave=False)
        self.started = False

    def __call__(self, done: int, total: int) -> None:
        if not self.started:  # the first item: the wait is over, the rate counts from here
            self.bar.close()
            self.bar = self._tqdm(total=total, initial=done, desc=self.label, unit=self.unit.rstrip("s") or self.unit,
                                  file=self.stream, disable=not self.enabled, dynamic_ncols=True)
            self.started = True
        else:
            self.bar.update(done - self.bar.n)
        if done >= total:
            self.bar.close()


class Counter:
    """A thread-safe count of finished items that reports each new total to a progress callback."""

    def __init__(self, total: int, progress=None, start: int = 0):
        self.total, self.done, self.progress = total, start, progress
        self._lock = threading.Lock()

    def add(self, n: int = 1) -> None:
        with self._lock:
            self.done += n
            if self.progress:
                self.progress(self.done, self.total)
