"""The log as Foxglove's own loader reads it: every JSON schema parses, every message fits, the layout binds.

The parser's rules are ported in :mod:`cell.log.conformance` (from
``packages/mcap-support/src/parseJsonSchema.ts`` of foxglove/studio and
lichtblick-suite/lichtblick); here they are held to the viewer's own error
messages, applied to every schema the log writes and to every message of a
real run, and the shipped layout is resolved against that run's schemas and
data. ``python tools/foxglove_check.py RUN.mcap`` runs the viewer's real
JavaScript on a log (it needs npm, so it is not part of the suite).
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import jsonschema
import pytest
from mcap.reader import make_reader

from cell.log.conformance import MessageError, SchemaError, check_message, parse_json_schema
from cell.log.schemas import JSON_SCHEMAS
from cell.run import RunOptions, run_job

ROOT = Path(__file__).resolve().parents[1]
LAYOUT = ROOT / "tools" / "foxglove_layout.json"


def _root(**properties) -> dict:
    return {"type": "object", "properties": properties}


# What the viewer said of the schemas this project used to write (issue 12), verbatim but for the channel prefix.
REFUSED = [
    (_root(theta_ref={"type": ["number", "null"]}), 'Unsupported type ["number","null"] for theta_ref'),
    (_root(virtual_goal={"type": ["object", "null"], "properties": {}}), 'Unsupported type ["object","null"] for virtual_goal'),
    (_root(points={"type": "array", "items": {"type": "array", "items": {"type": "number"}}}),
     'Unsupported type "array" for array item points'),
    (_root(kind={"enum": ["target", "collision"]}), "Unsupported type undefined for kind"),
    (_root(parts={"type": "array"}), "Cannot read properties of undefined (reading 'type')"),
    (_root(plan={"type": "object"}), "Cannot convert undefined or null to object"),
    (_root(x={"$ref": "#/$defs/x"}), "Unsupported type undefined for x"),
    (_root(x={"type": "null"}), 'Unsupported type "null" for x'),
    (_root(a=_root(b={"anyOf": [{"type": "number"}]})), "Unsupported type undefined for a.b"),
    (_root(pair={"type": "array", "prefixItems": [{"type": "number"}], "items": False}),
     "Unsupported type undefined for array item pair"),
    (_root(v={"oneOf": [{"const": "a"}, {"const": 1}]}), "Unsupported type for v: oneOf alternatives must have number values"),
    (_root(data={"type": "string", "contentEncoding": "base16"}), 'Unsupported contentEncoding "base16" in data'),
    (_root(s={"type": "array", "items": {"type": "string", "contentEncoding": "base64"}}),
     'Unsupported contentEncoding "base64" for array item s'),
    ({"type": ["object", "null"], "properties": {}}, 'Expected "type": "object" for schema T, got ["object","null"]'),
]


@pytest.mark.parametrize("schema, message", REFUSED, ids=[m[:40] for _, m in REFUSED])
def test_the_port_refuses_what_the_viewer_refuses(schema, message):
    with pytest.raises(SchemaError) as e:
        parse_json_schema(schema, "T")
    assert str(e.value).startswith(message)


def test_the_port_builds_the_viewers_field_list():
    types = parse_json_schema(_root(
        flag={"type": "boolean"}, name={"type": "string"}, blob={"type": "string", "contentEncoding": "base64"},
        n={"type": "integer"}, level={"oneOf": [{"title": "LOW", "const": 0}, {"title": "HIGH", "const": 1}]},
        p={"type": "array", "items": _root(x={"type": "number"})}, tags={"type": "array", "items": {"type": "string"}},
        pose=_root(q=_root(w={"type": "number"}))), "T")
    assert set(types) == {"T", "T.p", "T.pose", "T.pose.q"}
    by_name = {f.name: f for f in types["T"]}
    assert by_name["flag"].type == "bool" and by_name["blob"].type == "uint8" and by_name["blob"].is_array
    assert by_name["n"].type == "float64" and by_name["n"].integer
    assert by_name["LOW"].is_constant and by_name["HIGH"].value == 1 and by_name["level"].type == "uint32"
    assert by_name["p"].is_complex and by_name["p"].is_array and by_name["p"].type == "T.p"
    assert by_name["tags"] == type(by_name["tags"])("tags", "string", is_array=True)
    check_message(types, "T", {"flag": True, "blob": "AAEC", "level": 1, "p": [{"x": 1}], "pose": {"q": {"w": 1.0}}})
    for bad in ({"flag": 1}, {"level": 2}, {"n": -1}, {"n": 0.5}, {"p": [[1, 2]]}, {"pose": {"q": {"w": None}}},
                {"extra": 1}, {"pose": {"q": {"x": 1.0}}}, {"tags": "a"}, {"blob": "***"}):
        with pytest.raises(MessageError):
            check_message(types, "T", bad)


@pytest.mark.parametrize("name", sorted(JSON_SCHEMAS))
def test_every_schema_the_log_writes_parses(name):
    schema = JSON_SCHEMAS[name]
    types = parse_json_schema(schema, name)
    assert types[name] and all(f.name for fields in types.values() for f in fields)
    jsonschema.Draft202012Validator.check_schema(schema)


@pytest.fixture(scope="module")
def paper_log(tmp_path_factory):
    out = tmp_path_factory.mktemp("fox") / "paper.mcap"
    result = run_job(ROOT / "tasks" / "paper_throw.yaml", out, RunOptions(images=True))
    assert result.success
    return out


def _json_messages(path):
    """(schema record, topic, decoded message) of every JSON message, in file order."""
    with open(path, "rb") as stream:
        for schema, channel, message in make_reader(stream).iter_messages():
            if channel.message_encoding == "json":
                yield schema, channel.topic, json.loads(message.data)


def test_every_message_of_a_run_fits_its_schema(paper_log):
    """The schema as the log carries it parses; every message fits its field list and its required keys."""
    parsed, seen, keys, phases = {}, {}, {}, set()
    for schema, topic, msg in _json_messages(paper_log):
        if schema.id not in parsed:
            assert schema.encoding == "jsonschema"
            data = json.loads(schema.data)
            parsed[schema.id] = (parse_json_schema(data, schema.name), jsonschema.Draft202012Validator(data))
        types, validator = parsed[schema.id]
        check_message(types, schema.name, msg, topic)
        validator.validate(msg)
        seen[topic] = seen.get(topic, 0) + 1
        keys.setdefault(topic, set()).update(msg)
        if topic == "/arm/state":
            phases.add(msg["phase"])
    assert set(seen) == {"/arm/state", "/arm/grasp", "/plan", "/camera/markers", "/camera/fit", "/learning",
                         "/job/goals", "/contacts", "/cycle", "/outcome", "/summary"}
    # the production cell's cycle, phase by phase; the queue and the rate in the summary
    assert {"load", "carry", "dwell", "motion", "brake", "return"} <= phases  # (one part: it never waits)
    assert {"wait_s", "load_s", "carry_s", "throw_s", "brake_s", "return_s", "settle_s"} <= keys["/cycle"]
    assert {"throughput"} <= keys["/summary"]
    # what a user plots is there: θ against θ_ref, the grasp margins, the errors per trial
    assert {"theta", "theta_ref", "theta_dot_ref"} <= keys["/arm/state"]
    assert {"margin_N", "margin_M_A", "margin_M_B", "margin_M_A_plant"} <= keys["/arm/grasp"]
    assert {"trial", "error_measured", "error_true", "has_measurement"} <= keys["/learning"]


def test_a_message_that_breaks_its_schema_is_caught(paper_log):
    """The check can fail: a real message with a wrong type, a null or an undeclared key does not fit."""
    schema, topic, msg = next(m for m in _json_messages(paper_log) if m[1] == "/arm/state")
    types = parse_json_schema(json.loads(schema.data), schema.name)
    for change in ({"theta": "0.1"}, {"theta_ref": None}, {"theta_deg": 5.7}, {"order": 1.5}, {"phase": 1}):
        with pytest.raises(MessageError):
            check_message(types, schema.name, {**msg, **change})


# --------------------------------------------------------------------------- the layout

_PATH = re.compile(r"^(/[A-Za-z0-9_/-]+)((?:\{[^}]*\})*)((?:\.[A-Za-z0-9_]+(?:\[\d*:?\d*\])?(?:\{[^}]*\})*)*)$")
_STEP = re.compile(r"\.([A-Za-z0-9_]+)(\[\d*:?\d*\])?((?:\{[^}]*\})*)")
_FILTER = re.compile(r"\{([A-Za-z0-9_.]+)==(true|false|-?\d+(?:\.\d+)?|'[^']*'|\"[^\"]*\")\}")


def _filters(text: str) -> list[tuple[list[str], object]]:
    out = []
    for name, value in _FILTER.findall(text):
        out.append((name.split("."), json.loads(value.replace("'", '"'))))
    assert "".join(f"{{{n}=={v}}}" for n, v in _FILTER.findall(text)) == text, f"unparsed filter {text!r}"
    return out


def _field(types, type_name, name):
    match = [f for f in types[type_name] if f.name == name and not f.is_constant]
    assert match, f"{type_name} has no field {name!r}"
    return match[0]


def _resolve(path: str, schemas: dict) -> tuple[str, list]:
    """(topic, [(field, filters) ...]) of a message path, every field and filter checked against the topic's schema."""
    m = _PATH.match(path)
    assert m, f"not a message path: {path!r}"
    topic, top_filters, rest = m.groups()
    assert topic in schemas, f"{path}: the log has no topic {topic}"
    name, types = schemas[topic]
    steps, type_name = [], name

    def check_filters(filters, type_name):
        for names, value in filters:
            t = type_name
            for n in names[:-1]:
                t = _field(types, t, n).type
            f = _field(types, t, names[-1])
            assert {bool: "bool", str: "string"}.get(type(value), "float64") == f.type, f"{path}: filter {names} on {f.type}"

    check_filters(_filters(top_filters), name)
    steps.append((None, _filters(top_filters)))
    for field_name, index, filters in _STEP.findall(rest):
        f = _field(types, type_name, field_name)
        assert not index or f.is_array, f"{path}: {field_name} is not a list"
        assert not (f.is_array and not index and f.is_complex), f"{path}: {field_name} is a list of objects: index it"
        type_name = f.type if f.is_complex else type_name
        check_filters(_filters(filters), type_name)
        steps.append((field_name, _filters(filters)))
    return topic, steps


def _matches(msg, filters) -> bool:
    for names, value in filters:
        v = msg
        for n in names:
            v = v.get(n) if isinstance(v, dict) else None
        if v is None or v != value:
            return False
    return True


def _values(messages, steps) -> list:
    """The plotted values of a resolved path over decoded messages (as the viewer collects them: a missing key: none)."""
    out = []
    for msg in messages:
        v = msg
        for name, filters in steps:
            if name is not None:
                v = v.get(name) if isinstance(v, dict) else None
            if v is None or not _matches(v, filters):
                v = None
                break
        if isinstance(v, (int, float)) and not isinstance(v, bool):
            out.append(v)
    return out


def layout_bindings(layout: dict) -> tuple[list, list, dict]:
    """(message paths of the plots, with their panel; [(panel, topic, schema the panel needs)]; plots' x paths)."""
    paths, topics, x_paths = [], [], {}
    for panel, config in layout["configById"].items():
        kind = panel.split("!")[0]
        assert config.get("foxglovePanelTitle"), f"{panel} has no foxglovePanelTitle"
        assert "title" not in config, f"{panel}: the viewer reads foxglovePanelTitle, not title"
        if kind == "Plot":
            paths += [(panel, p["value"]) for p in config["paths"]]
            if config["xAxisVal"] == "custom":
                x_paths[panel] = config["xAxisPath"]["value"]
        elif kind == "3D":
            topics += [(panel, t, "foxglove.SceneUpdate") for t, c in config["topics"].items() if c["visible"]]
        elif kind == "Image":
            topics.append((panel, config["imageMode"]["imageTopic"], "foxglove.CompressedImage"))
        elif kind == "RosOut":
            topics.append((panel, config["topicToRender"], "foxglove.Log"))
        elif kind == "RawMessages":
            topics.append((panel, config["topicPath"], None))
        else:
            raise AssertionError(f"{panel}: a panel this test does not know")
    return paths, topics, x_paths


def test_the_layout_binds_to_the_log(paper_log):
    """Every panel's topic exists with the schema it needs; every plotted path resolves and has values to plot."""
    layout = json.loads(LAYOUT.read_text())
    panels = set(layout["configById"])
    text = json.dumps(layout["layout"])
    assert panels == set(re.findall(r'"([A-Za-z0-9]+![A-Za-z0-9_]+)"', text)), "every panel placed once in the layout"
    schemas, messages = {}, {}
    with open(paper_log, "rb") as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()
        for channel in summary.channels.values():
            record = summary.schemas[channel.schema_id]
            types = parse_json_schema(json.loads(record.data), record.name) if channel.message_encoding == "json" else None
            schemas[channel.topic] = (record.name, types)
    for _, topic, msg in _json_messages(paper_log):
        messages.setdefault(topic, []).append(msg)
    paths, topics, x_paths = layout_bindings(layout)
    assert len(paths) >= 20 and {t for _, t, _ in topics} >= {"/scene/cell", "/scene/arm", "/scene/parts",
                                                               "/scene/flights", "/camera/image", "/events", "/outcome"}
    for panel, topic, schema in topics:
        assert topic in schemas, f"{panel}: the log has no topic {topic}"
        assert schema is None or schemas[topic][0] == schema, f"{panel}: {topic} carries {schemas[topic][0]}"
    plotted = {}
    for panel, path in paths:
        topic, steps = _resolve(path, schemas)
        values = _values(messages[topic], steps)
        assert len(values) >= 2, f"{panel}: {path} has {len(values)} values in a run"
        plotted.setdefault(panel, []).append(len(values))
    for panel, x in x_paths.items():  # a custom x axis pairs x and y by index: they must come in the same number
        topic, steps = _resolve(x, schemas)
        prefix = x[:x.index("}") + 1] if "{" in x else x.split(".")[0]  # and from the same messages, whatever the run
        assert all(p["value"].startswith(prefix + ".") for p in layout["configById"][panel]["paths"]), panel
        assert set(plotted[panel]) == {len(_values(messages[topic], steps))}, f"{panel}: x and y come unpaired"
    assert {"Plot!grasp_margins", "Plot!learning"} <= set(plotted)
    learning = layout["configById"]["Plot!learning"]
    assert learning["xAxisPath"]["value"].endswith(".trial") and all("error" in p["value"] for p in learning["paths"])
