"""Reading a run's log back: every message decoded (protobuf by its schema, JSON by json), attachments, metadata.

The commands that look at a log (``cell inspect``, ``cell report``) and the
tests use this; nothing else in ``cell`` reads MCAP.

A log may be anything a user points at, so it is checked before it is read:
a regular file that starts with the MCAP magic, no record longer than the
file, and every chunk within :data:`~cell.limits.MAX_LOG_CHUNK_BYTES` once
decompressed (a 2 KB zstd frame can claim 50 MB). Whatever the ``mcap``
library raises on a damaged file is raised as :class:`LogError`.

Its integrity too: every chunk's CRC (of its decompressed records), every
attachment's, and — in a finished file — the data section's and the summary's
(the ``mcap`` readers check none of them by default: a flipped byte inside a
compressed chunk changed a marker's 0.189 into 0.781 and the log read as
good). A failure is a LogError that says which chunk (its number, byte offset
and the span of log time its messages cover) and what still verifies.
"""

from __future__ import annotations

import json
import math
import os
import stat
import zlib
from collections.abc import Iterator
from dataclasses import dataclass, field

from mcap.decoder import DecoderFactory as _Factory
from mcap.exceptions import EndOfFile
from mcap.reader import NonSeekingReader, SeekingReader
from mcap.records import Attachment, Chunk, DataEnd, Footer, Header
from mcap.stream_reader import StreamReader
from mcap_protobuf.decoder import DecoderFactory as ProtobufDecoderFactory

from cell.limits import MAX_LOG_CHUNK_BYTES, MAX_NUMBER

MCAP0_MAGIC = b"\x89MCAP0\r\n"  # the magic that starts and ends every MCAP file


class LogError(ValueError):
    """The file is not a readable MCAP log; the message says why (without the path)."""


class JsonDecoderFactory(_Factory):
    """Decodes ``json`` channels into Python objects (never NaN or infinity: the writer refuses them)."""

    def decoder_for(self, message_encoding, schema):
        if message_encoding != "json":
            return None
        return _json


def _json(data: bytes):
    value = json.loads(data, parse_constant=_no_constant, parse_float=_finite)
    if b"\\ud" in data.lower():  # an escaped lone surrogate would break printing the text later
        _no_surrogates(value)
    return value


def _finite(text: str) -> float:
    value = float(text)
    if not math.isfinite(value):  # 1e400
        raise ValueError(f"JSON holds {text[:20]}, beyond a float")
    return value


def _no_constant(name: str):
    raise ValueError(f"JSON holds {name}, which cell never writes")


def _no_surrogates(value) -> None:
    if isinstance(value, str):
        value.encode("utf-8")  # UnicodeEncodeError (a ValueError) for a lone surrogate
    elif isinstance(value, dict):
        for k, v in value.items():
            _no_surrogates(k), _no_surrogates(v)
    elif isinstance(value, list):
        for v in value:
            _no_surrogates(v)


def checked(message: LogMessage, spec: dict[str, tuple]) -> dict:
    """``message``'s JSON object, its keys checked against ``spec`` (key → allowed types; ``None`` in them: may be missing).

    ``cell run`` leaves optional values out of its payloads (Foxglove's parser has no null); a null is taken as missing.

    ``float`` admits whole numbers too, never booleans, and only finite ones of at
    most MAX_NUMBER in magnitude. Raises LogError naming the topic, time and key.
    """
    where = f"not a log of `cell run`: the {message.topic} message at {message.log_time / 1e9:.3f} s"
    msg = message.message
    if not isinstance(msg, dict):
        raise LogError(f"{where} is not a JSON object")
    for key, kinds in spec.items():
        value = msg.get(key)
        if value is None:
            if None in kinds:
                continue
            raise LogError(f"{where} has no {key!r}")
        if isinstance(value, bool):
            ok = bool in kinds
        elif isinstance(value, (int, float)) and float in kinds:
            ok = math.isfinite(value) and abs(value) <= MAX_NUMBER
        else:
            ok = any(k is not None and k is not float and isinstance(value, k) for k in kinds)
        if not ok:
            names = " or ".join({float: "a number", int: "a whole number", str: "text", bool: "true or false",
                                 dict: "an object", list: "a list", None: "null"}[k] for k in kinds)
            raise LogError(f"{where}: {key!r} must be {names} (got {json.dumps(value)[:40]})")
    return msg


@dataclass(frozen=True)
class LogMessage:
    topic: str
    schema: str  # schema name: foxglove.SceneUpdate, cell.ArmState, ...
    encoding: str  # message encoding: protobuf or json
    log_time: int  # ns, simulated
    message: object  # the decoded protobuf message or JSON object


def _factories():
    return [ProtobufDecoderFactory(), JsonDecoderFactory()]


def _damaged(e: Exception) -> LogError:
    text = " ".join(str(e).split())[:200]
    return LogError(f"not a readable MCAP log ({type(e).__name__}: {text})")


def iter_log(path, topics=None) -> Iterator[LogMessage]:
    """Every message of the log, decoded: in log-time order from a finished file.

    A file that was never finished (the process was killed) has no summary:
    its messages are read from the start in file order (each channel's are in
    time order) up to the last chunk that reached the disk.
    """
    size = check_log(path)
    finished = is_finished(path)
    with open(path, "rb") as stream:
        try:
            if finished:
                reader = SeekingReader(stream, decoder_factories=_factories(), record_size_limit=size)
                messages = reader.iter_decoded_messages(topics=topics, log_time_order=True)
            else:
                reader = NonSeekingReader(stream, decoder_factories=_factories(), record_size_limit=size)
                messages = reader.iter_decoded_messages(topics=topics, log_time_order=False)
            for schema, channel, message, decoded in messages:
                yield LogMessage(channel.topic, schema.name if schema else "", channel.message_encoding, message.log_time, decoded)
        except EndOfFile:
            if finished:
                raise _damaged(EOFError("the file ends inside a record")) from None
        except LogError:
            raise
        except Exception as e:  # the mcap and protobuf libraries raise many kinds on a damaged file
            raise _damaged(e) from None


def is_finished(path) -> bool:
    """True when the file ends with an MCAP footer and magic (its writer was finished)."""
    with open(path, "rb") as stream:
        try:
            stream.seek(-8, 2)
        except OSError:
            return False
        return stream.read(8) == MCAP0_MAGIC and stream.tell() > 2 * len(MCAP0_MAGIC)


def read_summary(path):
    """The file's summary (statistics, channels, schemas), or None for an unfinished file."""
    size = check_log(path)
    if not is_finished(path):
        return None
    with open(path, "rb") as stream:
        try:
            return SeekingReader(stream, record_size_limit=size).get_summary()
        except Exception as e:
            raise _damaged(e) from None


def read_attachments(path) -> dict[str, bytes]:
    size = check_log(path)
    if not is_finished(path):
        return {}
    with open(path, "rb") as stream:
        try:
            return {a.name: a.data for a in SeekingReader(stream, record_size_limit=size).iter_attachments()}
        except Exception as e:
            raise _damaged(e) from None


def read_metadata(path) -> dict[str, dict[str, str]]:
    size = check_log(path)
    if not is_finished(path):
        return {}
    with open(path, "rb") as stream:
        try:
            return {m.name: dict(m.metadata) for m in SeekingReader(stream, record_size_limit=size).iter_metadata()}
        except Exception as e:
            raise _damaged(e) from None


# --------------------------------------------------------------------------- the check before reading

_checked: dict[tuple, tuple[int, bool]] = {}  # (device, inode, size, mtime) → (size, has a header): scanned once


def check_log(path, started: bool = False) -> int:
    """The file's size, once it is known to be safe to read and intact (see the module docstring); LogError if not.

    A log being written is empty, or holds part of its header, until its first
    flush: that reads as no messages, unless ``started`` asks for a header
    (the commands do: an empty file is no log to inspect). FileNotFoundError
    and other OSErrors of opening the file propagate.
    """
    st = os.stat(path)
    if stat.S_ISDIR(st.st_mode):
        raise LogError("is a folder, not a log file")
    if not stat.S_ISREG(st.st_mode):
        raise LogError("not a regular file (a device, pipe or socket)")
    key = (st.st_dev, st.st_ino, st.st_size, st.st_mtime_ns)
    if key not in _checked:
        with open(path, "rb") as stream:
            head = stream.read(len(MCAP0_MAGIC))
            if head != MCAP0_MAGIC[:len(head)]:
                raise LogError("not an MCAP log (it does not start with the MCAP magic)")
            stream.seek(0)
            scan = _scan(stream, st.st_size) if head == MCAP0_MAGIC else _Scan()
            if scan.header and is_finished(path):
                _check_indexes(stream, st.st_size, set(scan.chunks))
            _verify(stream, scan)
        _checked[key] = (st.st_size, scan.header)
    size, header = _checked[key]
    if started and not header:
        raise LogError("the file is empty, not an MCAP log" if size == 0 else
                       "not a readable MCAP log (it ends before its header: nothing was logged)")
    return size


@dataclass
class _Scan:
    """What one pass over the records found: the chunks (offset → (first, last log time [ns])), those whose CRC
    fails, the attachments whose CRC fails, where the data section and the summary end and their CRCs."""

    header: bool = False
    chunks: dict[int, tuple[int, int]] = field(default_factory=dict)
    corrupt: list[int] = field(default_factory=list)  # offsets of chunks whose CRC fails
    attachments: list[str] = field(default_factory=list)  # names of attachments whose CRC fails
    data_end: tuple[int, int] | None = None  # (offset of the DataEnd record, its data-section CRC)
    footer: tuple[int, Footer] | None = None  # (offset of the Footer record, the footer)


def _scan(stream, size: int) -> _Scan:
    """Every record read once in file order: the chunks (size and CRC checked), attachments, data end and footer.

    The end of an unfinished file may be cut short anywhere: it is read up to its last whole record.
    """
    found = _Scan()
    reader = StreamReader(stream, emit_chunks=True, record_size_limit=size)
    try:
        at = stream.tell() + len(MCAP0_MAGIC)
        for record in reader.records:
            if not found.header and not isinstance(record, Header):
                raise LogError(f"not a readable MCAP log (it starts with a {type(record).__name__} record, not a header)")
            found.header = True
            if isinstance(record, Chunk):
                if not _chunk_intact(record):
                    found.corrupt.append(at)
                found.chunks[at] = (record.message_start_time, record.message_end_time)
            elif isinstance(record, Attachment) and not _attachment_intact(stream, at):
                found.attachments.append(record.name)
            elif isinstance(record, DataEnd):
                found.data_end = (at, record.data_section_crc)
            elif isinstance(record, Footer):
                found.footer = (at, record)
            at = stream.tell()
    except EndOfFile:  # a writer that was killed leaves the last record cut short
        pass
    except LogError:
        raise
    except Exception as e:
        raise _damaged(e) from None
    return found


def _chunk_intact(chunk: Chunk) -> bool:
    """Its size within the limits (LogError if not) and its records' CRC, where the writer gave one, right."""
    data = _check_chunk(chunk)
    if chunk.uncompressed_crc == 0:  # no CRC written: nothing to check
        return True
    return zlib.crc32(data) == chunk.uncompressed_crc and len(data) == chunk.uncompressed_size


def _attachment_intact(stream, at: int) -> bool:
    """An attachment record's CRC (over its fields after the opcode and length), where the writer gave one."""
    here = stream.tell()
    try:
        stream.seek(at)
        raw = stream.read(here - at)
    finally:
        stream.seek(here)
    stored = int.from_bytes(raw[-4:], "little")
    return stored == 0 or zlib.crc32(raw[9:-4]) == stored


def _crc_of(stream, start: int, end: int) -> int:
    """The CRC32 of the file's bytes [start, end), read in blocks."""
    here = stream.tell()
    crc = 0
    try:
        stream.seek(start)
        left = end - start
        while left > 0:
            block = stream.read(min(left, 1 << 20))
            if not block:
                break
            crc = zlib.crc32(block, crc)
            left -= len(block)
    finally:
        stream.seek(here)
    return crc


def _verify(stream, scan: _Scan) -> None:
    """LogError naming what fails its CRC and what still verifies (see the module docstring)."""
    n = len(scan.chunks)
    order = {offset: i for i, offset in enumerate(sorted(scan.chunks), 1)}
    if scan.corrupt:
        def span(offset: int) -> str:
            first, last = scan.chunks[offset]
            return f"#{order[offset]} at byte {offset}, log time {first / 1e9:.3f}-{last / 1e9:.3f} s"

        bad = "; ".join(span(o) for o in scan.corrupt[:5]) + (f"; and {len(scan.corrupt) - 5} more" if len(scan.corrupt) > 5 else "")
        good = n - len(scan.corrupt)
        raise LogError(f"corrupt: {'a chunk' if len(scan.corrupt) == 1 else f'{len(scan.corrupt)} chunks'} of {n} fail"
                       f"{'s' if len(scan.corrupt) == 1 else ''} its CRC ({bad}): the data changed after it was written, "
                       f"and its messages cannot be trusted; the other {good} chunk{'s' if good != 1 else ''} verify")
    if scan.attachments:
        names = ", ".join(repr(a[:60]) for a in scan.attachments[:5])
        raise LogError(f"corrupt: the attachment{'s' if len(scan.attachments) > 1 else ''} {names} fail{'s' if len(scan.attachments) == 1 else ''} "
                       f"its CRC; all {n} chunks of messages verify")
    if scan.data_end is not None and scan.data_end[1] != 0 and _crc_of(stream, 0, scan.data_end[0]) != scan.data_end[1]:
        raise LogError(f"corrupt: the data section fails its CRC although all {n} chunks of messages verify: "
                       f"what lies between them (metadata, message indexes) cannot be trusted")
    if scan.footer is not None:
        at, footer = scan.footer
        if footer.summary_start and footer.summary_crc and _crc_of(stream, footer.summary_start, at + 1 + 8 + 16) != footer.summary_crc:
            raise LogError(f"corrupt: the summary (the indexes and statistics at the end) fails its CRC; all {n} chunks "
                           f"of messages verify")


def _check_indexes(stream, size: int, chunks: set[int]) -> None:
    """The summary's chunk index may only point at chunks the scan checked (the seeking reader follows it)."""
    try:
        stream.seek(0)
        summary = SeekingReader(stream, record_size_limit=size).get_summary()
    except Exception as e:
        raise _damaged(e) from None
    for index in summary.chunk_indexes if summary else ():
        if index.chunk_start_offset not in chunks:
            raise LogError(f"not a readable MCAP log (its index points at offset {index.chunk_start_offset}, "
                           f"where no chunk starts)")


def _check_chunk(chunk: Chunk) -> bytes:
    """The records of a chunk that decompresses to at most MAX_LOG_CHUNK_BYTES, whatever its header and frame claim."""
    limit = MAX_LOG_CHUNK_BYTES
    if chunk.uncompressed_size > limit:
        raise LogError(f"a chunk of the log holds {chunk.uncompressed_size} bytes decompressed "
                       f"(at most {limit}, the limit for logs)")
    if chunk.compression == "zstd":
        import zstandard

        declared = zstandard.frame_content_size(chunk.data)  # the decompressor allocates this, whatever else says
        if declared > limit or (declared >= 0 and declared != chunk.uncompressed_size):
            raise LogError(f"a chunk of the log claims {declared} bytes decompressed, its header {chunk.uncompressed_size}")
        try:
            return zstandard.ZstdDecompressor().decompress(chunk.data, max_output_size=chunk.uncompressed_size)
        except zstandard.ZstdError:
            return b""  # what the CRC check then reports as a corrupt chunk
    if chunk.compression == "lz4":
        import lz4.frame

        try:
            data = lz4.frame.LZ4FrameDecompressor().decompress(chunk.data, max_length=limit + 1)
        except RuntimeError:
            return b""
        if len(data) > limit:
            raise LogError(f"a chunk of the log decompresses to more than {limit} bytes (the limit for logs)")
        return data
    if chunk.compression != "":
        raise LogError(f"a chunk of the log is compressed with {chunk.compression[:20]!r} (zstd, lz4 or none)")
    return chunk.data
