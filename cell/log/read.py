"""Reading a run's log back: every message decoded (protobuf by its schema, JSON by json), attachments, metadata.

The commands that look at a log (``cell inspect``, ``cell report``) and the
tests use this; nothing else in ``cell`` reads MCAP.
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from dataclasses import dataclass

from mcap.decoder import DecoderFactory as _Factory
from mcap.exceptions import EndOfFile
from mcap.reader import NonSeekingReader, make_reader

MCAP0_MAGIC = b"\x89MCAP0\r\n"  # the magic that starts and ends every MCAP file
from mcap_protobuf.decoder import DecoderFactory as ProtobufDecoderFactory


class JsonDecoderFactory(_Factory):
    """Decodes ``json`` channels into Python objects."""

    def decoder_for(self, message_encoding, schema):
        if message_encoding != "json":
            return None
        return lambda data: json.loads(data)


@dataclass(frozen=True)
class LogMessage:
    topic: str
    schema: str  # schema name: foxglove.SceneUpdate, cell.ArmState, ...
    encoding: str  # message encoding: protobuf or json
    log_time: int  # ns, simulated
    message: object  # the decoded protobuf message or JSON object


def _factories():
    return [ProtobufDecoderFactory(), JsonDecoderFactory()]


def iter_log(path, topics=None) -> Iterator[LogMessage]:
    """Every message of the log, decoded: in log-time order from a finished file.

    A file that was never finished (the process was killed) has no summary:
    its messages are read from the start in file order (each channel's are in
    time order) up to the last chunk that reached the disk.
    """
    if is_finished(path):
        with open(path, "rb") as stream:
            reader = make_reader(stream, decoder_factories=_factories())
            for schema, channel, message, decoded in reader.iter_decoded_messages(topics=topics, log_time_order=True):
                yield LogMessage(channel.topic, schema.name if schema else "", channel.message_encoding, message.log_time, decoded)
        return
    with open(path, "rb") as stream:
        reader = NonSeekingReader(stream, decoder_factories=_factories())
        try:
            for schema, channel, message, decoded in reader.iter_decoded_messages(topics=topics, log_time_order=False):
                yield LogMessage(channel.topic, schema.name if schema else "", channel.message_encoding, message.log_time, decoded)
        except EndOfFile:
            return


def is_finished(path) -> bool:
    """True when the file ends with an MCAP footer and magic (its writer was finished)."""
    with open(path, "rb") as stream:
        try:
            stream.seek(-8, 2)
        except OSError:
            return False
        return stream.read(8) == MCAP0_MAGIC


def read_summary(path):
    """The file's summary (statistics, channels, schemas), or None for an unfinished file."""
    if not is_finished(path):
        return None
    with open(path, "rb") as stream:
        return make_reader(stream).get_summary()


def read_attachments(path) -> dict[str, bytes]:
    if not is_finished(path):
        return {}
    with open(path, "rb") as stream:
        return {a.name: a.data for a in make_reader(stream).iter_attachments()}


def read_metadata(path) -> dict[str, dict[str, str]]:
    if not is_finished(path):
        return {}
    with open(path, "rb") as stream:
        return {m.name: dict(m.metadata) for m in make_reader(stream).iter_metadata()}
