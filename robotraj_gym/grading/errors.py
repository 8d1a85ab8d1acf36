"""The grader's own exceptions, shared by the tests' API (``testing``) and the wire format (``wire``)."""

from __future__ import annotations


class StudentError(Exception):
    """The student's kernel could not answer a request (missing name, an
    exception in their code, a time limit, a crash, or an answer that is not
    plain data). The test that made the request fails with this message."""


class TestBugError(Exception):
    """A test asked for something the grader cannot send (e.g. an input that
    is not plain data): the instructor's mistake, reported as a grader error,
    never as the student's."""

    __test__ = False  # not a pytest test class, despite the name
