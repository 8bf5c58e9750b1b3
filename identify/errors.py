"""The one error type of the library: bad input, said in one line.

Every problem a user can cause (a malformed file, too few points, degenerate
geometry, a hostile URDF) is raised as :class:`InputError`, whose ``str()`` is a
single line that names the source and the problem. The CLI prints it and exits
with status 2; the viewer shows it as a notification. Anything else that escapes
is a bug in dhscope.
"""

from __future__ import annotations


class InputError(ValueError):
    """Bad user input, reported as ``source: line N: problem``.

    Args:
        problem: What is wrong, in words a user understands.
        source: The file, upload or option the problem is in.
        line: 1-based line number inside ``source``, where it applies.
    """

    def __init__(self, problem: str, source: str | None = None, line: int | None = None):
        self.problem = problem
        self.source = source
        self.line = line
        super().__init__(self._one_line())

    def _one_line(self) -> str:
        parts = [p for p in (self.source, f"line {self.line}" if self.line else None) if p]
        text = ": ".join([*parts, self.problem])
        # One line, always: the CLI and the notifications rely on it.
        return " ".join(text.split())


class RecordingError(InputError):
    """A recording (file, folder or ``recording.yaml``) that cannot be used."""


class GeometryError(InputError):
    """Points or axes whose geometry cannot give a fit or a frame."""


class UrdfError(InputError):
    """A URDF that cannot be loaded or has no usable serial chain."""


__all__ = ["GeometryError", "InputError", "RecordingError", "UrdfError"]
