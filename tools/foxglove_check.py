"""Open run logs with Foxglove's own loader code: every channel parsed, every message deserialized, the layout bound.

    python tools/foxglove_check.py RUN.mcap [RUN2.mcap ...] [--layout tools/foxglove_layout.json] [--cache DIR]

The test suite checks the logs against a port of Foxglove's JSON Schema
parser (:mod:`cell.log.conformance`); this tool runs the real thing. It needs
node and the npm registry (so it is no test): it fetches Foxglove Studio's
published core, ``@foxglove/studio-base@1.48.0`` (MPL-2.0), takes from its
compiled bundle the ``mcap-support`` modules — ``parseJsonSchema``,
``protobufDefinitionsToDatatypes``, ``parseChannel``, as the viewer runs them
— with ``protobufjs`` from npm for the protobuf channels, and hands them each
channel of the log (read here with the ``mcap`` package) and every message,
then resolves every topic and message path of the layout against the
datatypes the parser returned. Exit 0 when all is taken, 1 otherwise.
Downloads (36 MB once) go to ``--cache`` (default ``~/.cache/cell-foxglove-check``).
"""

from __future__ import annotations

import argparse
import base64
import json
import re
import shutil
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path

from mcap.reader import make_reader

HERE = Path(__file__).resolve().parent
STUDIO = "@foxglove/studio-base@1.48.0"
FIRST = "// EXTERNAL MODULE: ../../node_modules/@protobufjs/base64/index.js"  # the bundle's parseJsonSchema needs it
START = ";// CONCATENATED MODULE: ../mcap-support/src/parseJsonSchema.ts"
END = ";// CONCATENATED MODULE: ../mcap-support/src/decompressHandlers.ts"
REAL = {"protobufjs/index.js": "protobufjs", "protobufjs/ext/descriptor/index.js": "protobufjs/ext/descriptor",
        "@protobufjs/base64/index.js": "@protobufjs/base64"}  # the rest (ROS, flatbuffers) is not called for our channels


def _npm(*args, cwd: Path) -> None:
    subprocess.run(["npm", *args], cwd=cwd, check=True, stdout=subprocess.DEVNULL)


def mcap_support(cache: Path) -> Path:
    """A CommonJS module exporting Foxglove's parseChannel and parseJsonSchema, cut from the published bundle."""
    out = cache / "mcap-support.js"
    if out.exists():
        return out
    cache.mkdir(parents=True, exist_ok=True)
    if not (cache / "node_modules" / "protobufjs").exists():
        (cache / "package.json").write_text('{"private": true}\n')
        _npm("install", "--no-audit", "--no-fund", "protobufjs@7", "@protobufjs/base64@1", cwd=cache)
    tgz = cache / "foxglove-studio-base-1.48.0.tgz"
    if not tgz.exists():
        _npm("pack", STUDIO, "--pack-destination", str(cache), cwd=cache)
    chunk = None
    with tarfile.open(tgz) as tar:  # the smallest compiled chunk that holds the module
        for member in sorted((m for m in tar.getmembers() if m.name.startswith("package/assets/") and m.name.endswith(".js")),
                             key=lambda m: m.size):
            text = tar.extractfile(member).read().decode("utf-8")
            if START in text and END in text:
                chunk = text
                break
    if chunk is None:
        raise SystemExit(f"{tgz}: no compiled mcap-support module found")
    body = chunk[chunk.index(FIRST):chunk.index(END)]
    modules = dict(re.findall(r"// EXTERNAL MODULE: \.\./\.\./node_modules/(\S+)[^\n]*\nvar \w+ = __webpack_require__\((\d+)\)", body))
    ids = {int(i): REAL.get(path) for path, i in modules.items()}
    shim = ["'use strict';", "// Cut from " + STUDIO + " (MPL-2.0): Foxglove Studio's mcap-support, as its bundle ships it.",
            f"const __ids = {json.dumps({str(k): v for k, v in ids.items()})};",
            "function __webpack_require__(id) { const name = __ids[String(id)]; return name ? require(name) : {}; }",
            "__webpack_require__.n = (m) => { const getter = () => (m && m.__esModule ? m.default : m); return getter; };"]
    out.write_text("\n".join(shim) + "\n" + body + "\nmodule.exports = { parseChannel, parseJsonSchema };\n")
    return out


def dump(path: Path, target: Path) -> None:
    """Channels (with their schema records) and every message of a log, as JSON for the node side."""
    channels, messages = [], {}
    with open(path, "rb") as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()
        for c in summary.channels.values():
            s = summary.schemas.get(c.schema_id)
            channels.append({"id": c.id, "topic": c.topic, "messageEncoding": c.message_encoding,
                             "schema": s and {"name": s.name, "encoding": s.encoding, "data": base64.b64encode(s.data).decode()}})
        for _, channel, message in reader.iter_messages():
            messages.setdefault(channel.id, []).append(base64.b64encode(message.data).decode())
    target.write_text(json.dumps({"channels": channels, "messages": messages}))


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("logs", nargs="+", type=Path, metavar="RUN.mcap")
    p.add_argument("--layout", type=Path, default=HERE / "foxglove_layout.json")
    p.add_argument("--cache", type=Path, default=Path.home() / ".cache" / "cell-foxglove-check")
    args = p.parse_args(argv)
    if shutil.which("node") is None or shutil.which("npm") is None:
        raise SystemExit("foxglove_check: needs node and npm")
    support = mcap_support(args.cache)
    bad = 0
    with tempfile.TemporaryDirectory() as tmp:
        for log in args.logs:
            print(f"{log}: Foxglove's parseChannel ({STUDIO}) on every channel and message")
            target = Path(tmp) / "dump.json"
            dump(log, target)
            proc = subprocess.run(["node", str(HERE / "foxglove_check.js"), str(support), str(target), str(args.layout)],
                                  cwd=args.cache)
            bad += proc.returncode != 0
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
