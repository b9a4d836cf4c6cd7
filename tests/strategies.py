"""Hypothesis strategies of bad input for `cell`: broken YAML, single wrong values in valid files, garbage meshes and logs.

The YAML writer here is independent of the loader under test: it records the
line of every field it writes, so a test can say where the error must point.
"""

from __future__ import annotations

import copy
import json
import math
import struct
from typing import Any

from hypothesis import strategies as st

from cell.limits import MAX_TEXT_CHARS, MAX_YAML_BYTES, MAX_YAML_DEPTH, MAX_YAML_NODES

Path_ = tuple[str | int, ...]

# --------------------------------------------------------------------------- writing YAML with known lines


def _scalar(v: Any) -> str:
    if v is None:
        return "null"
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return ".nan"
        if math.isinf(v):
            return ".inf" if v > 0 else "-.inf"
        return repr(v)
    return json.dumps(v)  # JSON strings are YAML double-quoted scalars


def _flow(v: Any) -> str:
    if isinstance(v, dict):
        return "{" + ", ".join(f"{json.dumps(k)}: {_flow(x)}" for k, x in v.items()) + "}"
    if isinstance(v, list):
        return "[" + ", ".join(_flow(x) for x in v) + "]"
    return _scalar(v)


def dump(data: dict) -> tuple[str, dict[Path_, int]]:
    """YAML text of ``data`` and the 1-based line of every field written on a line of its own.

    Mappings are written in block style one key a line, lists of mappings as
    block items, every other list in flow style on its key's line.
    """
    out: list[str] = []
    lines: dict[Path_, int] = {}

    def mapping(d: dict, indent: int, prefix: Path_, first: str | None = None) -> None:
        for n, (k, v) in enumerate(d.items()):
            lead = first if (first is not None and n == 0) else " " * indent
            here = prefix + (k,)
            if isinstance(v, dict) and v:
                out.append(f"{lead}{json.dumps(k)}:")
                lines[here] = len(out)
                mapping(v, indent + 2, here)
            elif isinstance(v, list) and v and all(isinstance(x, dict) and x for x in v):
                out.append(f"{lead}{json.dumps(k)}:")
                lines[here] = len(out)
                for i, item in enumerate(v):
                    lines[here + (i,)] = len(out) + 1
                    mapping(item, indent + 2, here + (i,), first=" " * indent + "- ")
            else:
                out.append(f"{lead}{json.dumps(k)}: {_flow(v)}")
                lines[here] = len(out)

    mapping(data, 0, ())
    return "\n".join(out) + "\n", lines


def line_of(lines: dict[Path_, int], path: Path_) -> int:
    """The line a field's error points at: its own, or that of the nearest ancestor written on a line of its own."""
    for n in range(len(path), 0, -1):
        if path[:n] in lines:
            return lines[path[:n]]
    return 1


def format_path(path: Path_) -> str:
    out = ""
    for p in path:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else p)
    return out


# --------------------------------------------------------------------------- one wrong value in a valid file


def paths(data: Any, prefix: Path_ = ()) -> list[Path_]:
    """Every field path of plain data: mapping entries and list items."""
    out: list[Path_] = []
    items = data.items() if isinstance(data, dict) else enumerate(data) if isinstance(data, list) else ()
    for k, v in items:
        out.append(prefix + (k,))
        out += paths(v, prefix + (k,))
    return out


def mapping_paths(data: Any) -> list[Path_]:
    """Paths of every mapping in ``data``, the top level included."""
    return [()] + [p for p in paths(data) if isinstance(get(data, p), dict)]


def get(data: Any, path: Path_) -> Any:
    for p in path:
        data = data[p]
    return data


def replaced(data: dict, path: Path_, value: Any) -> dict:
    out = copy.deepcopy(data)
    get(out, path[:-1])[path[-1]] = value
    return out


def with_key(data: dict, path: Path_, key: str, value: Any) -> dict:
    out = copy.deepcopy(data)
    get(out, path)[key] = value
    return out


# Values that no field of any file accepts, each a single problem wherever it stands: non-finite, out of
# range, too long, a boolean, text that is neither a name nor a file, a whole number beyond 64 bits.
BAD_VALUES = [math.nan, math.inf, -math.inf, 1e300, -1e300, 1e-300, 10**30, "x" * (MAX_TEXT_CHARS + 1), True,
              "two words!"]
UNKNOWN = "bogus_key"


@st.composite
def one_wrong_value(draw, data: dict) -> tuple[dict, Path_, str]:
    """(data with one defect, the path the error must name, a short label): a bad value, or an unknown key."""
    if draw(st.booleans()):
        path = draw(st.sampled_from(mapping_paths(data)))
        return with_key(data, path, UNKNOWN, draw(st.sampled_from([1, "x", [1]]))), path + (UNKNOWN,), "unknown key"
    path = draw(st.sampled_from(paths(data)))
    choices = BAD_VALUES if isinstance(get(data, path), dict) else BAD_VALUES + [{UNKNOWN: 1}]
    value = draw(st.sampled_from(choices))
    return replaced(data, path, value), path, f"{value!r:.30}"


# --------------------------------------------------------------------------- whole files that are not YAML, or too much of it


def alias_bomb(width: int, depth: int) -> str:
    """The "billion laughs": each level a list of ``width`` aliases of the one before; width**depth values."""
    lines = ['a0: &a0 ["lol"]']
    for i in range(1, depth + 1):
        lines.append(f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * width) + "]")
    return "\n".join(lines) + "\n"


def merge_bomb(depth: int) -> str:
    """Merge keys that double at each level: ``<<: [*a, *a]``."""
    lines = ["m0: &m0 {k: 1}"] + [f"m{i}: &m{i} {{<<: [*m{i - 1}, *m{i - 1}], k{i}: 1}}" for i in range(1, depth + 1)]
    return "\n".join(lines) + "\n"


def nested(depth: int, kind: str) -> str:
    if kind == "flow-list":
        return "a: " + "[" * depth + "1" + "]" * depth + "\n"
    if kind == "flow-map":
        return "a: " + "{b: " * depth + "1" + "}" * depth + "\n"
    return "".join("  " * i + f"k{i}:\n" for i in range(depth)) + "  " * depth + "leaf: 1\n"


def alias_deepening(levels: int) -> str:
    """Each alias nests the one before two levels deeper: short in the text, deep once expanded."""
    lines = ["d0: &d0 [1]"] + [f"d{i}: &d{i} [[*d{i - 1}]]" for i in range(1, levels + 1)]
    return "\n".join(lines) + "\n"


# (label, bytes, what the one error line must contain); each stops the loader at once: exactly one line
def _limit_cases(draw) -> tuple[str, bytes, str]:
    case = draw(st.sampled_from(["bomb", "merge", "deep", "alias-deep", "huge", "empty", "nul", "non-utf8",
                                 "syntax", "top-level", "two-docs", "long-key"]))
    if case == "bomb":
        width = draw(st.integers(3, 12))
        depth = max(draw(st.integers(3, 12)), math.ceil(math.log(MAX_YAML_NODES + 1) / math.log(width)) + 1)
        return case, alias_bomb(width, depth).encode(), f"more than {MAX_YAML_NODES} values"
    if case == "merge":
        return case, merge_bomb(draw(st.integers(16, 40))).encode(), f"more than {MAX_YAML_NODES} values"
    if case == "deep":
        depth = draw(st.integers(MAX_YAML_DEPTH + 1, 3000))
        kind = draw(st.sampled_from(["flow-list", "flow-map", "block"]))
        return case, nested(min(depth, 200) if kind == "block" else depth, kind).encode(), "nested more than"
    if case == "alias-deep":
        return case, alias_deepening(draw(st.integers(MAX_YAML_DEPTH, 3 * MAX_YAML_DEPTH))).encode(), "nested more than"
    if case == "huge":
        filler = draw(st.sampled_from([b"# a comment line\n", b"k: 1\n", b"\n"]))
        return case, filler * ((MAX_YAML_BYTES + 1000) // len(filler)), "too large"
    if case == "empty":
        return case, draw(st.sampled_from([b"", b"\n\n", b"   ", b"# only a comment\n", b"---\n", b"\xef\xbb\xbf"])), "empty"
    if case == "nul":
        text = draw(st.text(st.characters(min_codepoint=32, max_codepoint=126), max_size=40))
        at = draw(st.integers(0, len(text)))
        return case, (text[:at] + "\0" + text[at:]).encode(), "special characters are not allowed"
    if case == "non-utf8":
        text = draw(st.text(st.characters(min_codepoint=32, max_codepoint=126), max_size=40)).encode()
        at = draw(st.integers(0, len(text)))
        bad = draw(st.sampled_from([b"\xff", b"\xfe", b"\xc3", b"\x80", b"\xe9", b"\xed\xa0\x80"]))
        return case, text[:at] + bad + text[at:], "not UTF-8 text"
    if case == "syntax":
        return case, draw(st.sampled_from([b"a: [1, 2", b"a: {b: 1", b"a: 'open", b'a: "open', b"a: b: c",
                                           b"- a\nb: 1", b"a: 1\n b: 2\n  c", b"a: &x 1\nb: *y", b"@a: 1",
                                           b"{a: 1}}"])), "YAML syntax error"
    if case == "top-level":
        return case, draw(st.sampled_from([b"42", b"- 1\n- 2", b"just text", b"[a, b]", b"true"])), \
            "the top level must be a mapping"
    if case == "two-docs":
        return case, b"a: 1\n---\nb: 2\n", "expected a single document"
    return case, b"k" * 2000 + b": 1\n", "YAML syntax error"  # long-key: PyYAML's simple keys stop at 1024


limit_cases = st.composite(lambda draw: _limit_cases(draw))()


def yamlish(max_leaves: int = 12) -> st.SearchStrategy[bytes]:
    """Plain YAML data of any shape (mostly mappings with junk keys): never a valid cell file."""
    scalars = st.one_of(st.none(), st.booleans(), st.integers(-10**6, 10**6), st.floats(allow_nan=True),
                        st.text(max_size=20))
    tree = st.recursive(scalars, lambda kids: st.one_of(st.lists(kids, max_size=4),
                                                        st.dictionaries(st.text(min_size=1, max_size=8), kids, max_size=4)),
                        max_leaves=max_leaves)
    return st.dictionaries(st.text(min_size=1, max_size=10), tree, max_size=5).map(lambda d: dump(d)[0].encode())


garbage = st.one_of(st.binary(max_size=300), st.text(max_size=300).map(lambda t: t.encode("utf-8", "surrogatepass")),
                    yamlish())


# --------------------------------------------------------------------------- meshes


def binary_stl(faces: int, declared: int | None = None) -> bytes:
    return b"\0" * 80 + struct.pack("<I", faces if declared is None else declared) + b"\0" * (50 * faces)


@st.composite
def bad_mesh(draw) -> tuple[str, bytes]:
    """(extension, content) of a mesh file trimesh must not get away with: garbage, or too many faces."""
    kind = draw(st.sampled_from(["obj", "stl", "ply", "off"]))
    how = draw(st.sampled_from(["garbage", "text", "huge-count", "bad-numbers"]))
    if how == "garbage":
        return kind, draw(st.binary(max_size=400))
    if how == "text":
        return kind, draw(st.text(max_size=300)).encode("utf-8", "surrogatepass")
    if how == "huge-count":
        n = draw(st.integers(100_001, 10**12))
        return kind, {"obj": b"v 0 0 0\nv 1 0 0\nv 0 1 0\n" + b"f 1 2 3\n" * 100_001,
                      "stl": binary_stl(3, declared=n) if n < 2**32 else binary_stl(3, declared=2**32 - 1),
                      "ply": f"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
                             f"element face {n}\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n".encode(),
                      "off": f"OFF\n3 {n} 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n".encode()}[kind]
    value = draw(st.sampled_from(["nan", "inf", "-inf", "1e300", "1e-300", "-0", "1e999999"]))
    tetra = [("0", "0", "0"), ("1", "0", "0"), ("0", "1", "0"), ("0", "0", value)]
    if kind == "obj":
        return kind, ("".join(f"v {' '.join(v)}\n" for v in tetra) + "f 1 3 2\nf 1 2 4\nf 2 3 4\nf 1 4 3\n").encode()
    if kind == "off":
        return kind, ("OFF\n4 4 0\n" + "".join(f"{' '.join(v)}\n" for v in tetra) + "3 0 2 1\n3 0 1 3\n3 1 2 3\n3 0 3 2\n").encode()
    if kind == "ply":
        head = ("ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
                "element face 4\nproperty list uchar int vertex_indices\nend_header\n")
        return kind, (head + "".join(f"{' '.join(v)}\n" for v in tetra) + "3 0 2 1\n3 0 1 3\n3 1 2 3\n3 0 3 2\n").encode()
    return kind, ("solid t\n" + "".join(f"facet normal 0 0 0\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 0 {value}\n"
                                        "endloop\nendfacet\n" for _ in range(4)) + "endsolid t\n").encode()
