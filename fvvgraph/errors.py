"""One exception hierarchy for fvvgraph.

Every error a user can cause is an :class:`InputError` (exit status 2 at the command line) whose
message names the file, the field, what was expected and what came, on one line::

    calibration.toml: camera 'cam07': 'matrix' must be 3x3, got 3x2

Graph failures name the node, clip or label they concern (:class:`NoPathError`).
"""

from __future__ import annotations

from collections.abc import Iterable
from os import PathLike

__all__ = [
    "EXIT_BAD_INPUT",
    "EXIT_INTERNAL",
    "EXIT_OK",
    "EXIT_REQUIREMENT",
    "FormatVersionError",
    "FvvGraphError",
    "GLUnavailableError",
    "GraphError",
    "InfeasiblePlanError",
    "InputError",
    "NoPathError",
    "input_error",
]

# The command line's exit statuses, distinct so that CI can tell a bad graph from a crash.
#: Done.
EXIT_OK = 0
#: An internal error (a bug): the traceback is printed for the report.
EXIT_INTERNAL = 1
#: Bad input: the message names the file, the field and what was expected; nothing is written.
EXIT_BAD_INPUT = 2
#: A ``--require`` gate (``fvvgraph quality``) failed on a graph that was read correctly.
EXIT_REQUIREMENT = 3


class FvvGraphError(Exception):
    """Base class of every error fvvgraph raises on purpose."""


class InputError(FvvGraphError, ValueError):
    """Bad input: a file, a field or a parameter is not what was expected (CLI exit status 2)."""


class FormatVersionError(InputError):
    """A file's ``format`` or ``version`` is not one this fvvgraph can read."""


class GraphError(FvvGraphError):
    """A motion graph cannot do what was asked (no playable component, unknown node …)."""


class NoPathError(GraphError):
    """No path leads from a node to the requested label or node."""


class InfeasiblePlanError(InputError):
    """No reconstruction plan meets the constraints; the message names the constraint and what
    would make it feasible (CLI exit status 2, nothing written)."""


class GLUnavailableError(FvvGraphError):
    """No OpenGL driver or display could be opened (CLI exit status 2 with a hint)."""


def input_error(
    source: str | PathLike[str] | None,
    message: str,
    *,
    field: str | Iterable[str] | None = None,
) -> InputError:
    """Build an :class:`InputError` of the form ``"<source>: <field>: <message>"``.

    ``field`` may be a sequence (``("camera 'cam07'", "'matrix'")``) naming the path down to the
    offending value. Returned, not raised, so call sites read ``raise input_error(...)``.
    """
    parts: list[str] = []
    if source is not None and str(source):
        parts.append(str(source))
    if field is not None:
        parts.extend([field] if isinstance(field, str) else list(field))
    parts.append(message)
    return InputError(": ".join(parts))
