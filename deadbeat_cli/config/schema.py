"""The JSON Schema (draft 2020-12) of the config tree, generated from the dataclasses of the config package.

A YAML language server given this schema completes and checks ``configs/*.yaml`` in an editor. The
schema is read from the same places the loader validates from: the annotations give the types
(``Literal`` an enum, ``X | None`` a null, ``X | Auto`` the string ``auto``, a ``tuple`` a list of
fixed or any non-zero length), the field metadata the ranges (``gt``/``ge``/``lt``/``le`` for the
value or, for a list, each of its items; ``each`` for the items of a box), and the comments above or
beside a field in the source its description. Every section is partial (the loader completes it from
the defaults) and takes no other key.

What the schema cannot say stays with the loader: bounds ordered (low < high), a COM within its
link, grid steps that divide their range, settings that need each other (``torque_limit``), a URDF
that is a planar 5-link chain, and that an integer field refuses ``1.0`` (JSON Schema counts it an
integer).
"""

from __future__ import annotations

import ast
import dataclasses
import inspect
import io
import re
import sys
import tokenize
import types
import typing
from typing import Any, Literal

from . import AUTO, Auto, Config, ModelConfig

DRAFT = "https://json-schema.org/draft/2020-12/schema"
#: field metadata key -> JSON Schema keyword
RANGE_KEYWORDS = {"gt": "exclusiveMinimum", "ge": "minimum", "lt": "exclusiveMaximum", "le": "maximum"}


def config_schema() -> dict[str, Any]:
    """The JSON Schema of a config file: ``Config`` and its sections under ``$defs``."""
    defs: dict[str, Any] = {}
    docs = _field_comments(sys.modules[Config.__module__])
    root = _object(Config, defs, docs)
    g = next(f for f in dataclasses.fields(ModelConfig) if f.name == "g")
    defs["ModelFromUrdf"] = {
        "type": "object",
        "description": _doc(ModelConfig),
        "properties": {"urdf": {"type": "string", "pattern": r"\S", "description": "URDF file"},
                       "g": _field(g, ModelConfig, defs, docs)},
        "required": ["urdf"],
        "additionalProperties": False,
    }
    props = root["properties"]
    props["model"] = {"description": props["model"]["description"],
                      "anyOf": [{"$ref": "#/$defs/ModelConfig"}, {"$ref": "#/$defs/ModelFromUrdf"}]}
    return {"$schema": DRAFT, "title": "deadbeat config", **root, "type": ["object", "null"],
            "$defs": dict(sorted(defs.items()))}


def _doc(cls: type, summary: bool = False) -> str:
    """The class docstring on one line (``summary``: its first paragraph)."""
    text = inspect.cleandoc(cls.__doc__ or "")
    return " ".join((text.split("\n\n")[0] if summary else text).split()).replace("``", "`")


def _object(cls: type, defs: dict[str, Any], docs: dict[tuple[str, str], str]) -> dict[str, Any]:
    """The schema of one section: every field optional, no other key."""
    return {"type": "object", "description": _doc(cls),
            "properties": {f.name: _field(f, cls, defs, docs) for f in dataclasses.fields(cls)},
            "additionalProperties": False}


def _field(f: dataclasses.Field, cls: type, defs: dict[str, Any],
           docs: dict[tuple[str, str], str]) -> dict[str, Any]:
    tp = typing.get_type_hints(cls)[f.name]
    meta = dict(f.metadata)
    out = _type(tp, meta, defs, docs)
    # no comment of its own: a section takes its docstring, another field its class's summary
    text = docs.get((cls.__name__, f.name)) or (
        _doc(tp) if dataclasses.is_dataclass(tp) else _doc(cls, summary=True))
    if meta.get("unit"):
        text = f"{text} ({meta['unit']})" if text else meta["unit"]
    if _allows_auto(tp):
        text = (f"{text}. " if text else "") + ("auto: derived from the robot (robot.py); the default "
                                                "of a file that sets model:")
    if text:
        out["description"] = text
    if not dataclasses.is_dataclass(tp) and f.default is not dataclasses.MISSING:
        out["default"] = list(f.default) if isinstance(f.default, tuple) else f.default
    return out


def _allows_auto(tp: Any) -> bool:
    return typing.get_origin(tp) in (typing.Union, types.UnionType) and Auto in typing.get_args(tp)


def _range(meta: dict[str, Any]) -> dict[str, float]:
    return {kw: meta[k] for k, kw in RANGE_KEYWORDS.items() if meta.get(k) is not None}


def _type(tp: Any, meta: dict[str, Any], defs: dict[str, Any],
          docs: dict[tuple[str, str], str]) -> dict[str, Any]:
    """The schema of a value of annotation ``tp`` as the loader's ``_coerce`` reads it."""
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if dataclasses.is_dataclass(tp):
        if tp.__name__ not in defs:
            defs[tp.__name__] = {}  # placeholder: a section used twice is generated once
            defs[tp.__name__] = _object(tp, defs, docs)
        return {"$ref": f"#/$defs/{tp.__name__}"}
    if origin is Literal:
        return {"enum": list(args)}
    if origin in (typing.Union, types.UnionType):
        inner = [a for a in args if a is not type(None) and a is not Auto]
        options = [_type(inner[0], meta, defs, docs)]
        if type(None) in args:
            options.append({"type": "null"})
        if Auto in args:
            options.append({"const": AUTO})
        return options[0] if len(options) == 1 else {"anyOf": options}
    if origin is tuple:
        item_meta = {**meta, **meta.get("each", {})}
        if len(args) == 2 and args[1] is Ellipsis:
            return {"type": "array", "items": _type(args[0], item_meta, defs, docs), "minItems": 1}
        return {"type": "array", "prefixItems": [_type(a, item_meta, defs, docs) for a in args],
                "items": False, "minItems": len(args), "maxItems": len(args)}
    names = {float: "number", int: "integer", bool: "boolean", str: "string"}
    if tp not in names:
        raise TypeError(f"unsupported config type {tp!r}")  # programming error, as in the loader
    out: dict[str, Any] = {"type": names[tp]}
    if tp in (float, int):
        out.update(_range(meta))
    return out


def _field_comments(module: types.ModuleType) -> dict[tuple[str, str], str]:
    """(class, field) -> the comment that documents the field in the module's source.

    The comment lines right above a field (``#:`` or ``#``) and a comment at the end of its line. A
    ``#:`` comment documents the field below it; a plain ``#`` block above a field documents the run of
    fields it heads, up to the next comment or blank line (``# design adaptive: total simulations,
    ...`` over its six fields). A field with neither takes the sentences of the class docstring and
    of the comments of the fields before it that name it in double backticks (``kd`` None means ...).
    """
    try:
        source = inspect.getsource(module)
    except (OSError, TypeError):
        return {}
    lines = source.splitlines()
    trailing: dict[int, str] = {}
    for tok in tokenize.generate_tokens(io.StringIO(source).readline):
        if tok.type == tokenize.COMMENT and lines[tok.start[0] - 1][:tok.start[1]].strip():
            trailing[tok.start[0]] = _strip(tok.string)
    out: dict[tuple[str, str], str] = {}
    for node in ast.parse(source).body:
        if not isinstance(node, ast.ClassDef):
            continue
        group = ""
        previous_end = node.lineno
        prose = [ast.get_docstring(node) or ""]
        for stmt in node.body:
            if not (isinstance(stmt, ast.AnnAssign) and isinstance(stmt.target, ast.Name)):
                continue
            above = []
            i = stmt.lineno - 2  # 0-based index of the line above
            while i >= previous_end and lines[i].strip().startswith("#"):
                above.insert(0, lines[i].strip())
                i -= 1
            if above:
                group = "" if above[0].startswith("#:") else " ".join(_strip(c) for c in above)
                text = " ".join(_strip(c) for c in above)
            elif lines[stmt.lineno - 2].strip():
                text = group  # still in the run of fields a plain comment heads
            else:
                text = group = ""
            tail = " ".join(trailing[n] for n in range(stmt.lineno, (stmt.end_lineno or stmt.lineno) + 1)
                            if n in trailing)
            text = "; ".join(t for t in (text, tail) if t)
            if text:
                prose.append(text)
            else:
                sentences = re.split(r"(?<=\.)\s+", " ".join(". ".join(prose).split()))
                text = " ".join(dict.fromkeys(c for c in sentences if f"``{stmt.target.id}``" in c))
            if text:
                out[(node.name, stmt.target.id)] = text.replace("``", "`")
            previous_end = stmt.end_lineno or stmt.lineno
    return out


def _strip(comment: str) -> str:
    return comment.lstrip("#").lstrip(":").strip()

