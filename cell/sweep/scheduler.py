"""`--scheduler ADDRESS`: checked before anything else, then reached with bounded waits, never trusted blindly.

:func:`scheduler_address` is the argparse type: only ``tcp://host:port`` (or ``host:port``), an empty value
refused rather than taken for "local" (``--scheduler ''`` from an unset shell variable must not quietly run a
local sweep). :func:`probe` then connects with a bounded wait and reads the first bytes a Dask scheduler sends
to every new connection (its handshake: a frame length, a frame count, msgpack naming ``compression`` and
``pickle-protocol``) — before Dask itself connects, because Dask's reader believes any length it reads: a
listener that answers HTTP made it ask for 3 EiB, and one that accepts and never answers made it wait forever.
:func:`client` connects and waits, bounded, for a first worker.
"""

from __future__ import annotations

import argparse
import ipaddress
import socket
import struct
import time

from cell.limits import SCHEDULER_CONNECT_S, SCHEDULER_WORKERS_S
from cell.task.files.errors import CellInputError

HANDSHAKE_MAX_BYTES = 1 << 20  # a scheduler's handshake is ~60 bytes; a "length" beyond this is not Dask's
SCHEMES = ("tcp",)  # tls needs certificates (cell takes none); inproc, ucx and websockets are not for a CLI


def scheduler_address(text: str) -> str:
    """The argparse type of ``--scheduler``: ``tcp://host:port``, normalised; ArgumentTypeError otherwise."""
    host, port = _host_port(text)
    return f"tcp://[{host}]:{port}" if ":" in host else f"tcp://{host}:{port}"


def _host_port(text: str) -> tuple[str, int]:
    shown = repr(text) if len(text) <= 60 else repr(text[:50]) + "..."
    if not text.strip():
        raise argparse.ArgumentTypeError("empty address (leave --scheduler out for a local cluster)")
    if not text.isprintable() or any(c.isspace() for c in text):
        raise argparse.ArgumentTypeError(f"not an address: {shown} holds spaces or control characters")
    scheme, sep, rest = text.partition("://")
    if not sep:
        scheme, rest = "tcp", text
    if scheme.lower() not in SCHEMES:
        why = "it needs certificates, which cell does not take" if scheme.lower() == "tls" else "cell reaches schedulers over tcp"
        raise argparse.ArgumentTypeError(f"{shown}: only tcp://HOST:PORT addresses are supported ({scheme}://: {why})")
    if rest.startswith("["):
        host, bracket, port_text = rest[1:].partition("]")
        if not bracket or not port_text.startswith(":"):
            raise argparse.ArgumentTypeError(f"{shown}: an IPv6 address needs brackets and a port, like tcp://[::1]:8786")
        try:
            ipaddress.IPv6Address(host)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{shown}: {host!r} is not an IPv6 address") from None
        port_text = port_text[1:]
    else:
        host, colon, port_text = rest.rpartition(":")
        if not colon or not host:
            raise argparse.ArgumentTypeError(f"{shown}: no port (expected tcp://HOST:PORT, e.g. tcp://10.0.0.5:8786)")
        if ":" in host:
            raise argparse.ArgumentTypeError(f"{shown}: an IPv6 address needs brackets, like tcp://[::1]:8786")
    if not port_text.isdigit() or not 1 <= int(port_text) <= 65535:
        raise argparse.ArgumentTypeError(f"{shown}: the port must be a number from 1 to 65535 (got {port_text[:20]!r})")
    return host, int(port_text)


def probe(address: str, timeout_s: float = SCHEDULER_CONNECT_S) -> None:
    """Raise CellInputError unless a Dask scheduler answers at ``address`` within ``timeout_s`` (see the module)."""
    host, port = _host_port(address)
    where = f"--scheduler {address}"
    deadline = time.monotonic() + timeout_s
    try:
        conn = socket.create_connection((host, port), timeout=timeout_s)
    except socket.gaierror as e:
        raise CellInputError(f"{where}: cannot resolve {host!r} ({e.strerror or e})") from None
    except (TimeoutError, socket.timeout):
        raise CellInputError(f"{where}: no answer to a connection within {timeout_s:g} s") from None
    except OSError as e:
        raise CellInputError(f"{where}: no Dask scheduler there ({e.strerror or e})") from None
    with conn:
        head = b""
        try:
            while len(head) < 16:
                conn.settimeout(max(deadline - time.monotonic(), 0.01))
                data = conn.recv(16 - len(head))
                if not data:
                    break
                head += data
        except (TimeoutError, socket.timeout):
            raise CellInputError(f"{where}: it accepted the connection but sent no Dask handshake within "
                                 f"{timeout_s:g} s (not a Dask scheduler, or one too busy to answer)") from None
        except OSError as e:
            raise CellInputError(f"{where}: the connection failed ({e.strerror or e})") from None
    if len(head) < 16:
        raise CellInputError(f"{where}: it closed the connection without a Dask handshake (not a Dask scheduler)")
    length, frames = struct.unpack("<QQ", head)
    if not (16 <= length <= HANDSHAKE_MAX_BYTES and 1 <= frames <= 64):
        raise CellInputError(f"{where}: it answered {head[:16]!r}, which is not a Dask scheduler's handshake")


def client(address: str, timeout_s: float = SCHEDULER_CONNECT_S, workers_timeout_s: float = SCHEDULER_WORKERS_S):
    """A dask.distributed Client of the scheduler at ``address`` that has at least one worker; CellInputError if not."""
    from distributed import Client

    probe(address, timeout_s)
    try:
        c = Client(address, timeout=f"{timeout_s}s")
    except (OSError, TimeoutError) as e:
        raise CellInputError(f"--scheduler {address}: no Dask scheduler answers there ({type(e).__name__}: {e})") from None
    try:
        c.wait_for_workers(1, timeout=workers_timeout_s)
    except (TimeoutError, OSError):
        c.close()
        raise CellInputError(f"--scheduler {address}: the scheduler has no workers (waited {workers_timeout_s:g} s for one)") from None
    except BaseException:
        c.close()
        raise
    return c
