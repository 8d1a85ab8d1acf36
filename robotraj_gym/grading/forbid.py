"""Run-time ``forbid``: what the kernel's watcher looks for, and checking its verdicts.

The static scan (``static.py``) stays the fast first pass and the teaching
message; this is the layer that decides. It is allow-list minded: while the
grader calls a student's function for a question with ``forbid``, *any* Python
code that runs (the student's own, numpy's, ...) is judged, and the answer
counts only when none of it is the forbidden modules' code and nothing
tampered with the watcher.

Grader side, :func:`agent_config` finds, in the grader's own process, where
each forbidden module's code lives (``importlib.util.find_spec``: a package is
its directory, a module its file; real paths) and fingerprints its code
objects: every source file is compiled here and each nested function body big
enough that honest code cannot match it by accident is hashed with the
agent's :func:`~robotraj_gym.grading._kernel_rpc.fingerprint` (bytecode,
names, local variable names, simple constants; not the name, file or line
numbers). Module bodies and comprehensions are left out. The sandbox shows the
kernel the Python installation and this package at the same absolute paths,
so the paths computed here are the kernel's paths too. The config also holds
a fresh random key for this kernel, which signs the watcher's replies.

Kernel side (``_kernel_rpc.py``, installed before any student cell) holds the
watcher itself; its docstring lists what tampering it detects and what it
knowingly does not. :func:`watch_request` adds the watch order and a fresh
challenge to a request, and :func:`check_reply` verifies the signed verdict:
a reply to a watched request that is not signed by the watcher counts as
"could not confirm", which earns no points either.
"""

from __future__ import annotations

import hashlib
import hmac
import importlib.util
import os
import secrets
import types
from collections.abc import Iterable
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

from ._kernel_rpc import canonical_request, fingerprint

__all__ = ["ForbiddenUse", "Watched", "agent_config", "check_reply", "module_code", "watch_request"]

# The agent's own source is never a forbidden "copy" of itself.
_AGENT_FILE = os.path.realpath(Path(__file__).with_name("_kernel_rpc.py"))


class ForbiddenUse(Exception):
    """A watched answer used a forbidden module (or the watch was defeated); ``args[0]`` is why."""


@dataclass
class Watched:
    """A reply to a watched request, as decoded by ``wire.decode_reply`` (not yet verified)."""

    body: str
    forbidden: str
    mac: str


def _sources(module: str) -> tuple[list[str], list[str]]:
    """(real paths that hold the module's code, its Python source files)."""
    try:
        spec = importlib.util.find_spec(module)
    except (ImportError, ValueError, AttributeError):
        spec = None
    if spec is None:
        return [], []
    paths, files = [], []
    if spec.submodule_search_locations:
        for location in spec.submodule_search_locations:
            root = os.path.realpath(location)
            paths.append(root)
            for folder, dirs, names in os.walk(root):
                dirs[:] = sorted(d for d in dirs if d != "__pycache__")
                files += [os.path.join(folder, n) for n in sorted(names) if n.endswith(".py")]
    elif spec.origin and os.path.isfile(spec.origin):
        origin = os.path.realpath(spec.origin)
        paths.append(origin)
        if origin.endswith(".py"):
            files.append(origin)
    return paths, files


def _walk(code: types.CodeType) -> Iterable[types.CodeType]:
    yield code
    for const in code.co_consts:
        if isinstance(const, types.CodeType):
            yield from _walk(const)


@cache
def module_code(module: str) -> tuple[tuple[str, ...], frozenset[str]]:
    """(paths, fingerprints) of a forbidden module, computed in this process."""
    paths, files = _sources(module)
    prints: set[str] = set()
    for path in files:
        if os.path.realpath(path) == _AGENT_FILE:
            continue
        try:
            source = Path(path).read_bytes()
            top = compile(source, path, "exec", dont_inherit=True)
        except (OSError, SyntaxError, ValueError):
            continue
        for code in _walk(top):
            if code is top:
                continue
            printed = fingerprint(code)
            if printed is not None:
                prints.add(printed)
    return tuple(paths), frozenset(prints)


def agent_config(questions) -> dict:
    """JSON-able settings for the kernel agent: forbidden modules' code, and a signing key.

    Empty when no question forbids anything (then the watcher is not armed).
    """
    modules = sorted({m for q in questions for m in (getattr(q, "forbid", ()) or ())})
    if not modules:
        return {}
    forbid = {}
    for module in modules:
        paths, prints = module_code(module)
        forbid[module] = {"paths": list(paths), "fingerprints": sorted(prints)}
    return {"forbid": forbid, "key": secrets.token_hex(32), "trusted_callers": trusted_callers(modules)}


def trusted_callers(modules: Iterable[str]) -> list[str]:
    """Folders of the forbidden modules' top-level packages: their other modules may call them.

    ``forbid`` is about the student's use: ``robotraj_gym.sim.Simulator``
    checking its servo period with ``robotraj_gym.sim.setpoints`` is not the
    student using ``setpoints``. A forbidden function entered from code in
    these folders (outside the forbidden paths) is therefore allowed; entered
    from anything else (the notebook's code, the agent, numpy calling back a
    function it was handed) it is the student's use.
    """
    folders = set()
    for module in modules:
        top = module.split(".")[0]
        paths, _ = _sources(top)
        for path in paths:
            folders.add(os.path.realpath(path))
    return sorted(folders)


def watch_request(request: dict, modules: Iterable[str]) -> dict:
    """``request`` with the order to watch ``modules`` and a fresh challenge."""
    return dict(request, watch={"modules": list(modules), "challenge": secrets.token_hex(16)})


def check_reply(reply: Any, request: dict, key_hex: str) -> str:
    """The JSON body of a verified reply to watched ``request``; :class:`ForbiddenUse` otherwise."""
    modules = ", ".join(request["watch"]["modules"])
    if not isinstance(reply, Watched):
        raise ForbiddenUse(
            f"the grader's watcher did not answer, so it cannot confirm that the answer does not use {modules}"
        )
    signed = canonical_request(request) + "\x00" + reply.body + "\x00" + reply.forbidden
    expected = hmac.new(bytes.fromhex(key_hex), signed.encode("utf-8", "surrogatepass"), hashlib.sha256).hexdigest()
    if not hmac.compare_digest(expected, reply.mac):
        raise ForbiddenUse(
            f"the reply was not signed by the grader's watcher, so it cannot confirm that the answer does not use {modules}"
        )
    if reply.forbidden:
        raise ForbiddenUse(f"this question may not use {modules}, and at run time the notebook {reply.forbidden}")
    return reply.body
