"""What `cell` prints reaches any terminal: ASCII where the terminal cannot encode a symbol, control characters escaped.

:func:`use_what_the_terminal_encodes` makes stdout and stderr write a symbol their
encoding lacks in ASCII (``φ`` as ``phi``, ``°`` as ``deg``, ``→`` as ``->``;
anything else as ``\\u....``) instead of raising ``UnicodeEncodeError`` — on an
ASCII or Latin-1 terminal (``LANG=C`` without UTF-8 mode, ``PYTHONIOENCODING=ascii``).
:func:`printable` escapes the characters that would drive the terminal instead of
showing (ESC, the C0/C1 controls, bidi overrides, line breaks): text from a
file — a foreign log's topic names and metadata — can then neither clear the
screen nor fake a line. Nothing here imports anything of ``cell``.
"""

from __future__ import annotations

import codecs
import json
import sys

# The symbols cell's own output uses, as ASCII.
ASCII = {"φ": "phi", "θ": "theta", "ẏ": "ydot", "ξ": "xi", "σ": "sigma", "τ": "tau", "ρ": "rho", "ω": "omega",
         "Δ": "d", "°": " deg", "→": "->", "←": "<-", "≤": "<=", "≥": ">=", "≠": "!=", "±": "+/-", "×": "x",
         "·": "*", "—": "-", "–": "-", "…": "...", "²": "^2", "³": "^3", "µ": "u", "μ": "u", "√": "sqrt", "∞": "inf",
         "̇": "", "’": "'", "“": '"', "”": '"', "½": "1/2"}
_HANDLER = "cell-ascii"


def _in_ascii(err: UnicodeError):
    if not isinstance(err, UnicodeEncodeError):
        raise err
    text = err.object[err.start:err.end]
    return "".join(ASCII.get(c, c.encode("ascii", "backslashreplace").decode()) for c in text), err.end


codecs.register_error(_HANDLER, _in_ascii)


def use_what_the_terminal_encodes() -> None:
    """stdout and stderr write what their encoding lacks in ASCII (see the module docstring), if it lacks any."""
    for stream in (sys.stdout, sys.stderr):
        encoding = getattr(stream, "encoding", None) or "utf-8"
        try:
            "φθ°→".encode(encoding)
            continue  # UTF-8 or the like: nothing to do
        except (UnicodeEncodeError, LookupError):
            pass
        try:
            stream.reconfigure(errors=_HANDLER)
        except (AttributeError, ValueError, OSError):  # not a text stream we can change: leave it
            pass


def printable(text: str) -> str:
    """``text`` with every character that is not printable escaped (``\\x1b``, ``\\u202e``); the rest as it is."""
    if text.isprintable():
        return text
    return "".join(c if c.isprintable() else _escape(c) for c in text)


def _escape(c: str) -> str:
    n = ord(c)
    return f"\\x{n:02x}" if n < 0x100 else (f"\\u{n:04x}" if n < 0x10000 else f"\\U{n:08x}")


def printable_json(value, **kwargs) -> str:
    """``json.dumps(value, ensure_ascii=False, **kwargs)`` with every non-printable character as a ``\\u`` escape.

    Still valid JSON with the same value: outside strings JSON text is printable ASCII (and the line breaks of
    ``indent``), and inside them a ``\\uXXXX`` escape is the character itself.
    """
    text = json.dumps(value, ensure_ascii=False, **kwargs)
    if text.isprintable():
        return text
    out = []
    for c in text:
        n = ord(c)
        if c.isprintable() or c == "\n":
            out.append(c)
        elif n < 0x10000:
            out.append(f"\\u{n:04x}")
        else:  # a surrogate pair, as JSON writes characters beyond the BMP
            n -= 0x10000
            out.append(f"\\u{0xD800 + (n >> 10):04x}\\u{0xDC00 + (n & 0x3FF):04x}")
    return "".join(out)
