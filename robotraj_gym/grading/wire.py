"""Plain data across the grader/kernel boundary.

Outbound (grader to kernel), test inputs become a Python literal: numbers,
strings, lists and string-keyed dicts, with numpy arrays and non-finite
floats tagged (``{"$nd": {...}}``, ``{"$float": "nan"}``). Inbound, the
kernel's reply is JSON text with the same tags; :func:`decode_reply` checks
its size and shape and rebuilds numpy arrays of numeric dtypes. Anything
else (other types, ragged arrays, unknown tags, oversized text) is refused
with :class:`StudentError`, which fails the test that asked.
"""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np

from .errors import StudentError
from .forbid import Watched

#: Longest reply the grader parses (characters of JSON text).
MAX_REPLY_CHARS = 32_000_000

_DTYPES = {
    "bool", "int8", "int16", "int32", "int64", "uint8", "uint16", "uint32", "uint64",
    "float16", "float32", "float64", "complex64", "complex128",
}  # fmt: skip


def encode_plain(value: Any) -> Any:
    """Tagged plain structure for ``value``; raises TypeError for anything else."""
    if value is None or isinstance(value, (bool, str)):
        return value
    if isinstance(value, np.ndarray):
        if value.dtype.kind not in "biufc":
            raise TypeError(f"cannot send an array of dtype {value.dtype} to the kernel")
        return {"$nd": {"dtype": str(value.dtype), "shape": list(value.shape), "data": encode_plain(value.tolist())}}
    if isinstance(value, np.generic):
        return encode_plain(value.item())
    if isinstance(value, int):
        return int(value)
    if isinstance(value, float):
        return float(value) if math.isfinite(value) else {"$float": repr(float(value))}
    if isinstance(value, complex):
        return {"$complex": [encode_plain(value.real), encode_plain(value.imag)]}
    if isinstance(value, tuple):
        return {"$tuple": [encode_plain(v) for v in value]}
    if isinstance(value, list):
        return [encode_plain(v) for v in value]
    if isinstance(value, dict):
        if not all(isinstance(k, str) for k in value):
            raise TypeError("dictionaries sent to the kernel need string keys")
        return {"$dict": {k: encode_plain(v) for k, v in value.items()}}
    raise TypeError(f"cannot send a {type(value).__name__} to the kernel: use numbers, strings, lists, dicts or arrays")


def plain_request(kind: str, name: str, args: list, kwargs: dict, max_items: int = 1_000_000) -> dict:
    if not isinstance(name, str) or not name.isidentifier():
        raise ValueError(f"a student name must be an identifier, got {name!r}")
    return {
        "kind": kind,
        "name": name,
        "args": encode_plain(list(args)),
        "kwargs": encode_plain(dict(kwargs)),
        "max_items": int(max_items),
    }


def request_code(nonce: str, request: dict) -> str:
    """The cell that asks the kernel agent for one answer."""
    return (
        "import _robotraj_rpc as __robotraj_rpc__\n"
        f"__robotraj_rpc__.serve({nonce!r}, {request!r})\n"
        "del __robotraj_rpc__\n"
    )


def reply_mimetype(nonce: str) -> str:
    return f"text/x-robotraj-reply-{nonce}"


def _refuse_constant(name: str):
    raise ValueError(f"{name} is not allowed in a reply")


def _from_tagged(value: Any) -> Any:
    if isinstance(value, list):
        return [_from_tagged(v) for v in value]
    if isinstance(value, dict):
        if len(value) != 1:
            raise ValueError("untagged object in a reply")
        ((tag, body),) = value.items()
        if tag == "$float":
            if body not in ("nan", "inf", "-inf"):
                raise ValueError("bad $float")
            return float(body)
        if tag == "$complex":
            re, im = (_from_tagged(v) for v in body)
            if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in (re, im)):
                raise ValueError("bad $complex")
            return complex(re, im)
        if tag == "$dict":
            if not isinstance(body, dict):
                raise ValueError("bad $dict")
            return {str(k): _from_tagged(v) for k, v in body.items()}
        if tag == "$nd":
            return _array_from(body)
        raise ValueError(f"unknown tag {tag!r}")
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    raise ValueError(f"unexpected {type(value).__name__}")


def _array_from(body: Any) -> Any:
    if not isinstance(body, dict) or set(body) != {"dtype", "shape", "data"}:
        raise ValueError("bad array")
    dtype, shape, data = body["dtype"], body["shape"], body["data"]
    if not isinstance(shape, list) or not all(isinstance(n, int) and not isinstance(n, bool) and n >= 0 for n in shape):
        raise ValueError("bad array shape")
    data = _from_tagged(data)
    if dtype == "object":
        return data  # an array of strings or objects arrives as nested lists
    if dtype not in _DTYPES:
        raise ValueError(f"array dtype {dtype!r} is not numeric")
    _check_numbers(data, len(shape))
    arr = np.array(data, dtype=dtype)
    if list(arr.shape) != shape:
        raise ValueError(f"array data of shape {arr.shape} does not match the declared shape {tuple(shape)}")
    return arr


def _check_numbers(data: Any, depth: int) -> None:
    if depth == 0:
        if not isinstance(data, (bool, int, float, complex)):
            raise ValueError("non-numeric entry in a numeric array")
        return
    if not isinstance(data, list):
        raise ValueError("ragged array data")
    for item in data:
        _check_numbers(item, depth - 1)


def decode_reply(text: Any, max_chars: int = MAX_REPLY_CHARS) -> Any:
    """The value in a kernel reply, or :class:`StudentError` with the reason."""
    if not isinstance(text, str):
        raise StudentError("the kernel sent a malformed answer")
    if len(text) > max_chars:
        raise StudentError(f"the answer is too large ({len(text):,} characters)")
    try:
        reply = json.loads(text, parse_constant=_refuse_constant)
    except (ValueError, RecursionError):
        raise StudentError("the kernel sent a malformed answer") from None
    if isinstance(reply, dict) and set(reply) == {"watched", "forbidden", "watch"}:
        # The kernel's forbid watcher wraps the answer with its signed verdict;
        # forbid.check_reply verifies it, then the answer is decoded like any other.
        if not all(isinstance(reply[k], str) for k in reply):
            raise StudentError("the kernel sent a malformed answer")
        return Watched(reply["watched"], reply["forbidden"], reply["watch"])
    if not isinstance(reply, dict) or not isinstance(reply.get("ok"), bool):
        raise StudentError("the kernel sent a malformed answer")
    if not reply["ok"]:
        error = reply.get("error")
        raise StudentError(error if isinstance(error, str) else "the student's code failed")
    if set(reply) != {"ok", "value"}:
        raise StudentError("the kernel sent a malformed answer")
    try:
        return _from_tagged(reply["value"])
    except (ValueError, TypeError, RecursionError, OverflowError) as exc:
        raise StudentError(f"the kernel sent a malformed answer: {exc}") from None
