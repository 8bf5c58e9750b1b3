"""Loading YAML that users hand us (recording.yaml, robot files, sessions): safe, bounded.

One loader for every YAML input, so that each gets the same protections: the safe
loader only (no Python tags), a cap on bracket nesting (PyYAML's scanner is quadratic
in it), integers of at most :data:`MAX_INT_DIGITS` digits (Python refuses to convert
longer ones with a ValueError), optionally no aliases and a cap on the number of
values, and errors as one-line :class:`identify.errors.InputError` with the line
number, in the caller's error class. Numbers written ``1e-3`` (no dot) are numbers,
as people and YAML 1.2 mean them; YAML 1.1 would read them as text.
"""

from __future__ import annotations

import itertools
import re
from typing import Any

import yaml

from dhscope.identify.errors import InputError

MAX_YAML_FLOW_DEPTH: int = 200
"""Deepest nesting of ``[ ]`` / ``{ }`` accepted. Real files nest 2-3 levels, but
brackets are counted anywhere (also in comments and strings), hence the margin.
PyYAML's scanner is quadratic in this depth: ~3 s at 1500 levels, ~0.05 s at 200."""

MAX_INT_DIGITS: int = 100
"""Longest integer read (digits): every count, seed and joint number fits in 20; a
5000-digit integer would make Python's ``int()`` raise (and cost quadratic time)."""

_NOT_BRACKETS_RE = re.compile(r"[^\[\]{}]+")
_EXPONENT_FLOAT_RE = re.compile(r"^[-+]?[0-9][0-9_]*(?:\.[0-9_]*)?[eE][-+]?[0-9]+$")
"""``1e-3``, ``2E+1``, ``1.e5``: floats YAML 1.1 misses (its floats need a dot)."""


class SafeLoader(yaml.SafeLoader):
    """``yaml.SafeLoader`` that reads ``1e-3`` as a number and refuses huge integers."""

    def construct_yaml_int(self, node: yaml.ScalarNode) -> int:
        digits = sum(ch.isdigit() for ch in str(node.value))
        if digits > MAX_INT_DIGITS:
            raise yaml.constructor.ConstructorError(
                None,
                None,
                f"an integer of {digits} digits: at most {MAX_INT_DIGITS}",
                node.start_mark,
            )
        return super().construct_yaml_int(node)


SafeLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float", _EXPONENT_FLOAT_RE, list("-+0123456789")
)
SafeLoader.add_constructor("tag:yaml.org,2002:int", SafeLoader.construct_yaml_int)


def check_flow_depth(
    text: str, source: str, error: type[InputError] = InputError, limit: int = MAX_YAML_FLOW_DEPTH
) -> None:
    """Refuse bracket nesting deeper than ``limit`` before parsing."""
    if text.count("[") + text.count("{") <= limit:
        return
    brackets = _NOT_BRACKETS_RE.sub("", text)
    depth = max(itertools.accumulate(1 if c in "[{" else -1 for c in brackets))
    if depth > limit:
        raise error(f"[ ] and {{ }} nested {depth} deep: at most {limit}", source)


def check_nodes(
    root: yaml.Node | None, source: str, error: type[InputError], *, max_nodes: int
) -> None:
    """Refuse aliases (a node met twice) and trees of more than ``max_nodes`` nodes.

    An alias is a second reference to the same node, so a "billion laughs" file is
    small but exponential to walk: this walk visits each node once and stops at the
    first one met twice, before anything else walks the document.
    """
    seen: set[int] = set()
    stack = [root] if root is not None else []
    while stack:
        node = stack.pop()
        if id(node) in seen:
            raise error("YAML aliases (*name) are not allowed", source, node.start_mark.line + 1)
        seen.add(id(node))
        if len(seen) > max_nodes:
            raise error(f"more than {max_nodes} YAML values", source)
        if isinstance(node, yaml.MappingNode):
            stack.extend(itertools.chain.from_iterable(node.value))
        elif isinstance(node, yaml.SequenceNode):
            stack.extend(node.value)


def load_yaml_nodes(
    text: str,
    source: str,
    error: type[InputError] = InputError,
    *,
    max_depth: int = MAX_YAML_FLOW_DEPTH,
    max_nodes: int | None = None,
) -> tuple[Any, yaml.Node | None]:
    """``yaml.safe_load`` (with :class:`SafeLoader`) that also returns the node tree.

    Args:
        text: The YAML text (decoded, BOM removed).
        source: File or upload name, for messages.
        error: The :class:`InputError` subclass to raise.
        max_depth: Deepest ``[ ]`` / ``{ }`` nesting accepted.
        max_nodes: If given, aliases are refused and at most this many values read.
    """
    check_flow_depth(text, source, error, max_depth)
    loader = SafeLoader(text)
    try:
        root = loader.get_single_node()
        if max_nodes is not None:
            check_nodes(root, source, error, max_nodes=max_nodes)
        doc = loader.construct_document(root) if root is not None else None
    except InputError:
        raise
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        problem = getattr(exc, "problem", None) or str(exc)
        raise error(f"not valid YAML: {problem}", source, mark.line + 1 if mark else None) from None
    except RecursionError:
        raise error("not valid YAML: nested too deeply", source) from None
    except ValueError as exc:  # a value Python cannot convert (defence in depth)
        raise error(f"not valid YAML: {str(exc).split(':')[0]}", source) from None
    finally:
        loader.dispose()
    return doc, root


__all__ = [
    "MAX_INT_DIGITS",
    "MAX_YAML_FLOW_DEPTH",
    "SafeLoader",
    "check_flow_depth",
    "check_nodes",
    "load_yaml_nodes",
]
