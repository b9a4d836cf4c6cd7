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

The file is created exclusively (:func:`cell.output_files.create`): an existing
file is refused unless ``force``, and two runs onto one name cannot both write it.
Every chunk carries its CRC, and the data section its CRC too (``cell inspect``
checks them).

Safe against failure: what was written reaches the disk at least every
``flush_interval_s`` of wall time (1 s) — flushed by the run's own next write
once the interval is over, or by a background thread when the run writes
nothing — and :meth:`McapLog.close` (called by the context manager, so on any
error and on Ctrl-C) finishes the file with its summary. A write the machine
refuses (a full disk, a quota, a file-size limit, an I/O error) raises
:class:`LogWriteError` once, in the run's thread (never a traceback from the
flusher): the file is cut back to its last whole record, readable up to there
(:func:`cell.log.read.iter_log`), later writes are dropped, and ``close`` leaves
it so (:attr:`McapLog.failure` says where it is cut).

Signals: a SIGINT or SIGTERM that arrives while a record is being written
would leave the writer's chunk half built, and the finished file unreadable:
each write is a :func:`cell.signals.protected` stretch, and the signal is
delivered at its end. A SIGKILL cannot be caught: the file then ends at the
last flush, so at most ``flush_interval_s`` of wall time (1 s) of messages is
lost, and :func:`cell.log.read.iter_log` reads the rest.
"""

from __future__ import annotations

import json
import os
import threading
import time
from contextlib import contextmanager
from pathlib import Path

from mcap.writer import CompressionType, Writer

from cell.output_files import OutputExistsError, create
from cell.signals import finishing, protected

from .conformance import parse_json_schema
from .schemas import JSON_SCHEMAS


def interrupts_between_records():
    """SIGINT and SIGTERM raise KeyboardInterrupt, never inside a log write: :func:`cell.signals.finishing`."""
    return finishing()


def without_nulls(value):
    """``value`` with every dict key whose value is None left out, recursively; ValueError for a None in a list."""
    if isinstance(value, dict):
        return {k: v if isinstance(v, (float, int, str)) else without_nulls(v) for k, v in value.items() if v is not None}
    if isinstance(value, (list, tuple)):
        if any(v is None for v in value):
            raise ValueError("a list item is None: an optional value in a list must be an object with an optional key")
        return [v if isinstance(v, (float, int, str)) else without_nulls(v) for v in value]
    return value


class LogExistsError(OutputExistsError):
    """The output file exists and overwriting it was not allowed."""


class LogWriteError(OSError):
    """The machine refused a write of the log (a full disk, a quota, ...): the log is cut; ``str()`` says where."""


class _Disk:
    """The log's file as the mcap writer sees it: each write whole or an OSError, and where whole writes end.

    An unbuffered file may take part of a write and refuse the rest (a disk filling up); the mcap writer does
    not look at how much was taken, so the rest is written here or the write fails.
    """

    def __init__(self, fd: int):
        self.fd = fd
        self.whole = 0  # bytes in the file that belong to writes that completed

    def write(self, data) -> int:
        view = memoryview(data)
        while view:
            view = view[os.write(self.fd, view):]
        self.whole += len(data)
        return len(data)

    def tell(self) -> int:
        return self.whole

    def flush(self) -> None:
        pass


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
    force : overwrite an existing (regular) file.
    flush_interval_s : wall seconds between flushes of the open chunk to disk.

    Raises
    ------
    LogExistsError — the file exists (without ``force``), or is a folder or device.
    OSError — it cannot be made (``filename`` is the path); LogWriteError if not even its header can be written.
    """

    def __init__(self, path, force: bool = False, flush_interval_s: float = 1.0, chunk_size: int = 1 << 20):
        self.path = Path(path)
        try:
            fd = create(self.path, force, "log")
        except OutputExistsError as e:
            raise LogExistsError(str(e)) from None
        try:
            self._start(fd, flush_interval_s, chunk_size)
        except BaseException:  # a signal while it starts (outside a protected stretch): no file holding nothing
            if not getattr(self, "closed", False):
                self.closed = True
                if getattr(self, "_stop", None) is not None:
                    self._stop.set()
                os.close(fd)
                self.path.unlink(missing_ok=True)
            raise

    def _start(self, fd: int, flush_interval_s: float, chunk_size: int) -> None:
        """The writer on the new file ``fd``, its header written, the flusher started."""
        self._stop = None
        self._disk = _Disk(fd)
        self._writer = Writer(self._disk, chunk_size=chunk_size, compression=CompressionType.ZSTD, enable_data_crcs=True)
        self.failure: str | None = None  # where the log is cut, once the machine refused a write
        self._reported = False
        self._flush_interval = flush_interval_s
        self._next_flush = time.monotonic() + flush_interval_s
        self._last_ns = self._flushed_ns = None  # latest message time written / on disk
        self._lock = threading.RLock()  # the writer is not thread-safe: the flusher and the run take turns
        self._dirty = False  # written since the last flush
        self.messages = 0
        self.closed = False
        try:
            self._writer.start(profile="", library="cell")
        except OSError as e:
            os.close(fd)
            self.closed = True
            self.path.unlink(missing_ok=True)  # ours, and it holds nothing: no half-written file is left
            raise LogWriteError(e.errno, f"cannot write the log ({e.strerror}): nothing was logged", str(self.path)) from None
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, tuple[int, str]] = {}
        self._last: dict[str, int] = {}
        self._sequence: dict[str, int] = {}
        self._stop = threading.Event()
        self._flusher = threading.Thread(target=self._flush_every_interval, name="mcap-flush", daemon=True)
        self._flusher.start()

    @contextmanager
    def _writing(self):
        """One write: whole (no signal cuts it) and alone (the flusher waits). Yields False once the log is cut:
        the write is dropped (the first write after the machine refused one raises LogWriteError instead)."""
        with protected(), self._lock:
            if self.failure is not None:
                if not self._reported:
                    self._reported = True
                    raise LogWriteError(self._errno, self.failure, str(self.path))
                yield False
                return
            try:
                yield True
            except OSError as e:
                self._reported = True
                raise self._cut(e) from None

    def _cut(self, err: OSError) -> LogWriteError:
        """The machine refused a write: cut the file back to its last whole record; the error to raise."""
        self._errno = err.errno
        try:
            os.ftruncate(self._disk.fd, self._disk.whole)
        except OSError:
            pass
        held = ("no messages" if self._flushed_ns is None else
                f"the messages up to {self._flushed_ns / 1e9:.3f} s of simulated time")
        self.failure = (f"cannot write the log ({err.strerror or err}): it is cut at {self._disk.whole} bytes and "
                        f"holds {held} (readable: cell inspect {self.path})")
        return LogWriteError(err.errno, self.failure, str(self.path))

    def _flush_every_interval(self) -> None:
        """Flush when the interval is over and the run has not (it flushes at its own next write)."""
        while not self._stop.wait(max(self._next_flush - time.monotonic(), 0.0)):
            if not self._flush_if_due():
                return

    def _flush_if_due(self) -> bool:
        """The flusher's turn: flush what waits, fsync it; False once there is nothing more to do (closed or cut).
        A refused write is recorded, never raised here: the run's next write raises it."""
        with self._lock:
            if self.closed or self.failure is not None:
                return False
            if not self._dirty:
                self._next_flush = time.monotonic() + self._flush_interval
                return True
            try:
                self._flush()
            except OSError as e:
                self._cut(e)
                return False
        try:
            os.fsync(self._disk.fd)  # outside the lock: the run writes on meanwhile
        except OSError:
            pass
        return True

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
        self._last_ns = t_ns if self._last_ns is None else max(self._last_ns, t_ns)
        self._dirty = True
        if time.monotonic() >= self._next_flush:  # the interval is over: flush now, whatever the flusher does
            self._flush()

    def write_proto(self, topic: str, message, t_ns: int) -> None:
        """A protobuf message (a ``foxglove.*`` class) on ``topic`` at ``t_ns``."""
        cls = type(message)
        data = message.SerializeToString()
        with self._writing() as ok:
            if ok:
                channel = self._channel(topic, cls.DESCRIPTOR.full_name, "protobuf", lambda: _descriptor_set(cls), "protobuf")
                self._add(topic, channel, t_ns, data)

    def write_json(self, topic: str, schema_name: str, payload: dict, t_ns: int) -> None:
        """A JSON object on ``topic`` at ``t_ns``; ``schema_name`` is a key of :data:`JSON_SCHEMAS`.

        Keys whose value is None are left out (see the module docstring).
        """
        schema = JSON_SCHEMAS[schema_name]
        data = json.dumps(_payload(payload, topic), allow_nan=False, ensure_ascii=False).encode()
        with self._writing() as ok:
            if ok:
                channel = self._channel(topic, schema_name, "jsonschema", lambda: _schema_data(schema, schema_name), "json")
                self._add(topic, channel, t_ns, data)

    # ------------------------------------------------------------------ the rest
    def attach(self, name: str, data: bytes, media_type: str = "text/plain", t_ns: int = 0) -> None:
        with self._writing() as ok:
            if ok:
                self._writer.add_attachment(create_time=int(t_ns), log_time=int(t_ns), name=name, media_type=media_type,
                                            data=data)

    def metadata(self, name: str, values: dict) -> None:
        """A metadata record: string keys and string values only."""
        with self._writing() as ok:
            if ok:
                self._writer.add_metadata(name, {str(k): str(v) for k, v in values.items()})

    def flush(self) -> None:
        """Write the open chunk to disk (a run that dies after this leaves these messages readable)."""
        with self._writing() as ok:
            if ok:
                self._flush()

    def _flush(self) -> None:  # callers hold the lock
        self._writer.flush()
        self._flushed_ns = self._last_ns
        self._dirty = False
        self._next_flush = time.monotonic() + self._flush_interval

    def close(self) -> None:
        """Finish the file (summary, indexes, footer); safe to call twice. A log the machine cut is left cut:
        :attr:`failure` says where (close never raises for it)."""
        if self.closed:
            return
        self._stop.set()
        with protected(), self._lock:
            if self.closed:
                return
            self.closed = True
            try:
                if self.failure is None:
                    self._writer.finish()
                    os.fsync(self._disk.fd)
            except OSError as e:
                self._cut(e)
            finally:
                os.close(self._disk.fd)

    def __enter__(self) -> McapLog:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
