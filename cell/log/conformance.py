"""Foxglove's JSON Schema loader, ported: which schemas the viewer accepts, and what their messages may hold.

A JSON channel of an MCAP file is read by Foxglove (and by Lichtblick, its
open-source fork) through ``parseChannel``, which hands the channel's schema
to ``parseJsonSchema``. That function throws on anything it does not know,
and the viewer then drops the whole topic. :func:`parse_json_schema` is a
line-by-line port of its rules, raising :class:`SchemaError` with the
viewer's own messages:

    packages/mcap-support/src/parseJsonSchema.ts (MPL-2.0) of foxglove/studio
    and of lichtblick-suite/lichtblick, the same code as
    typescript/support/src/parseJsonSchema.ts of foxglove/mcap (MIT)

- the root and every nested object need ``"type": "object"`` and ``properties``;
- every property has one ``type`` among boolean, string, number, integer,
  object, array — a list of types, ``null`` or no type throws (so ``$ref``,
  ``enum`` without a type, ``anyOf``: all throw);
- ``oneOf`` only as alternatives whose ``const`` are all numbers (an enum of numbers);
- ``contentEncoding`` only ``base64``, on a string property (not on an array item);
- an array needs an ``items`` schema (one, not a tuple) whose type is a
  primitive or an object: no arrays of arrays.

Older Foxglove Studio (foxglove/studio before its mcap-support moved to
foxglove/mcap) typed ``integer`` as ``uint32``, the current code as
``float64``: :class:`Field` keeps ``integer`` so that messages can be held to
whole, non-negative numbers, which read right in both.

The viewer does not check messages against the schema; it plots and shows
them through the field list the schema gave. :func:`check_message` holds a
decoded message to that list — every key declared, every value of its
field's type, nested objects recursively — so that a log whose schema loads
also has every message where the panels look for it. A key left out is
fine (optional values are left out, never null: the parser has no null).
"""

from __future__ import annotations

import base64
import binascii
import json
import math
from dataclasses import dataclass

PRIMITIVES = ("bool", "string", "float64", "uint32", "uint8")


class SchemaError(ValueError):
    """A schema Foxglove's parser throws on; the message is the parser's own."""


class MessageError(ValueError):
    """A message that does not fit the field list of its channel's schema."""


@dataclass(frozen=True)
class Field:
    """One entry of a datatype's definitions, as ``parseJsonSchema`` emits it (MessageDefinitionField)."""

    name: str
    type: str  # a primitive of PRIMITIVES, or the name of a nested datatype (is_complex)
    is_array: bool = False
    is_complex: bool = False
    is_constant: bool = False
    value: object = None  # a constant's value
    integer: bool = False  # the schema said "integer" (uint32 in older Foxglove Studio, float64 now)


def _stringify(value) -> str:
    """JSON.stringify as the parser's messages print it (undefined for a missing key)."""
    return "undefined" if value is _MISSING else json.dumps(value, separators=(",", ":"), ensure_ascii=False)


_MISSING = object()


def _get(schema, key):
    """``schema[key]`` as JavaScript reads it: a property of an object, undefined otherwise."""
    if isinstance(schema, dict):
        return schema.get(key, _MISSING)
    return _MISSING


def parse_json_schema(root: dict, root_type_name: str) -> dict[str, tuple[Field, ...]]:
    """The datatypes (type name → fields) the viewer makes of a JSON Schema; SchemaError where it throws.

    Nested objects become types named ``<parent>.<field>``, as in the original.
    """
    datatypes: dict[str, tuple[Field, ...]] = {}

    def add_fields(schema, type_name: str, key_path: list[str]) -> None:
        if _get(schema, "type") != "object":
            raise SchemaError(f'Expected "type": "object" for schema {type_name}, got {_stringify(_get(schema, "type"))}')
        properties = _get(schema, "properties")
        if not isinstance(properties, dict):  # Object.entries(undefined) throws a TypeError
            raise SchemaError(f"Cannot convert undefined or null to object (the properties of {type_name})")
        fields: list[Field] = []
        for name, field in properties.items():
            path = ".".join(key_path + [name])
            one_of = _get(field, "oneOf")
            if isinstance(one_of, list):
                if all(isinstance(_get(a, "const"), (int, float)) and not isinstance(_get(a, "const"), bool)
                       for a in one_of):
                    for a in one_of:
                        title = _get(a, "title")
                        fields.append(Field(None if title is _MISSING else title, "uint32", is_constant=True,
                                            value=a["const"]))
                    fields.append(Field(name, "uint32"))
                    continue
                raise SchemaError(f"Unsupported type for {path}: oneOf alternatives must have number values")
            kind = _get(field, "type")
            if kind == "boolean":
                fields.append(Field(name, "bool"))
            elif kind == "string":
                encoding = _get(field, "contentEncoding")
                if encoding is _MISSING:
                    fields.append(Field(name, "string"))
                elif encoding == "base64":
                    fields.append(Field(name, "uint8", is_array=True))
                else:
                    raise SchemaError(f"Unsupported contentEncoding {_stringify(encoding)} in {path}")
            elif kind in ("number", "integer"):
                fields.append(Field(name, "float64", integer=kind == "integer"))
            elif kind == "object":
                nested = f"{type_name}.{name}"
                add_fields(field, nested, key_path + [name])
                fields.append(Field(name, nested, is_complex=True))
            elif kind == "array":
                items = _get(field, "items")
                if not isinstance(items, dict):  # itemSchema.type of undefined throws; of a tuple list is undefined
                    if items is _MISSING:
                        raise SchemaError(f"Cannot read properties of undefined (reading 'type') (the items of {path})")
                    raise SchemaError(f"Unsupported type undefined for array item {path}")
                item_kind = _get(items, "type")
                if item_kind == "boolean":
                    fields.append(Field(name, "bool", is_array=True))
                elif item_kind == "string":
                    if _get(items, "contentEncoding") is not _MISSING:
                        raise SchemaError(f"Unsupported contentEncoding {_stringify(items['contentEncoding'])} "
                                          f"for array item {path}")
                    fields.append(Field(name, "string", is_array=True))
                elif item_kind in ("number", "integer"):
                    fields.append(Field(name, "float64", is_array=True, integer=item_kind == "integer"))
                elif item_kind == "object":
                    nested = f"{type_name}.{name}"
                    add_fields(items, nested, key_path + [name])
                    fields.append(Field(name, nested, is_array=True, is_complex=True))
                else:
                    raise SchemaError(f"Unsupported type {_stringify(item_kind)} for array item {path}")
            else:  # "null", a list of types, a missing type ($ref, enum alone, anyOf, ...)
                raise SchemaError(f"Unsupported type {_stringify(kind)} for {path}")
        datatypes[type_name] = tuple(fields)

    add_fields(root, root_type_name, [])
    return datatypes


# --------------------------------------------------------------------------- messages


def check_message(datatypes: dict[str, tuple[Field, ...]], type_name: str, message, where: str = "") -> None:
    """Raise MessageError unless ``message`` (decoded JSON) fits ``datatypes[type_name]``.

    Every key must be a declared field; a value must have its field's type
    (bool, text, a finite number — whole and ≥ 0 where the schema said
    integer — a base64 text for bytes, an object of the nested type, or a
    list of these). Keys left out are fine.
    """
    if not isinstance(message, dict):
        raise MessageError(f"{where or type_name}: expected an object, got {_kind(message)}")
    fields = {f.name: f for f in datatypes[type_name] if not f.is_constant}
    constants = [f.value for f in datatypes[type_name] if f.is_constant]
    for key, value in message.items():
        at = f"{where}.{key}" if where else key
        field = fields.get(key)
        if field is None:
            raise MessageError(f"{at}: not a field of {type_name} (the schema declares {', '.join(fields) or 'none'})")
        if field.is_array and field.type != "uint8":
            if not isinstance(value, list):
                raise MessageError(f"{at}: expected a list, got {_kind(value)}")
            for i, item in enumerate(value):
                _check_value(datatypes, field, item, f"{at}[{i}]", constants)
        else:
            _check_value(datatypes, field, value, at, constants)


def _check_value(datatypes, field: Field, value, at: str, constants) -> None:
    if field.is_complex:
        check_message(datatypes, field.type, value, at)
        return
    kind = field.type
    if kind == "bool":
        ok = isinstance(value, bool)
    elif kind == "string":
        ok = isinstance(value, str)
    elif kind == "uint8":  # base64 text, decoded by the viewer
        ok = isinstance(value, str) and _is_base64(value)
    elif kind == "uint32":  # a oneOf enum of numbers
        ok = isinstance(value, (int, float)) and not isinstance(value, bool) and value in constants
    else:
        ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
        if ok and field.integer:
            ok = float(value).is_integer() and value >= 0
    if not ok:
        want = {"bool": "true or false", "string": "text", "uint8": "base64 text", "uint32": f"one of {constants}",
                "float64": "a whole number ≥ 0" if field.integer else "a finite number"}[kind]
        raise MessageError(f"{at}: expected {want}, got {_kind(value)} {json.dumps(value)[:40]}")


def _is_base64(text: str) -> bool:
    try:
        base64.b64decode(text, validate=True)
    except (binascii.Error, ValueError):
        return False
    return True


def _kind(value) -> str:
    return {dict: "an object", list: "a list", str: "text", bool: "a boolean", type(None): "null"}.get(
        type(value), "a number" if isinstance(value, (int, float)) else type(value).__name__)
