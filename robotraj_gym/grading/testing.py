"""What a test cell of a solution notebook can use.

A test cell is ordinary Python that the grader runs in its own process.
Each function decorated with :func:`test` is one test; it asks for the
arguments it needs by name:

``student``
    a :class:`Student`: ``student.call("blend_time", 10, 90, 1.5, 200)``
    evaluates the student's function in their kernel and returns plain data
    (numbers, strings, lists, dicts, numpy arrays); ``student.value(name)``
    reads a variable; ``student.map(name, [args, ...])`` calls a function on
    many inputs in one round trip; ``student.figure(name, *args)`` returns
    the line data of the figure (or axes) that ``name`` returns or holds.
``rng``
    a ``numpy.random.Generator`` seeded freshly for every grading run (the
    seed is in the grading report), so inputs of hidden tests change from
    run to run.

A test passes when it returns ``None``, earns a fraction of its points when
it returns a number in [0, 1], and fails when it raises (the message of an
``AssertionError`` is what a student reads for a public test).

Run in a notebook (not by the grader), the decorator runs the test at once
against the notebook's own namespace and prints the outcome, so students can
execute the public test cells of an assignment while they work.
"""

from __future__ import annotations

import contextvars
import inspect
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

import __main__

from .. import validation
from . import _kernel_rpc, wire
from .errors import StudentError, TestBugError  # noqa: F401  (part of the tests' API)

__all__ = [
    "AxesData",
    "FigureData",
    "LineData",
    "Student",
    "StudentError",
    "TestSpec",
    "assert_close",
    "assert_equal",
    "assert_true",
    "test",
]

#: Parameters a test function may ask for.
TEST_PARAMETERS = ("student", "rng")


@dataclass
class TestSpec:
    """One test function of a question, as collected from a test cell."""

    name: str
    points: float
    func: Callable[..., Any]
    timeout: float | None = None
    doc: str = ""
    params: tuple[str, ...] = field(default_factory=tuple)


# Set by the grader while it runs a test cell; None in a notebook.
_collector: contextvars.ContextVar[list | None] = contextvars.ContextVar("robotraj_test_collector", default=None)


def test(points: float = 1, *, timeout: float | None = None, name: str | None = None):
    """Declare a test worth ``points`` (``timeout``: its wall-time limit in s)."""
    points = validation.positive("points", points, what="a test's worth")
    if timeout is not None:
        timeout = validation.positive("timeout", timeout, what="a test's wall-time limit", hint="seconds")

    def register(func: Callable[..., Any]) -> Callable[..., Any]:
        params = tuple(inspect.signature(func).parameters)
        unknown = [p for p in params if p not in TEST_PARAMETERS]
        if unknown:
            raise TypeError(f"test {func.__name__} asks for {unknown}; a test may take only {list(TEST_PARAMETERS)}")
        spec = TestSpec(name or func.__name__, float(points), func, timeout, inspect.getdoc(func) or "", params)
        collected = _collector.get()
        if collected is not None:
            collected.append(spec)
        else:
            _run_here(spec)
        return func

    return register


# --- assertions -------------------------------------------------------------------------
def _short(value: Any, limit: int = 200) -> str:
    text = np.array2string(value, threshold=8, precision=6) if isinstance(value, np.ndarray) else repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _as_number_array(value: Any, what: str) -> np.ndarray:
    if isinstance(value, (str, bytes, dict)) or value is None:
        raise AssertionError(f"{what} should be a number or an array of numbers, got {_short(value)}")
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise AssertionError(f"{what} should be a number or an array of numbers, got {_short(value)}") from None
    return arr


def assert_close(
    actual: Any, expected: Any, *, rtol: float = 1e-6, atol: float = 1e-9, what: str = "the result"
) -> None:
    """Numbers or arrays equal within ``atol + rtol * |expected|``, same shape.

    The comparison is done here, on plain data, with the grader's numpy.
    """
    a = _as_number_array(actual, what)
    e = np.asarray(expected, dtype=float)
    if a.shape != e.shape:
        if a.size == e.size == 1:
            a, e = a.reshape(()), e.reshape(())
        else:
            raise AssertionError(f"{what} has shape {a.shape}, expected shape {e.shape}")
    if not np.all(np.isfinite(a) == np.isfinite(e)):
        raise AssertionError(f"{what} is {_short(actual)}: expected finite values {_short(expected)}")
    finite = np.isfinite(e)
    err = np.abs(a[finite] - e[finite]) if e.ndim else (np.abs(a - e) if finite else np.zeros(0))
    tol = atol + rtol * np.abs(e[finite] if e.ndim else e)
    if np.any(err > tol):
        if e.ndim == 0:
            raise AssertionError(
                f"{what} is {_short(float(a))}, expected {_short(float(e))} (tolerance {float(tol):.3g})"
            )
        worst = int(np.argmax(err - tol))
        index = tuple(int(i) for i in np.argwhere(finite)[worst])
        raise AssertionError(
            f"{what} differs from the expected values at {int(np.sum(err > tol))} of {e.size} entries; "
            f"at index {index} it is {a[index]:.6g}, expected {e[index]:.6g}"
        )


def assert_equal(actual: Any, expected: Any, *, what: str = "the result") -> None:
    """Exact equality of plain data (arrays compared elementwise, shapes too)."""
    if isinstance(expected, np.ndarray) or isinstance(actual, np.ndarray):
        a, e = np.asarray(actual), np.asarray(expected)
        if a.shape != e.shape or not np.array_equal(a, e):
            raise AssertionError(f"{what} is {_short(actual)}, expected {_short(expected)}")
        return
    if type(actual) is bool or type(expected) is bool:
        ok = type(actual) is type(expected) and actual == expected
    else:
        ok = actual == expected
    if not ok:
        raise AssertionError(f"{what} is {_short(actual)}, expected {_short(expected)}")


def assert_true(condition: Any, message: str) -> None:
    """Fail with ``message`` unless ``condition`` is the boolean True."""
    if condition is not True and not (isinstance(condition, np.bool_) and bool(condition)):
        raise AssertionError(message)


# --- figure data ------------------------------------------------------------------------
@dataclass
class LineData:
    """One plotted line: its x and y data and its legend label."""

    x: np.ndarray
    y: np.ndarray
    label: str = ""


@dataclass
class AxesData:
    title: str = ""
    xlabel: str = ""
    ylabel: str = ""
    lines: list[LineData] = field(default_factory=list)


@dataclass
class FigureData:
    """The line data of a student's figure; every axes in order."""

    axes: list[AxesData] = field(default_factory=list)

    @property
    def lines(self) -> list[LineData]:
        return [line for ax in self.axes for line in ax.lines]

    @classmethod
    def from_plain(cls, data: Any) -> FigureData:
        """Build from the plain data the kernel sends; raises StudentError when malformed."""
        try:
            axes = []
            for ax in data["axes"]:
                lines = []
                for line in ax["lines"]:
                    x = np.asarray(line["x"], dtype=float).reshape(-1)
                    y = np.asarray(line["y"], dtype=float).reshape(-1)
                    lines.append(LineData(x, y, str(line.get("label", ""))))
                axes.append(
                    AxesData(str(ax.get("title", "")), str(ax.get("xlabel", "")), str(ax.get("ylabel", "")), lines)
                )
        except (KeyError, TypeError, ValueError, AttributeError) as exc:
            raise StudentError(f"the figure could not be read: {exc}") from None
        return cls(axes)


# --- the student, as seen from a test ---------------------------------------------------
class Student:
    """Requests to the student's kernel. Subclasses say where the kernel is."""

    def call(self, name: str, *args: Any, **kwargs: Any) -> Any:
        """Call the student's function ``name`` with these arguments."""
        return self._request("call", name, list(args), kwargs)

    def map(self, name: str, calls: Sequence[Sequence[Any]]) -> list[Any]:
        """Call ``name`` once per argument tuple, in one round trip."""
        return self._request("map", name, [list(args) for args in calls], {})

    def value(self, name: str) -> Any:
        """The value of the student's variable ``name``."""
        return self._request("value", name, [], {})

    def figure(self, name: str, *args: Any, **kwargs: Any) -> FigureData:
        """Line data of the figure that function ``name`` returns (or that a variable holds)."""
        return FigureData.from_plain(self._request("figure", name, list(args), kwargs))

    def _request(self, kind: str, name: str, args: list, kwargs: dict) -> Any:  # pragma: no cover - abstract
        raise NotImplementedError


class _LocalStudent(Student):
    """The notebook's own namespace, for running a public test cell by hand."""

    def __init__(self, namespace: dict):
        self.namespace = namespace

    def _request(self, kind, name, args, kwargs):
        # The same plain-data round trip as in grading, so local results match.
        request = wire.plain_request(kind, name, args, kwargs)
        reply = _kernel_rpc.answer(self.namespace, request)
        return wire.decode_reply(reply)


def _run_here(spec: TestSpec) -> None:
    kwargs: dict[str, object] = {}
    if "student" in spec.params:
        kwargs["student"] = _LocalStudent(vars(__main__))
    if "rng" in spec.params:
        kwargs["rng"] = np.random.default_rng()
    try:
        result = spec.func(**kwargs)
    except (AssertionError, StudentError) as exc:
        print(f"{spec.name}: failed ({spec.points:g} points): {exc}")
        return
    except Exception as exc:
        print(f"{spec.name}: failed ({spec.points:g} points): the test raised {type(exc).__name__}: {exc}")
        return
    if result is None:
        print(f"{spec.name}: passed ({spec.points:g} points)")
    else:
        print(f"{spec.name}: {float(result) * spec.points:g} of {spec.points:g} points")
