"""The compile cache: compiled jobs and the planner's work on their goals, on disk, keyed by content.

Two kinds of entry, each one file:

``job-<key>.json``
    A whole compiled job. The key digests everything the compile reads — the job, its layout, every part
    (file contents as validated, and the mesh as loaded), the compile options — and the code that compiles
    (:func:`code_digest`: the package version and the source of ``cell.model``, ``cell.plan`` and
    ``cell.task``). An unchanged job is read back in milliseconds.
``goal-<key>.json``
    What one goal needs that its scene does not change — the planner's ẏ windows (and the grid margins
    computed), the release of every ẏ probed, the plans and scores made — and what the sweeps of its flights
    found of each body they met (:class:`~cell.task.geometry.clearance.BodyVerdict`, by the body's digest).
    The key digests the nominal model, the goal (x, y, φ), the part's flying outline, the braked arm's
    settings and the code. So an edited job recompiles what the edit touches: a moved nest plans its own
    goal again, and the other goals keep their plans and sweep their flights only against the body that moved
    (whose digest changed); if that changes none of their windows, the planner is not called for them at all.

Nothing read is trusted: an entry is a header line (format, code digest, kind, key, the SHA-256 of the
payload line) and a payload line of JSON, decoded into a fixed set of ``cell`` types only (no pickle, no code).
An entry that cannot be read, does not match its name or the code, fails its digest or does not decode is
ignored with a warning (and overwritten); a missing one is a plain miss.

Where: ``$CELL_CACHE_DIR`` if set, else ``.cell-cache/`` in the job's project folder (the folder holding its
``parts``/``layouts``/``tasks``; :func:`cell.task.files.paths.project_root`). The folder holds a ``.gitignore``
of ``*`` and a ``CACHEDIR.TAG``, so that neither git nor backup tools take it. It is bounded: after each write
the least recently used entries are removed until it holds at most ``$CELL_CACHE_MAX_MB`` (default 256) MB.
A folder that cannot be made or written turns the cache off with one warning. ``cell compile|run|sweep
--no-cache`` skip it.
"""

from __future__ import annotations

import dataclasses
import enum
import hashlib
import json
import os
import tempfile
import warnings
from functools import lru_cache
from pathlib import Path

import numpy as np

from cell.plan.result import (ConstraintReport, Optimality, PlanFailure, PlanResult, PlanStatus, Release, Samples,
                              SolverStats, StartRecord, StartSearch, Trajectory)

from ..geometry.clearance import Body, BodyClearance, BodyVerdict, ClearanceReport

FORMAT = 1
MAX_MB = 256
FOLDER = ".cell-cache"


class CacheWarning(UserWarning):
    """A cache entry was ignored, or the cache could not be used."""


# --------------------------------------------------------------------------- what the code is


@lru_cache(maxsize=1)
def code_digest() -> str:
    """A digest of the package's version (its ``__init__``) and the source of every module a compile runs."""
    root = Path(__file__).resolve().parents[2]  # the cell package
    h = hashlib.sha256()
    for package in ("__init__.py", "model", "plan", "task", "limits.py", "json_numbers.py"):
        path = root / package
        files = sorted(path.rglob("*.py")) if path.is_dir() else [path]
        for f in files:
            h.update(str(f.relative_to(root)).encode())
            h.update(f.read_bytes())
    return h.hexdigest()[:32]


# --------------------------------------------------------------------------- the codec


_TYPES: dict[str, type] = {}


def register(*kinds: type) -> None:
    """Let the cache store and build these dataclasses and enums (only those: nothing else is ever constructed)."""
    for kind in kinds:
        _TYPES[kind.__name__] = kind


def _registry() -> dict[str, type]:
    return _TYPES


register(ConstraintReport, Optimality, PlanFailure, PlanResult, PlanStatus, Release, Samples, SolverStats, StartRecord,
         StartSearch, Trajectory, Body, BodyClearance, BodyVerdict, ClearanceReport)


def encode(value):
    """A JSON-ready form of ``value`` (numbers exact), for the types a compile's results are made of."""
    if value is None or isinstance(value, (bool, str, int)) and not isinstance(value, enum.Enum):
        return value
    if isinstance(value, float):
        return value
    if isinstance(value, enum.Enum):
        return {"__enum__": type(value).__name__, "value": value.value}
    if isinstance(value, np.ndarray):
        return {"__nd__": value.dtype.str, "shape": list(value.shape), "data": value.ravel().tolist()}
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, tuple):
        return {"__tuple__": [encode(v) for v in value]}
    if isinstance(value, list):
        return [encode(v) for v in value]
    if isinstance(value, dict) or hasattr(value, "items") and hasattr(value, "keys"):
        return {"__map__": [[encode(k), encode(v)] for k, v in value.items()]}
    if dataclasses.is_dataclass(value) and type(value).__name__ in _registry():
        return {"__type__": type(value).__name__,
                "fields": {f.name: encode(getattr(value, f.name)) for f in dataclasses.fields(value)}}
    raise TypeError(f"the compile cache cannot store a {type(value).__name__}")


def decode(data):
    """The value :func:`encode` made; ValueError for anything it could not have made."""
    if data is None or isinstance(data, (bool, str, int, float)):
        return data
    if isinstance(data, list):
        return [decode(v) for v in data]
    if not isinstance(data, dict):
        raise ValueError(f"unexpected {type(data).__name__}")
    if "__nd__" in data:
        array = np.array(data["data"], dtype=np.dtype(data["__nd__"]))
        return array.reshape([int(n) for n in data["shape"]])
    if "__tuple__" in data:
        return tuple(decode(v) for v in data["__tuple__"])
    if "__map__" in data:
        return {_key(decode(k)): decode(v) for k, v in data["__map__"]}
    registry = _registry()
    if "__enum__" in data:
        kind = registry.get(data["__enum__"])
        if kind is None or not issubclass(kind, enum.Enum):
            raise ValueError(f"unknown enum {data['__enum__']!r}")
        return kind(data["value"])
    if "__type__" in data:
        kind = registry.get(data["__type__"])
        if kind is None or not dataclasses.is_dataclass(kind):
            raise ValueError(f"unknown type {data['__type__']!r}")
        names = {f.name for f in dataclasses.fields(kind)}
        given = data["fields"]
        if set(given) != names:
            raise ValueError(f"{kind.__name__} with fields {sorted(given)}, not {sorted(names)}")
        obj = object.__new__(kind)
        for name in names:  # as stored: no __init__ to re-derive (or re-check) anything
            object.__setattr__(obj, name, decode(given[name]))
        return obj
    raise ValueError("an object of no known kind")


def _key(k):
    return tuple(k) if isinstance(k, list) else k


def digest_of(*parts) -> str:
    """A digest of values (exact: every float by its bits; any dataclass by its fields)."""
    text = json.dumps([_canonical(p) for p in parts], sort_keys=True, allow_nan=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:40]


def _canonical(value):
    """:func:`encode` for digests: the same, for dataclasses of any kind too (a digest is never decoded)."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {"__type__": type(value).__qualname__,
                "fields": {f.name: _canonical(getattr(value, f.name)) for f in dataclasses.fields(value)}}
    if isinstance(value, (tuple, list)):
        return [_canonical(v) for v in value]
    if isinstance(value, dict) or hasattr(value, "items") and hasattr(value, "keys"):
        return [[_canonical(k), _canonical(v)] for k, v in value.items()]
    return encode(value)


# --------------------------------------------------------------------------- keys


def part_content(part) -> tuple:
    """What of a loaded part a compile reads: its file as validated and its mesh as loaded."""
    mesh = part.mesh
    return (part.data.model_dump_json(), np.asarray(mesh.vertices, float), np.asarray(mesh.faces, np.int64))


def job_key(job, options) -> str:
    """The key of a whole compiled job (see the module docstring)."""
    layout = job.layout
    fixtures = [(name, part_content(p)) for name, p in sorted(layout.fixture_parts.items())]
    parts = [(name, part_content(p)) for name, p in sorted(job.parts.items())]
    return digest_of("job", code_digest(), job.data.model_dump_json(), layout.data.model_dump_json(), fixtures, parts,
                     options)


def goal_key(model, goal, pieces, arm, options) -> str:
    """The key of one goal's planner work and sweep verdicts (see the module docstring)."""
    arm_settings = None if arm is None else (arm.plate, arm.raised, arm.brake_fraction, arm.required)
    return digest_of("goal", code_digest(), model, [float(v) for v in goal], [np.asarray(p, float) for p in pieces],
                     arm_settings, options)


# --------------------------------------------------------------------------- the folder


class CompileCache:
    """Entries in one folder (see the module docstring); every method is safe to call on a broken folder."""

    def __init__(self, folder: Path, max_bytes: int | None = None):
        self.folder = Path(folder)
        self.max_bytes = max_bytes if max_bytes is not None else _max_bytes()
        self.hits = self.misses = 0
        self._usable: bool | None = None

    @classmethod
    def for_job(cls, job) -> CompileCache:
        """The cache of a job: ``$CELL_CACHE_DIR``, else ``.cell-cache/`` in its project folder."""
        from ..files.paths import project_root

        env = os.environ.get("CELL_CACHE_DIR")
        return cls(Path(env) if env else project_root(Path(job.path).parent) / FOLDER)

    def _ready(self) -> bool:
        if self._usable is None:
            try:
                self.folder.mkdir(parents=True, exist_ok=True)
                for name, text in ((".gitignore", "# the compile cache of cell: never committed\n*\n"),
                                   ("CACHEDIR.TAG", "Signature: 8a477f597d28d172789f06886806bc55\n"
                                                    "# the compile cache of cell (https://bford.info/cachedir/)\n")):
                    if not (self.folder / name).exists():
                        (self.folder / name).write_text(text)
                self._usable = True
            except OSError as e:
                self._usable = False
                warnings.warn(f"compile cache off: cannot use {self.folder} ({e.strerror or e})", CacheWarning, stacklevel=3)
        return self._usable

    def path(self, kind: str, key: str) -> Path:
        return self.folder / f"{kind}-{key}.json"

    def get(self, kind: str, key: str):
        """The value stored under (kind, key), or None (a miss; a bad entry also warns)."""
        path = self.path(kind, key)
        try:
            raw = path.read_bytes()
        except FileNotFoundError:
            self.misses += 1
            return None
        except OSError as e:
            return self._ignored(path, f"cannot read it ({e.strerror or e})")
        try:
            head, _, payload = raw.partition(b"\n")
            header = json.loads(head)
            if not isinstance(header, dict) or header.get("format") != FORMAT:
                return self._ignored(path, "not an entry of this format")
            if header.get("code") != code_digest() or header.get("kind") != kind or header.get("key") != key:
                return self._ignored(path, "written by other code or for another key")
            if hashlib.sha256(payload).hexdigest() != header.get("sha256"):
                return self._ignored(path, "its contents do not match their digest (corrupt)")
            value = decode(json.loads(payload))
        except (ValueError, TypeError, KeyError, AttributeError, RecursionError) as e:
            return self._ignored(path, f"it does not decode ({type(e).__name__}: {e})")
        try:
            os.utime(path)  # recently used: the last to go when the folder is trimmed
        except OSError:
            pass
        self.hits += 1
        return value

    def _ignored(self, path: Path, why: str):
        warnings.warn(f"ignoring the compile cache entry {path}: {why}", CacheWarning, stacklevel=3)
        self.misses += 1
        return None

    def put(self, kind: str, key: str, value) -> None:
        """Store ``value`` under (kind, key), atomically; a failure to write only warns."""
        if not self._ready():
            return
        payload = json.dumps(encode(value), allow_nan=True, separators=(",", ":")).encode()
        header = json.dumps({"format": FORMAT, "code": code_digest(), "kind": kind, "key": key,
                             "sha256": hashlib.sha256(payload).hexdigest()}).encode()
        try:
            fd, tmp = tempfile.mkstemp(dir=self.folder, prefix=".tmp-", suffix=".json")
            try:
                with os.fdopen(fd, "wb") as f:
                    f.write(header + b"\n" + payload)
                os.chmod(tmp, 0o666 & ~_umask())  # as any file the user writes (mkstemp makes it private)
                os.replace(tmp, self.path(kind, key))
            except BaseException:
                Path(tmp).unlink(missing_ok=True)
                raise
        except OSError as e:
            warnings.warn(f"compile cache: cannot write {self.path(kind, key)} ({e.strerror or e})", CacheWarning,
                          stacklevel=2)

    def trim(self) -> None:
        """Remove the least recently used entries until the folder holds at most ``max_bytes``."""
        try:
            entries = [(p.stat().st_mtime, p.stat().st_size, p) for p in self.folder.glob("*-*.json")]
        except OSError:
            return
        total = sum(size for _, size, _ in entries)
        for _, size, path in sorted(entries):
            if total <= self.max_bytes:
                break
            try:
                path.unlink()
                total -= size
            except OSError:
                pass


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _max_bytes() -> int:
    try:
        return int(float(os.environ.get("CELL_CACHE_MAX_MB", MAX_MB)) * 2**20)
    except ValueError:
        return MAX_MB * 2**20
