"""One MCAP file per run, written with the ``mcap`` package: Foxglove protobuf channels and JSON channels.

Protobuf channels carry a ``foxglove.*`` message class; their schema is the
class's FileDescriptorSet, registered under its full name (``foxglove.SceneUpdate``).
JSON channels carry a JSON Schema (encoding ``jsonschema``) named after the
payload (``cell.ArmState``), which must be one Foxglove's loader parses
(checked when the channel is made, :mod:`cell.log.conformance`); a key whose
value is None is left out of the message (the loader has no null: an
optional value is an optional key), and a None anywhere else is refused.
Times are nanoseconds on the run's one simulated clock; each channel's
timestamps must not go backwards (checked here).

Safe against failure: a background thread flushes what was written to disk
every ``flush_interval_s`` of wall time (1 s) — whether or not the run writes
again — and :meth:`McapLog.close` (called by the context manager, so on any
error and on Ctrl-C) finishes the file with its summary. A file that already
exists is refused unless ``force``.

Signals: a SIGINT or SIGTERM that arrives while a record is being written
would leave the writer's chunk half built, and the finished file unreadable.
:func:`interrupts_between_records` installs handlers that raise
``KeyboardInterrupt`` at once outside the writer and defer it to the end of
the write inside it. A SIGKILL cannot be caught: the file then ends at the
last flush, so at most ``flush_interval_s`` of wall time (1 s) of messages is
lost, and :func:`cell.log.read.iter_log` reads the rest.
"""

from __future__ import annotations

import json
import os
import signal
import threading
from contextlib import contextmanager
from pathlib import Path

from mcap.writer import CompressionType, Writer

from .conformance import parse_json_schema
from .schemas import JSON_SCHEMAS


_writing = 0  # depth of writer calls under way in this process (the main thread's signal handlers read it)
_deferred: list[int] = []  # signals that arrived while writing


@contextmanager
def _record():
    """A stretch no SIGINT/SIGTERM may cut: one arriving is raised as KeyboardInterrupt when it ends."""
    global _writing
    _writing += 1
    try:
        yield
    finally:
        _writing -= 1
        if _writing == 0 and _deferred:
            _deferred.clear()
            raise KeyboardInterrupt


def _interrupt(signum, frame) -> None:
    if _writing:
        _deferred.append(signum)
    else:
        raise KeyboardInterrupt


@contextmanager
def interrupts_between_records():
    """SIGINT and SIGTERM raise KeyboardInterrupt, never inside a log write (main thread only; else a no-op)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {sig: signal.signal(sig, _interrupt) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def without_nulls(value):
    """``value`` with every dict key whose value is None left out, recursively; ValueError for a None in a list."""
    if isinstance(value, dict):
        return {k: v if isinstance(v, (float, int, str)) else without_nulls(v) for k, v in value.items() if v is not None}
    if isinstance(value, (list, tuple)):
        if any(v is None for v in value):
            raise ValueError("a list item is None: an optional value in a list must be an object with an optional key")
        return [v if isinstance(v, (float, int, str)) else without_nulls(v) for v in value]
    return value


class LogExistsError(FileExistsError):
    """The output file exists and overwriting it was not allowed."""


def _descriptor_set(message_class) -> bytes:
    """The FileDescriptorSet of a protobuf message class and everything it imports."""
    from google.protobuf.descriptor_pb2 import FileDescriptorSet

    out, seen = FileDescriptorSet(), set()

    def add(fd) -> None:
        for dep in fd.dependencies:
            if dep.name not in seen:
                seen.add(dep.name)
                add(dep)
        fd.CopyToProto(out.file.add())

    add(message_class.DESCRIPTOR.file)
    return out.SerializeToString()


def _payload(payload: dict, topic: str) -> dict:
    try:
        return without_nulls(payload)
    except ValueError as e:
        raise ValueError(f"{topic}: {e}") from None


def _schema_data(schema: dict, name: str) -> bytes:
    """The schema record of a JSON channel, once Foxglove's parser is known to take it (SchemaError if not)."""
    parse_json_schema(schema, name)
    return json.dumps(schema, allow_nan=False).encode()


class McapLog:
    """The run's log. ``write_proto`` / ``write_json`` by topic; ``close`` (or ``with``) finishes the file.

    Parameters
    ----------
    path : the .mcap file to create.
    force : overwrite an existing file.
    flush_interval_s : wall seconds between flushes of the open chunk to disk.
    """

    def __init__(self, path, force: bool = False, flush_interval_s: float = 1.0, chunk_size: int = 1 << 20):
        self.path = Path(path)
        if self.path.exists() and not force:
            raise LogExistsError(f"{self.path}: the log exists (use --force to overwrite it)")
        if self.path.is_dir():
            raise LogExistsError(f"{self.path}: is a folder, not a file")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._stream = open(self.path, "wb")
        self._writer = Writer(self._stream, chunk_size=chunk_size, compression=CompressionType.ZSTD)
        self._writer.start(profile="", library="cell")
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, tuple[int, str]] = {}
        self._last: dict[str, int] = {}
        self._sequence: dict[str, int] = {}
        self._flush_interval = flush_interval_s
        self._lock = threading.RLock()  # the writer is not thread-safe: the flusher and the run take turns
        self._dirty = False  # written since the last flush
        self.messages = 0
        self.closed = False
        self._stop = threading.Event()
        self._flusher = threading.Thread(target=self._flush_every_interval, name="mcap-flush", daemon=True)
        self._flusher.start()

    @contextmanager
    def _writing(self):
        """One write: whole (no signal cuts it) and alone (the flusher waits)."""
        with _record(), self._lock:
            yield

    def _flush_every_interval(self) -> None:
        while not self._stop.wait(self._flush_interval):
            with self._lock:
                if self.closed:
                    return
                if self._dirty:
                    self._flush()

    # ------------------------------------------------------------------ channels
    def _channel(self, topic: str, schema_name: str, encoding: str, data_fn, message_encoding: str) -> int:
        known = self._channels.get(topic)
        if known is not None:
            if known[1] != schema_name:
                raise ValueError(f"topic {topic!r} carries {known[1]}, not {schema_name}")
            return known[0]
        sid = self._schemas.get(schema_name)
        if sid is None:
            sid = self._writer.register_schema(name=schema_name, encoding=encoding, data=data_fn())
            self._schemas[schema_name] = sid
        cid = self._writer.register_channel(topic=topic, message_encoding=message_encoding, schema_id=sid)
        self._channels[topic] = (cid, schema_name)
        return cid

    def _add(self, topic: str, channel: int, t_ns: int, data: bytes) -> None:  # callers hold _writing()
        t_ns = int(t_ns)
        if t_ns < 0:
            raise ValueError(f"{topic}: negative time {t_ns} ns")
        if t_ns < self._last.get(topic, 0):
            raise ValueError(f"{topic}: time went backwards ({t_ns} < {self._last[topic]} ns)")
        self._last[topic] = t_ns
        seq = self._sequence.get(topic, 0)
        self._sequence[topic] = seq + 1
        self._writer.add_message(channel_id=channel, log_time=t_ns, publish_time=t_ns, data=data, sequence=seq)
        self.messages += 1
        self._dirty = True

    def write_proto(self, topic: str, message, t_ns: int) -> None:
        """A protobuf message (a ``foxglove.*`` class) on ``topic`` at ``t_ns``."""
        cls = type(message)
        data = message.SerializeToString()
        with self._writing():
            channel = self._channel(topic, cls.DESCRIPTOR.full_name, "protobuf", lambda: _descriptor_set(cls), "protobuf")
            self._add(topic, channel, t_ns, data)

    def write_json(self, topic: str, schema_name: str, payload: dict, t_ns: int) -> None:
        """A JSON object on ``topic`` at ``t_ns``; ``schema_name`` is a key of :data:`JSON_SCHEMAS`.

        Keys whose value is None are left out (see the module docstring).
        """
        schema = JSON_SCHEMAS[schema_name]
        data = json.dumps(_payload(payload, topic), allow_nan=False, ensure_ascii=False).encode()
        with self._writing():
            channel = self._channel(topic, schema_name, "jsonschema", lambda: _schema_data(schema, schema_name), "json")
            self._add(topic, channel, t_ns, data)

    # ------------------------------------------------------------------ the rest
    def attach(self, name: str, data: bytes, media_type: str = "text/plain", t_ns: int = 0) -> None:
        with self._writing():
            self._writer.add_attachment(create_time=int(t_ns), log_time=int(t_ns), name=name, media_type=media_type, data=data)

    def metadata(self, name: str, values: dict) -> None:
        """A metadata record: string keys and string values only."""
        with self._writing():
            self._writer.add_metadata(name, {str(k): str(v) for k, v in values.items()})

    def flush(self) -> None:
        """Write the open chunk to disk (a run that dies after this leaves these messages readable)."""
        with self._writing():
            self._flush()

    def _flush(self) -> None:  # callers hold the lock
        self._writer.flush()
        try:
            os.fsync(self._stream.fileno())
        except OSError:
            pass
        self._dirty = False

    def close(self) -> None:
        """Finish the file (summary, indexes, footer); safe to call twice."""
        self._stop.set()
        with self._writing():
            if self.closed:
                return
            self.closed = True
            try:
                self._writer.finish()
            finally:
                self._stream.close()

    def __enter__(self) -> McapLog:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
