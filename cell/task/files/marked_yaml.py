"""Safe YAML parsing that remembers where every key, value and item was written.

Only plain data is built (mappings with text keys, sequences, scalars): no
object-building tags. Compared with ``yaml.safe_load``:

- every mapping key, mapping value and sequence item keeps its 1-based
  ``line:col`` mark, by field path (``("arm", "torque", "peak_Nm")``,
  ``("resting_poses", 0)``), so a validation error can point into the file;
- duplicate keys, non-text keys, unsupported tags and recursive aliases are
  problems, reported by path and mark, not silently resolved;
- ``yes/no/on/off`` stay text (only ``true/false`` are booleans), and
  ``1e3`` / ``2.7e-3`` are numbers (YAML 1.1 demands a dot and a signed
  exponent, which surprises everyone);
- the limits of :mod:`cell.limits` hold while parsing, not after: nesting
  depth and the number of values (after alias expansion, so a "billion
  laughs" stops at the cap), the length of any text and the size of whole
  numbers; merge keys (``<<: *base``) are expanded here, within those caps.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Any

import yaml

from cell.limits import MAX_INT, MAX_TEXT_CHARS, MAX_YAML_DEPTH, MAX_YAML_NODES

FieldPath = tuple[str | int, ...]

_STD = "tag:yaml.org,2002:"
_MAP_TAG = _STD + "map"
_SEQ_TAG = _STD + "seq"
_MERGE_TAG = _STD + "merge"


@dataclass(frozen=True, order=True)
class Mark:
    """A position in a text file, 1-based."""

    line: int
    col: int

    def __str__(self) -> str:
        return f"{self.line}:{self.col}"


def _mark(m: yaml.Mark) -> Mark:
    return Mark(m.line + 1, m.column + 1)


@dataclass
class Marks:
    """Where each part of a document was written.

    Attributes
    ----------
    keys : field path → mark of the key of a mapping entry.
    values : field path → mark of a value: a mapping entry's value, a
        sequence item, or (path ``()``) the document itself.
    """

    keys: dict[FieldPath, Mark] = field(default_factory=dict)
    values: dict[FieldPath, Mark] = field(default_factory=dict)

    def at(self, path: FieldPath) -> Mark:
        """Mark of ``path``, or of its nearest written ancestor.

        A mapping entry is marked at its key (where the eye looks for
        ``peak_Nm: -3``), a sequence item at the item.
        """
        path = tuple(path)
        while True:
            if path in self.keys:
                return self.keys[path]
            if path in self.values:
                return self.values[path]
            if not path:
                return Mark(1, 1)
            path = path[:-1]


@dataclass(frozen=True)
class Problem:
    """A structural problem of a document: at ``mark``, about ``path``.

    ``dropped`` says the value at ``path`` was left out of the data (so
    validation errors about it would only repeat this one).
    """

    mark: Mark
    path: FieldPath
    message: str
    dropped: bool = False


class YamlSyntaxError(Exception):
    """The text is not YAML at all (or not one document); nothing was built."""

    def __init__(self, mark: Mark, message: str) -> None:
        super().__init__(message)
        self.mark = mark
        self.message = message


class YamlLimitError(YamlSyntaxError):
    """The document is YAML but beyond a limit of :mod:`cell.limits` (too deep, too many values)."""


def _too_deep() -> str:
    return f"nested more than {MAX_YAML_DEPTH} levels deep (the limit for cell files; see docs/input_limits.md)"


def _too_many() -> str:
    return (f"more than {MAX_YAML_NODES} values, counting each use of an alias "
            f"(the limit for cell files; see docs/input_limits.md)")


@dataclass(frozen=True)
class Parsed:
    """A parsed document: its data (``None`` if empty), marks and structural problems."""

    data: Any
    marks: Marks
    problems: tuple[Problem, ...]


class MarkedLoader(yaml.SafeLoader):
    """SafeLoader with YAML-1.2-like booleans and floats (see the module docstring) and a nesting cap.

    The composer is recursive, one level per nested mapping or list: without
    a cap, ``[[[[...]]]]`` a few thousand deep overflows the Python stack.
    """

    def __init__(self, stream: str) -> None:
        super().__init__(stream)
        self.depth = 0
        self.nodes = 0

    def compose_node(self, parent, index):
        self.depth += 1
        self.nodes += 1
        if self.depth > MAX_YAML_DEPTH:
            raise YamlLimitError(_mark(self.peek_event().start_mark), _too_deep())
        if self.nodes > MAX_YAML_NODES:
            raise YamlLimitError(_mark(self.peek_event().start_mark), _too_many())
        try:
            return super().compose_node(parent, index)
        finally:
            self.depth -= 1


MarkedLoader.yaml_implicit_resolvers = {
    first: [(tag, rx) for tag, rx in resolvers if tag != "tag:yaml.org,2002:bool"]
    for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
MarkedLoader.add_implicit_resolver(
    "tag:yaml.org,2002:bool", re.compile(r"^(?:true|True|TRUE|false|False|FALSE)$"), list("tTfF")
)
MarkedLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$"),
    list("-+0123456789."),
)


def _position(text: str, index: int) -> Mark:
    line = text.count("\n", 0, index) + 1
    return Mark(line, index - (text.rfind("\n", 0, index) + 1) + 1)


def _syntax(e: yaml.MarkedYAMLError) -> tuple[Mark, str]:
    """Mark and message of a scanner/parser/composer error."""
    mark = e.problem_mark or e.context_mark
    what = e.problem or e.context or "invalid YAML"
    if e.problem and e.context:
        if e.problem.startswith("but"):
            what = f"{e.context}, {e.problem}"
        elif e.context_mark is not None:
            what = f"{e.problem} ({e.context} at {_mark(e.context_mark)})"
    return (_mark(mark) if mark else Mark(1, 1)), f"YAML syntax error: {what}"


def _tag(tag: str) -> str:
    return "!!" + tag.removeprefix(_STD) if tag.startswith(_STD) else tag


def parse(text: str) -> Parsed:
    """Parse one YAML document into plain data with marks.

    Parameters
    ----------
    text : str — the whole file.

    Returns
    -------
    Parsed — ``data`` is ``None`` for an empty document.

    Raises
    ------
    YamlSyntaxError — for text that is not a single YAML document.
    """
    try:
        loader = MarkedLoader(text)  # the reader checks the characters here
        node = loader.get_single_node()
    except yaml.MarkedYAMLError as e:
        raise YamlSyntaxError(*_syntax(e)) from None
    except yaml.reader.ReaderError as e:
        raise YamlSyntaxError(_position(text, e.position), f"YAML syntax error: {e.reason}") from None
    except yaml.YAMLError as e:  # any other failure without a mark
        raise YamlSyntaxError(Mark(1, 1), f"YAML syntax error: {e}") from None
    try:
        marks = Marks()
        if node is None:
            return Parsed(None, marks, ())
        walker = _Walker(loader, marks)
        marks.values[()] = _mark(node.start_mark)
        data = walker.build(node, ())
        return Parsed(data, marks, tuple(walker.problems))
    finally:
        loader.dispose()


class _Walker:
    """Builds plain data from a node graph, recording marks and problems, within the limits."""

    def __init__(self, loader: MarkedLoader, marks: Marks) -> None:
        self.loader = loader
        self.marks = marks
        self.problems: list[Problem] = []
        self.visited = 0
        self.depth = 0  # nesting plus merge chains: what the recursion here costs
        self.stack: set[int] = set()

    def problem(self, node: yaml.Node, path: FieldPath, message: str, dropped: bool = False) -> None:
        self.problems.append(Problem(_mark(node.start_mark), path, message, dropped))

    def build(self, node: yaml.Node, path: FieldPath) -> Any:
        self.visited += 1
        if self.visited > MAX_YAML_NODES:  # aliases expand here: a small file can stand for 10^9 values
            raise YamlLimitError(_mark(node.start_mark), _too_many())
        if id(node) in self.stack:
            self.problem(node, path, "recursive alias (a value that contains itself)", dropped=True)
            return None
        if isinstance(node, yaml.ScalarNode):
            return self._scalar(node, path)
        if (isinstance(node, yaml.MappingNode) and node.tag != _MAP_TAG) or (
            isinstance(node, yaml.SequenceNode) and node.tag != _SEQ_TAG
        ):
            self.problem(node, path, f"unsupported tag {_tag(node.tag)} (plain mappings and lists only)", dropped=True)
            return None
        if self.depth >= MAX_YAML_DEPTH:  # an alias can nest deeper than the text shows
            raise YamlLimitError(_mark(node.start_mark), _too_deep())
        self.stack.add(id(node))
        self.depth += 1
        try:
            if isinstance(node, yaml.SequenceNode):
                return self._sequence(node, path)
            return self._mapping(node, path)
        finally:
            self.depth -= 1
            self.stack.discard(id(node))

    def _scalar(self, node: yaml.ScalarNode, path: FieldPath, dropped: bool = True) -> Any:
        """The scalar's value, or None with a problem (``dropped``: the value at ``path`` is left out)."""
        if len(node.value) > MAX_TEXT_CHARS:
            self.problem(node, path, f"longer than {MAX_TEXT_CHARS} characters (got {len(node.value)}; "
                                     f"the limit for cell files)", dropped)
            return None
        try:
            value = self.loader.construct_object(node)
        except yaml.YAMLError:  # a tag SafeConstructor does not know
            self.problem(node, path, f"unsupported tag {_tag(node.tag)} (plain values only)", dropped)
            return None
        except (ValueError, OverflowError) as e:  # a date like 2024-13-45, a number Python will not convert
            self.problem(node, path, f"cannot read {_tag(node.tag)} value {node.value[:40]!r} ({e})", dropped)
            return None
        if isinstance(value, int) and not isinstance(value, bool) and abs(value) > MAX_INT:
            self.problem(node, path, f"whole number too large: at most {MAX_INT} in magnitude "
                                     f"(got {len(str(abs(value)))} digits)", dropped)
            return None
        return value

    def _sequence(self, node: yaml.SequenceNode, path: FieldPath) -> list:
        items = []
        for i, child in enumerate(node.value):
            self.marks.values[path + (i,)] = _mark(child.start_mark)
            items.append(self.build(child, path + (i,)))
        return items

    def _mapping(self, node: yaml.MappingNode, path: FieldPath) -> dict:
        merges = [(k, v) for k, v in node.value if isinstance(k, yaml.ScalarNode) and k.tag == _MERGE_TAG]
        out = self._merged(merges, path)
        inherited = set(out)  # keys from `<<:`; the mapping's own keys override them
        for key_node, value_node in node.value:
            if (key_node, value_node) in merges:
                continue
            reported = len(self.problems)
            key = self._scalar(key_node, path, dropped=False) if isinstance(key_node, yaml.ScalarNode) else key_node
            if len(self.problems) > reported:
                continue  # a key too long, or of a tag we do not read: said once (the mapping's other keys stay)
            if not isinstance(key, str):
                shown = "a mapping or list" if isinstance(key, yaml.Node) else repr(key)
                self.problem(key_node, path, f"keys must be text (got {shown})")
                continue
            here = path + (key,)
            if key in out and key not in inherited:
                first = self.marks.keys[here]
                self.problem(key_node, here, f"duplicate key {key!r} (first given at line {first.line}, col {first.col})")
                continue
            inherited.discard(key)
            self.marks.keys[here] = _mark(key_node.start_mark)
            self.marks.values[here] = _mark(value_node.start_mark)
            out[key] = self.build(value_node, here)
        return out

    def _merged(self, merges: list, path: FieldPath) -> dict:
        """The entries that ``<<: *a`` / ``<<: [*a, *b]`` bring in (an earlier source wins, as YAML says)."""
        out: dict[str, Any] = {}
        for key_node, value_node in merges:
            sources = value_node.value if isinstance(value_node, yaml.SequenceNode) else [value_node]
            for source in sources:
                if not isinstance(source, yaml.MappingNode):
                    self.problem(source, path, "a merge (<<) takes a mapping or a list of mappings", dropped=True)
                    continue
                data = self.build(source, path)
                for key, value in (data or {}).items():
                    out.setdefault(key, value)
        return out
