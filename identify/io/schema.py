"""Declarative schemas of the YAML files users hand us: shared pieces and one-line errors.

Robot files (:mod:`identify.robots`), ``recording.yaml`` (:mod:`identify.recording_yaml`)
and sessions (:mod:`app.sessions`) are :class:`msgspec.Struct` types with
``forbid_unknown_fields`` where typos must be caught, ``Literal[...]`` for options and
:class:`msgspec.Meta` bounds on numbers, strings and lists. :func:`convert` checks what
:func:`identify.yaml_safe.load_yaml_nodes` returned against such a type (strictly: no
text for numbers, no booleans for integers) and turns msgspec's error, e.g. ``Expected
`float` <= 1000.0 - at `$.dh[0][3]```, into one line naming the file, the field as users
see it (``dh row 1: theta``), the problem, and the line the YAML node tree gives.

Checks a bound cannot express (text without control characters, joint-type letters, a
path inside a folder) are custom types: a ``str`` subclass whose check is a function
given to :func:`convert` (msgspec calls it for that type, with the field's path).
"""

from __future__ import annotations

import math
import re
import sys
import typing
import unicodedata
from collections.abc import Callable, Mapping
from typing import Annotated, Any, Literal, TypeVar

import msgspec
import yaml
from msgspec import Meta

from dhscope.identify.errors import InputError
from dhscope.identify.io.value_bounds import MAX_ABS_ANGLE, MAX_ABS_LENGTH

T = TypeVar("T")
Path_ = tuple[str | int, ...]
"""Where a value is in a document: mapping keys and list indexes from the top."""

MAX_JOINTS: int = 64
"""Most joints in any file (serial arms have fewer than 10): bounds the work."""


Finite = Annotated[float, Meta(ge=-sys.float_info.max, le=sys.float_info.max)]
"""A finite number (NaN fails both bounds, an infinity one of them)."""

Vector3 = tuple[Finite, Finite, Finite]
"""``[x, y, z]``: three finite numbers."""

JointLetter = Annotated[
    Literal["R", "P", "r", "p"], Meta(extra={"help": "R (revolute) or P (prismatic)"})
]
"""One joint's type: R (revolute) or P (prismatic), either case."""


def bounded(lo: float, hi: float, *, integer: bool = False) -> Any:
    """A number type within ``lo..hi`` (an integer type with ``integer``)."""
    return Annotated[int if integer else float, Meta(ge=lo, le=hi)]


def positive(hi: float = sys.float_info.max) -> Any:
    """A finite number above zero (at most ``hi``)."""
    return Annotated[float, Meta(gt=0, le=hi)]


class JointTypes(str):
    """R/P per joint (``RRPR``), upper-cased, 1 to :data:`MAX_JOINTS` letters."""


class OneLine(str):
    """Text without control or format characters (names, shown to people)."""


def check_joint_types(value: object) -> JointTypes:
    """The letters upper-cased, or ValueError naming the first letter that is not R or P."""
    if not isinstance(value, str):
        raise TypeError(f"must be text like RRPR, not {kind(value)}")
    letters = value.strip().upper()
    bad = sorted(set(letters) - {"R", "P"})
    if not letters or bad:
        shown = repr(bad[0]) if bad else "nothing"
        raise ValueError(f"has unknown joint type {shown} (R revolute, P prismatic)")
    if len(letters) > MAX_JOINTS:
        raise ValueError(f"has {len(letters)} joints: at most {MAX_JOINTS}")
    return JointTypes(letters)


_LAYOUT = frozenset("\t\n\r")


def control_characters(text: str, *, layout: bool = False) -> bool:
    """True if ``text`` has control or format characters (tab, LF, CR allowed with ``layout``)."""
    return any(
        unicodedata.category(ch) in ("Cc", "Cf", "Zl", "Zp") and not (layout and ch in _LAYOUT)
        for ch in text
    )


def check_one_line(value: object) -> OneLine:
    if not isinstance(value, str):
        raise TypeError(f"must be text, not {kind(value)}")
    if control_characters(value):
        raise ValueError("must not hold control characters")
    return OneLine(value)


BASE_HOOKS: dict[type, Callable[[Any], Any]] = {
    JointTypes: check_joint_types,
    OneLine: check_one_line,
}
"""The checks of this module's custom types, for :func:`convert`'s ``hooks``."""


# --------------------------------------------------------------------------- conversion


def convert(
    obj: object,
    type_: type[T],
    source: str,
    *,
    root: yaml.Node | None = None,
    name: Callable[[Path_], str] | None = None,
    subject: str = "the file",
    hooks: Mapping[type, Callable[[Any], Any]] | None = None,
    error: type[InputError] = InputError,
) -> T:
    """``msgspec.convert(obj, type_, strict=True)``, its error as one :class:`InputError` line.

    Args:
        obj: What the YAML loader returned.
        type_: The schema.
        source: The file, for messages.
        root: The YAML node tree (for line numbers), if known.
        name: How users call the field at a path (default ``a.b[0].c``).
        subject: What the whole document is called (``a robot file``).
        hooks: Checks of custom types: type -> function(value) returning an instance
            of the type or raising ValueError / TypeError with the problem.
        error: The :class:`InputError` subclass to raise.
    """
    checks = {**BASE_HOOKS, **(hooks or {})}

    def dec_hook(tp: type, value: Any) -> Any:
        if tp in checks:
            return checks[tp](value)
        raise NotImplementedError(tp)

    try:
        return msgspec.convert(obj, type_, strict=True, dec_hook=dec_hook)
    except msgspec.ValidationError as exc:
        problem, path, at = explain(str(exc), obj, type_)
        label = (name or dotted)(path) if path else subject
        if problem.startswith(":"):  # a key problem: "joint 1: unknown key 'x'"
            text = f"{label}{problem}" if path else problem[2:]
        else:
            text = f"{label} {problem}"
        raise error(text, source, line_of(root, at)) from None


def dotted(path: Path_) -> str:
    """``a.b[0].c``: the default name of a field."""
    out = ""
    for key in path:
        out += f"[{key}]" if isinstance(key, int) else (f".{key}" if out else str(key))
    return out


_MESSAGE_RE = re.compile(r"(?P<problem>.*?)(?: - at `(?P<key>key` in `)?(?P<path>\$[^`]*)`)?")
_SEGMENT_RE = re.compile(r"\.([^.\[]+)|\[(\d+|\.\.\.)\]")
_BOUND_RE = re.compile(r"Expected `(?:float|int)` (?P<op>[<>]=?) (?P<bound>\S+)")
_LENGTH_RE = re.compile(r"Expected `(?P<what>array|str|object)` of length (?P<rule>.*?)(?:, got|$)")


def explain(message: str, obj: object, type_: Any) -> tuple[str, Path_, Path_]:
    """A msgspec error message as (problem phrase, path of the field, path of its line)."""
    match = _MESSAGE_RE.fullmatch(message)
    assert match is not None  # the pattern matches any text
    raw, is_key = match["problem"], bool(match["key"])
    path: list[str | int] = []
    node: Any = obj
    for field, index in _SEGMENT_RE.findall((match["path"] or "$")[1:]):
        if field:
            key: str | int = field
        elif index == "...":  # a mapping's value: msgspec does not say which key
            key = _failing_key(node, _type_at(type_, path))
        else:
            key = int(index)
        path.append(key)
        node = _child(node, key)
    tp = _type_at(type_, path)
    at = tuple(path)
    if is_key:
        key_type = _strip(typing.get_args(_strip(tp))[0]) if typing.get_args(_strip(tp)) else str
        what = "an integer" if key_type is int else "text"
        return f": key {kind(_bad_key(node, tp))} must be {what}", at, at
    if raw.startswith("Object contains unknown field"):
        known = ", ".join(f.encode_name for f in msgspec.structs.fields(_strip(tp)))
        unknown = raw.split("`")[1]
        return f": unknown key {unknown!r} (known: {known})", at, (*at, unknown)
    if raw.startswith("Object missing required field"):
        missing = raw.split("`")[1]
        field_help = _help(_type_at(type_, [*path, missing]))
        return f": missing {missing}" + (f" ({field_help})" if field_help else ""), at, at
    return _value_problem(raw, node, tp), at, at


def _value_problem(raw: str, value: Any, tp: Any) -> str:
    help_ = _help(tp)
    wanted = f"must be {help_}" if help_ else None
    got = kind(value)
    options = ", ".join(str(v) for v in typing.get_args(_strip(tp)))
    if isinstance(value, float) and not math.isfinite(value):
        return f"must be finite, not {value}"
    bound = _BOUND_RE.match(raw)
    if bound:
        return f"= {_shown(value)} is out of range (must be {bound['op']} {bound['bound']})"
    length = _LENGTH_RE.match(raw)
    if length:
        count = len(value) if isinstance(value, list | str | dict) else got
        unit = "characters" if isinstance(value, str) else "values"
        return (wanted or f"must have {length['rule']} {unit}") + f", not {count}"
    if raw.startswith("Invalid enum value") or (
        raw.startswith("Expected `") and typing.get_origin(_strip(tp)) is Literal
    ):
        shown = _shown(value) if isinstance(value, str) else got
        return (wanted or f"must be one of {options}") + f", not {shown}"
    if raw == "Number out of range":
        return f"= {_shown(value)} is out of range"
    if raw.startswith("Expected `"):
        expected = raw.split("`")[1]
        what = {
            "float": "a number",
            "int": "an integer",
            "str": "text",
            "bool": "true or false",
            "array": "a list",
            "object": "a mapping",
        }.get(expected.split(" ")[0].split("|")[0], expected)
        return (wanted or f"must be {what}") + f", not {got}"
    return raw[0].lower() + raw[1:] if raw else "is not valid"


def kind(value: object) -> str:
    """What a value is, for messages, without echoing more than a short scalar."""
    if value is None:
        return "empty"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, dict):
        return "a mapping"
    if isinstance(value, list):
        return "a list"
    if isinstance(value, str):
        return f"text {_shown(value)}"
    if isinstance(value, int | float):
        return _shown(value)
    return f"a {type(value).__name__}"


def _shown(value: object) -> str:
    """A short repr: at most 40 characters, control characters dropped."""
    text = (
        repr(value)
        if not isinstance(value, str)
        else repr("".join(ch for ch in value if not control_characters(ch)))
    )
    return text if len(text) <= 40 else text[:36] + "...'"


def _child(node: Any, key: str | int) -> Any:
    if isinstance(node, dict):
        return node.get(key)
    if isinstance(node, list) and isinstance(key, int) and 0 <= key < len(node):
        return node[key]
    return None


def _bad_key(node: Any, tp: Any) -> Any:
    """The first key of a mapping that is not of the schema's key type."""
    if not isinstance(node, dict):
        return None
    args = typing.get_args(_strip(tp))
    key_type = args[0] if args else str
    for key in node:
        try:
            msgspec.convert(key, key_type, strict=True)
        except msgspec.ValidationError:
            return key
    return None


def _failing_key(node: Any, tp: Any) -> str | int:
    """The first key of a mapping whose value fails the schema's value type."""
    args = typing.get_args(_strip(tp))
    if isinstance(node, dict) and len(args) == 2:
        for key, value in node.items():
            try:
                msgspec.convert(value, args[1], strict=True)
            except (msgspec.ValidationError, TypeError, ValueError):
                return key
    return "..."


def _strip(tp: Any) -> Any:
    """``tp`` without ``Annotated`` and without ``None`` in a union."""
    while True:
        if typing.get_origin(tp) is Annotated:
            tp = typing.get_args(tp)[0]
            continue
        args = typing.get_args(tp)
        if args and type(None) in args and typing.get_origin(tp) is not Literal:
            rest = [a for a in args if a is not type(None)]
            if len(rest) == 1:
                tp = rest[0]
                continue
        return tp


def _help(tp: Any) -> str | None:
    """The ``extra={"help": ...}`` of an ``Annotated`` type's Meta (under an optional union)."""
    args = typing.get_args(tp)
    if typing.get_origin(tp) is not Annotated and args and type(None) in args:
        rest = [a for a in args if a is not type(None)]
        tp = rest[0] if len(rest) == 1 else tp
    metas = typing.get_args(tp)[1:] if typing.get_origin(tp) is Annotated else ()
    return next((m.extra["help"] for m in metas if isinstance(m, Meta) and m.extra), None)


def _type_at(tp: Any, path: list[str | int]) -> Any:
    """The schema type of the value at ``path``."""
    for key in path:
        tp = _strip(tp)
        if isinstance(tp, type) and issubclass(tp, msgspec.Struct):
            tp = {f.encode_name: f.type for f in msgspec.structs.fields(tp)}.get(str(key), Any)
            continue
        origin, args = typing.get_origin(tp), typing.get_args(tp)
        if origin is dict and len(args) == 2:
            tp = args[1]
        elif origin is tuple and args and args[-1] is not Ellipsis and isinstance(key, int):
            tp = args[key] if key < len(args) else Any
        elif origin in (list, tuple) and args:
            tp = args[0]
        else:
            return Any
    return tp


# --------------------------------------------------------------------------- lines


def line_of(root: yaml.Node | None, path: Path_) -> int | None:
    """1-based line of the node at ``path`` (or of the deepest node on it), None without nodes."""
    node = root
    if node is None:
        return None
    for key in path:
        child = None
        if isinstance(node, yaml.MappingNode):
            child = next(
                (
                    v
                    for k, v in node.value
                    if isinstance(k, yaml.ScalarNode) and k.value == str(key)
                ),
                None,
            )
        elif isinstance(node, yaml.SequenceNode) and isinstance(key, int):
            child = node.value[key] if 0 <= key < len(node.value) else None
        if child is None:
            break
        node = child
    return node.start_mark.line + 1


__all__ = [
    "BASE_HOOKS",
    "MAX_ABS_ANGLE",
    "MAX_ABS_LENGTH",
    "MAX_JOINTS",
    "Finite",
    "JointLetter",
    "JointTypes",
    "OneLine",
    "Vector3",
    "bounded",
    "check_joint_types",
    "check_one_line",
    "control_characters",
    "convert",
    "dotted",
    "explain",
    "kind",
    "line_of",
    "positive",
]
