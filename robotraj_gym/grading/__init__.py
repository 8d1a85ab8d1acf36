"""Course kit: author solution notebooks, release student versions, check and grade.

Tests run in the grader's process; the student's kernel only evaluates named
functions or variables on inputs the grader sends and returns plain data.
See ``docs/instructor-guide.md``. Importing this package is cheap: the
notebook machinery (nbclient, nbconvert) loads only when grading starts.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

__all__ = [
    "AuthoringError",
    "GradebookError",
    "LatePolicy",
    "Limits",
    "SandboxUnavailableError",
    "check",
    "export",
    "find_solution",
    "grade",
    "load_assignment",
    "release",
    "student_notebook",
]

_LAZY = {
    "AuthoringError": "authoring",
    "load_assignment": "authoring",
    "find_solution": "authoring",
    "Limits": "kernel",
    "release": "releaser",
    "student_notebook": "releaser",
    "grade": "batch",
    "check": "batch",
    "SandboxUnavailableError": "isolation",
    "GradebookError": "gradebook",
    "LatePolicy": "gradebook",
    "export": "gradebook",
}

if TYPE_CHECKING:  # pragma: no cover
    from .authoring import AuthoringError, find_solution, load_assignment
    from .batch import check, grade
    from .gradebook import GradebookError, LatePolicy, export
    from .isolation import SandboxUnavailableError
    from .kernel import Limits
    from .releaser import release, student_notebook


def __getattr__(name: str):
    if name in _LAZY:
        return getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
