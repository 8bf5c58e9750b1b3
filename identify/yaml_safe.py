"""Loading YAML that users hand us (recording.yaml, robot files): safe, bounded, with lines.

One loader for every YAML input of the library, so that each gets the same
protections: the safe loader only (no Python tags), a cap on bracket nesting
(PyYAML's scanner is quadratic in it), and errors as one-line
:class:`identify.errors.InputError` with the line number, in the caller's
error class.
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

_NOT_BRACKETS_RE = re.compile(r"[^\[\]{}]+")


def check_flow_depth(text: str, source: str, error: type[InputError] = InputError) -> None:
    """Refuse bracket nesting deeper than :data:`MAX_YAML_FLOW_DEPTH` before parsing."""
    if text.count("[") + text.count("{") <= MAX_YAML_FLOW_DEPTH:
        return
    brackets = _NOT_BRACKETS_RE.sub("", text)
    depth = max(itertools.accumulate(1 if c in "[{" else -1 for c in brackets))
    if depth > MAX_YAML_FLOW_DEPTH:
        raise error(f"[ ] and {{ }} nested {depth} deep: at most {MAX_YAML_FLOW_DEPTH}", source)


def load_yaml_nodes(
    text: str, source: str, error: type[InputError] = InputError
) -> tuple[Any, yaml.Node | None]:
    """``yaml.safe_load`` that also returns the node tree (for line numbers).

    Args:
        text: The YAML text (decoded, BOM removed).
        source: File or upload name, for messages.
        error: The :class:`InputError` subclass to raise.
    """
    check_flow_depth(text, source, error)
    loader = yaml.SafeLoader(text)
    try:
        root = loader.get_single_node()
        doc = loader.construct_document(root) if root is not None else None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        problem = getattr(exc, "problem", None) or str(exc)
        raise error(f"not valid YAML: {problem}", source, mark.line + 1 if mark else None) from None
    except RecursionError:
        raise error("not valid YAML: nested too deeply", source) from None
    finally:
        loader.dispose()
    return doc, root


__all__ = ["MAX_YAML_FLOW_DEPTH", "check_flow_depth", "load_yaml_nodes"]
