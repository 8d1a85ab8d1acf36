"""The grader's agent inside the student's kernel.

The grader sends this file's source to every fresh kernel before the first
student cell runs, where it becomes the module ``_robotraj_rpc``. Each
request from a test is then one tiny cell::

    import _robotraj_rpc as __robotraj_rpc__
    __robotraj_rpc__.serve("<nonce>", {"kind": "call", "name": "blend_time", ...})
    del __robotraj_rpc__

``serve`` evaluates the named function or variable on the inputs, encodes
the answer as JSON text built here from the primitive types only, and
publishes it as ``display_data`` under the mimetype
``text/x-robotraj-reply-<nonce>``, a fresh random nonce per request. The
grader reads only that, parses it as untrusted data and decides outside.

Builtins, ``numpy`` entry points and the JSON string quoting function are
bound at import, before the student's code runs: overwriting names in the
notebook or patching ``builtins``/``json``/``pickle``/``numpy`` later does
not change how answers are encoded. Nothing here is trusted by the grader;
this only keeps honest answers readable in a hostile notebook.

Run-time ``forbid`` (see also ``forbid.py``, which builds the config)
---------------------------------------------------------------------
``install(config_json)`` runs before any student cell. When the config names
forbidden modules it registers an audit hook (``sys.addaudithook``: it cannot
be removed) that owns all of the watcher's state in closures, and turns
``serve`` into a bare ``sys.audit("robotraj.serve", ...)``: the hook itself
answers every request, so replacing this module or its functions later does
not take the watcher out of the loop.

For a request carrying ``"watch": {"modules": [...], "challenge": ...}`` the
hook runs the whole answer (evaluation, encoding, error text: everything that
can run student code) under ``sys.setprofile``; every thread that ``threading`` starts
after install carries the same profile (``threading.setprofile``), so a worker
thread doing the work while the answer waits is judged too. On each Python ``call`` the code object is
judged once (verdicts cached per code object, which is kept alive so its id is
not reused): forbidden when its file lies inside a forbidden module's path, or
when its fingerprint (:func:`fingerprint`) is one of the forbidden module's, so
copies compiled from its source under another name or filename are caught too.

Tampering evidence, from the audit hook:

* while a watched request runs: ``sys.setprofile``/``sys.settrace`` not made
  by the watcher (or by ``threading`` starting a watched thread), new code
  objects (``code.__new__``, which also covers ``code.replace``), ``marshal``
  loads outside the import system, any ``ctypes`` event, ``gc`` object-graph
  walks, ``sys._current_frames``; a raw ``_thread.start_new_thread`` call;
  threads started after install that are alive and not watched at the start
  or the end (e.g. raw ``_thread`` threads, or after ``threading.setprofile``
  was changed) (CPython 3.11 has no audit event for thread creation);
* at any time after install (the notebook's cells too), the events that an
  honest notebook of this course never raises (measured: numpy, matplotlib,
  IPython and robotraj_gym imports raise none of them after start-up): code
  objects built by hand, ``marshal`` loads outside imports, ``ctypes`` symbol
  and memory access, ``gc`` object-graph walks. Any of these makes every
  watched answer of the notebook count as forbidden, with the reason.

The verdict travels back with the answer, signed with an HMAC whose key came in
the config and lives only in the hook's closure; the signature covers the
grader's request (with its fresh challenge), the answer text and the verdict,
so a reply forged or altered by the notebook fails the grader's check.

Knowingly not covered: memory-level tampering that avoids the audited entry
points, reading the key out of freed memory, code injected into the kernel's
own threads (started before install), answers precomputed with the reference
in earlier cells, and hand-edited copies of the reference (a different
fingerprint: that is transcription, left to the static scan and to people).
"""

# Annotations stay unevaluated strings: nothing here looks up a type at run time.
from __future__ import annotations

# Bound now, while builtins are still the real ones.
type = type
isinstance = isinstance
len = len
str = str
int = int
float = float
bool = bool
list = list
tuple = tuple
dict = dict
complex = complex
callable = callable
getattr = getattr
range = range
repr = repr
sorted = sorted
bytes = bytes
frozenset = frozenset
set = set
Ellipsis = Ellipsis
BaseException = BaseException
KeyboardInterrupt = KeyboardInterrupt

from _json import encode_basestring_ascii as _quote  # noqa: E402  (C function, not json.dumps)

import numpy as _np  # noqa: E402

# For the type checker only: typing is not imported in the kernel.
TYPE_CHECKING = False
if TYPE_CHECKING:
    from collections.abc import Callable
    from types import CodeType
    from typing import Protocol, TypedDict

    class _StdStreams(Protocol):
        """The part of the ``sys`` module that :func:`answer` swaps."""

        stdout: object
        stderr: object

    class _WatchState(TypedDict):
        """The watcher's mutable state (see ``_arm``)."""

        watching: bool
        agent_sets: int
        hit: str | None
        tamper: str | None
        evidence: str | None


_ndarray = _np.ndarray
_generic = _np.generic
_array = _np.array
_tolist = _np.ndarray.tolist
_item = _np.generic.item
_float_repr = float.__repr__
_int_repr = int.__repr__
_str_of = str.__str__
_list_iter = list.__iter__
_tuple_iter = tuple.__iter__
_dict_items = dict.items
_join = "".join
_mro_of = type.__dict__["__mro__"].__get__
_name_of = type.__dict__["__name__"].__get__

_MAX_DEPTH = 32
_NUMERIC_KINDS = "biufc"


class _TooLarge(Exception):
    pass


class _NotPlain(Exception):
    pass


def _is(value, cls):
    return cls in _mro_of(type(value))


def _type_name(value):
    try:
        return _name_of(type(value))
    except BaseException:
        return "object"


def _encode_float(x):
    text = _float_repr(x)
    if text in ("nan", "inf", "-inf"):
        return '{"$float":"' + text + '"}'
    return text


def _encode(value, budget, depth):
    """JSON text for ``value``; ``budget`` is a one-item list of numbers left."""
    if depth > _MAX_DEPTH:
        raise _NotPlain("the answer is nested too deeply")
    budget[0] -= 1
    if budget[0] < 0:
        raise _TooLarge()
    if value is None:
        return "null"
    if value is True:
        return "true"
    if value is False:
        return "false"
    if _is(value, _generic):
        return _encode(_item(value), budget, depth + 1)
    if _is(value, bool):
        return "true" if int.__bool__(value) else "false"
    if _is(value, int):
        return _int_repr(value)
    if _is(value, float):
        return _encode_float(value)
    if _is(value, complex):
        return '{"$complex":[' + _encode_float(value.real) + "," + _encode_float(value.imag) + "]}"
    if _is(value, str):
        return _quote(_str_of(value))
    if _is(value, _ndarray):
        kind = value.dtype.kind
        if kind not in _NUMERIC_KINDS and kind not in "OU":
            raise _NotPlain("an array of dtype " + str(value.dtype) + " is not plain data")
        if value.size > budget[0]:
            raise _TooLarge()
        shape = "[" + ",".join([_int_repr(n) for n in value.shape]) + "]"
        data = _encode(_tolist(value), budget, depth + 1)
        dtype = str(value.dtype) if kind in _NUMERIC_KINDS else "object"
        return '{"$nd":{"dtype":' + _quote(dtype) + ',"shape":' + shape + ',"data":' + data + "}}"
    if _is(value, list) or _is(value, tuple):
        items = _list_iter(value) if _is(value, list) else _tuple_iter(value)
        return "[" + ",".join([_encode(item, budget, depth + 1) for item in items]) + "]"
    if _is(value, dict):
        parts = []
        for key, item in _dict_items(value):
            if not _is(key, str):
                raise _NotPlain("dictionary keys must be strings, got a " + _type_name(key))
            parts.append(_quote(_str_of(key)) + ":" + _encode(item, budget, depth + 1))
        return '{"$dict":{' + ",".join(parts) + "}}"
    raise _NotPlain(
        "the answer contains a value of type "
        + _type_name(value)
        + ", which is not plain data (return numbers, strings, lists, dicts or numpy arrays)"
    )


def _decode(value):
    """Inputs from the grader: tagged arrays and special floats back to numpy/float."""
    if _is(value, list):
        return [_decode(v) for v in _list_iter(value)]
    if _is(value, dict):
        if "$nd" in value:
            spec = value["$nd"]
            return _array(spec["data"], dtype=spec["dtype"]).reshape(spec["shape"])
        if "$float" in value:
            return float(value["$float"])
        if "$complex" in value:
            re, im = value["$complex"]
            return complex(re, im)
        if "$tuple" in value:
            return tuple(_decode(value["$tuple"]))
        return {k: _decode(v) for k, v in _dict_items(value["$dict"])}
    return value


def _open_figures():
    """Numbers of the open pyplot figures (none when pyplot was never imported)."""
    pyplot = __import__("sys").modules.get("matplotlib.pyplot")
    return set(pyplot.get_fignums()) if pyplot is not None else set()


def _returned_none(name, drew):
    """Why a figure function that returned None earns nothing, and what to change."""
    if drew:
        hint = "it drew a figure but did not return it: end it with `return fig`"
    else:
        hint = (
            "if it calls plt.show(), that shows the figure and closes it (in Jupyter): "
            "return the figure instead (`return fig`) and let the notebook show it"
        )
    return name + " returned None, not a matplotlib Figure; " + hint


def _figure_data(value):
    """Axes and line data of a matplotlib Figure or Axes (the one a function returned or a variable holds)."""
    import matplotlib.pyplot as plt  # lazy: only figure requests need matplotlib

    if getattr(value, "get_axes", None) is not None and getattr(value, "get_lines", None) is None:
        fig, axes = value, value.get_axes()
    elif getattr(value, "get_lines", None) is not None:
        fig, axes = value.figure, [value]
    else:
        raise _NotPlain("expected a matplotlib Figure or Axes, got a value of type " + _type_name(value))
    out = []
    for ax in axes:
        lines = []
        for line in ax.get_lines():
            x = _np.asarray(line.get_xdata(), dtype=float)
            y = _np.asarray(line.get_ydata(), dtype=float)
            lines.append({"x": x, "y": y, "label": str(line.get_label())})
        out.append(
            {
                "title": str(ax.get_title()),
                "xlabel": str(ax.get_xlabel()),
                "ylabel": str(ax.get_ylabel()),
                "lines": lines,
            }
        )
    try:
        plt.close(fig)
    except BaseException:
        pass
    return {"axes": out}


_THIS_FILE = globals().get("__file__", "<robotraj_rpc>")


def _where(exc):
    """Where in the student's code the exception was raised."""
    tb = exc.__traceback__
    last = None
    while tb is not None:
        if tb.tb_frame.f_code.co_filename != _THIS_FILE:
            last = tb
        tb = tb.tb_next
    if last is None:
        return ""
    code = last.tb_frame.f_code
    return " (in " + str(code.co_name) + ", line " + _int_repr(last.tb_lineno) + ")"


def _describe(exc):
    try:
        text = str(exc)
    except BaseException:
        text = ""
    text = text if len(text) <= 300 else text[:297] + "..."
    return _type_name(exc) + (": " + text if text else "") + _where(exc)


def _lookup(namespace, name):
    if name not in namespace:
        raise _NotPlain(name + " is not defined in the notebook")
    return namespace[name]


def _evaluate(namespace, request):
    kind = request["kind"]
    target = _lookup(namespace, request["name"])
    args = _decode(request["args"])
    kwargs = _decode(request["kwargs"])
    if kind == "value":
        return target
    if kind == "figure":
        # One rule: the Figure (or an Axes of it) the function returns, or the variable holds;
        # never whatever figure happens to be current.
        if (
            callable(target)
            and getattr(target, "get_axes", None) is None
            and getattr(target, "get_lines", None) is None
        ):
            before = _open_figures()
            target = target(*args, **kwargs)
            if target is None:
                left_open = _open_figures() - before
                for number in left_open:  # not graded: do not keep them open either
                    __import__("sys").modules["matplotlib.pyplot"].close(number)
                raise _NotPlain(_returned_none(request["name"], bool(left_open)))
        elif target is None:
            raise _NotPlain(request["name"] + " is None, not a matplotlib Figure")
        return _figure_data(target)
    if not callable(target):
        raise _NotPlain(request["name"] + " is a " + _type_name(target) + ", not a function")
    if kind == "map":
        return [target(*call) for call in args]
    return target(*args, **kwargs)


class _Discard:
    """Where the student's prints go while a request is answered: nowhere.

    The grader reads only the reply, and a function that prints a lot
    (megabytes per call, times a batch of inputs) would otherwise send
    messages over the grader's size bound and lose its own answer with them.
    """

    def write(self, text):
        return len(text) if _is(text, str) else 0

    def flush(self):
        pass

    def isatty(self):
        return False


_DISCARD = _Discard()
_sys_module: _StdStreams = __import__("sys")


def answer(namespace, request):
    """The JSON reply for one request evaluated in ``namespace`` (its prints discarded)."""
    saved = _sys_module.stdout, _sys_module.stderr
    _sys_module.stdout = _sys_module.stderr = _DISCARD
    try:
        return _answer(namespace, request)
    finally:
        _sys_module.stdout, _sys_module.stderr = saved


def _answer(namespace, request):
    try:
        value = _evaluate(namespace, request)
        return '{"ok":true,"value":' + _encode(value, [int(request.get("max_items", 1000000))], 0) + "}"
    except _TooLarge:
        return '{"ok":false,"error":"the answer is too large to send back"}'
    except _NotPlain as exc:
        return '{"ok":false,"error":' + _quote(str(exc.args[0])) + "}"
    except KeyboardInterrupt:
        return '{"ok":false,"error":"interrupted: the time limit was reached"}'
    except BaseException as exc:
        return '{"ok":false,"error":' + _quote(_describe(exc)) + "}"


# Bound by install(), before any request is served.
_user_ns: dict[str, object] | None = None
_publish: Callable[..., object] | None = None

_audit = __import__("sys").audit
_MIN_CODE_BYTES = 60


def _canon(value, out):
    """Deterministic text of the grader's plain request data (exact types only)."""
    t = type(value)
    if value is None or value is True or value is False:
        out.append("n" if value is None else ("t" if value else "f"))
    elif t is int:
        out.append("i" + _int_repr(value) + ";")
    elif t is float:
        out.append("d" + _float_repr(value) + ";")
    elif t is str:
        out.append("s" + _int_repr(len(value)) + ":" + value)
    elif t is list:
        out.append("[")
        for item in _list_iter(value):
            _canon(item, out)
        out.append("]")
    elif t is dict:
        out.append("{")
        for key in sorted(value):
            _canon(key, out)
            _canon(value[key], out)
        out.append("}")
    else:
        raise _NotPlain("the request is not plain data")
    return out


def canonical_request(request):
    """What the watcher's signature covers of a request (grader and kernel compute the same)."""
    return _join(_canon(request, []))


def _const_text(value, depth=0):
    t = type(value)
    if t in (int, float, complex, str, bytes, bool) or value is None or value is Ellipsis:
        return _name_of(t) + ":" + repr(value)
    if depth < 4 and t is tuple:
        return "(" + ",".join([_const_text(v, depth + 1) for v in value]) + ")"
    if depth < 4 and t is frozenset:
        return "{" + ",".join(sorted([_const_text(v, depth + 1) for v in value])) + "}"
    return "<" + _name_of(t) + ">"


def fingerprint(code, _sha256=__import__("_hashlib").openssl_sha256):
    """Hash of a code object's behaviour, or None when too small or not a function body.

    Covers the bytecode, the global/attribute names, the local variable names
    and the simple constants; not the function's name, file or line numbers,
    so a copy compiled from the same source under another name matches.
    """
    raw = code.co_code
    name = code.co_name
    if len(raw) < _MIN_CODE_BYTES or name.startswith("<"):
        return None
    text = "\x00".join(
        [
            "|".join(code.co_names),
            "|".join(code.co_varnames),
            "|".join(code.co_freevars),
            _const_text(code.co_consts),
            _int_repr(code.co_argcount),
            _int_repr(code.co_kwonlyargcount),
        ]
    )
    return _sha256(raw + b"\x01" + text.encode("utf-8", "surrogatepass")).hexdigest()


def install(config_json="{}"):
    """Bind the kernel's namespace and display publisher (called once, at kernel start).

    ``config_json`` is the grader's settings for this kernel, as JSON text:
    ``{"forbid": {module: {"paths": [...], "fingerprints": [...]}}, "key": hex}``
    (see ``forbid.agent_config``); with forbidden modules the watcher is armed.
    """
    global _user_ns, _publish
    from IPython import get_ipython  # lazy: exists only inside a kernel

    shell = get_ipython()
    _user_ns = shell.user_ns
    _publish = shell.display_pub.publish
    import json as _json  # lazy: the notebook may patch the json module later; this reads the config now

    config = _json.loads(config_json)
    if config.get("forbid"):
        _arm(config, shell.display_pub.publish)


def _arm(config, publish):
    """Register the audit hook that answers requests and watches forbidden modules."""
    # lazy: bound as this closure's locals when armed (before any student code), out of the notebook's reach
    import _thread
    import gc as _gc
    import os.path as _osp
    import sys as _sys
    import threading as _threading
    import types as _types
    from _hashlib import hmac_digest as _hmac
    from time import monotonic, sleep

    key = bytes.fromhex(config["key"])
    modules = {}
    for module, spec in _dict_items(config["forbid"]):
        modules[str(module)] = (
            tuple([str(p) for p in spec.get("paths", [])]),
            frozenset([str(f) for f in spec.get("fingerprints", [])]),
        )
    trusted = tuple([str(p) for p in config.get("trusted_callers", [])])
    del config

    setprofile, getprofile = _sys.setprofile, _sys.getprofile
    thread_setprofile = _threading.setprofile
    current_frames, getframe = _sys._current_frames, _sys._getframe
    get_ident, start_new_thread = _thread.get_ident, _thread.start_new_thread
    realpath, sep = _osp.realpath, _osp.sep
    bootstrap_code = _threading.Thread._bootstrap_inner.__code__  # type: ignore[attr-defined]  # CPython-private, not in typeshed
    start_code = _threading.Thread.start.__code__
    coroutine_code = _types.coroutine.__code__
    importer = _sys.modules.get("_frozen_importlib_external")
    bytecode_loader = importer._compile_bytecode.__code__ if importer is not None else None
    answer_now = answer
    encode_quote = _quote
    user_ns = _user_ns
    baseline = frozenset(current_frames())  # the kernel's own threads
    del _gc

    always: tuple[str, ...] | frozenset[str]  # a tuple to build while_watching from, then a frozenset
    always = ("code.__new__", "marshal.loads", "marshal.load", "gc.get_objects", "gc.get_referrers", "gc.get_referents")
    while_watching = frozenset(always + ("sys.setprofile", "sys.settrace", "sys._current_frames"))
    always = frozenset(always)

    # All mutable state of the watcher; reachable only through the hook and profile closures.
    state: _WatchState = {"watching": False, "agent_sets": 0, "hit": None, "tamper": None, "evidence": None}
    path_verdicts: dict[str, tuple[str, bool]] = {}
    code_verdicts: dict[int, tuple[CodeType, str]] = {}  # id(code) -> (code, reason or "")
    watched_threads = set()
    touched_threads = set()
    modules_now: list[tuple[str, ...]] = [()]

    def describe_code(code, module):
        return "called " + module + " code (" + str(code.co_name) + " in " + str(code.co_filename) + ")"

    def where(filename):
        """(forbidden module the file belongs to or "", whether it is trusted package code)."""
        verdict = path_verdicts.get(filename)
        if verdict is None:
            inside, in_package = "", False
            try:
                real = realpath(filename) if filename[:1] == sep else ""
            except BaseException:
                real = ""
            if real:
                for module, (paths, _prints) in _dict_items(modules):
                    for root in paths:
                        if real == root or real.startswith(root + sep):
                            inside = module
                for root in trusted:
                    if real == root or real.startswith(root + sep):
                        in_package = True
            verdict = (inside, in_package and not inside)
            path_verdicts[filename] = verdict
        return verdict

    def entered_by_student(frame):
        """Was this forbidden frame entered from outside the forbidden modules' own packages?"""
        back = frame.f_back
        if back is None:
            return True
        caller = back.f_code
        known = code_verdicts.get(id(caller))
        if known is not None and known[1]:
            return False  # forbidden code calling itself: judged where the chain was entered
        return not where(caller.co_filename)[1]

    def judge(code):
        inside, package_code = where(code.co_filename)
        for module in modules_now[0]:
            if inside == module:
                return describe_code(code, module)
        if package_code:
            return ""  # the package's own other modules are what they are, not copies
        printed = fingerprint(code)
        if printed is not None:
            for module in modules_now[0]:
                if printed in modules[module][1]:
                    return (
                        "ran a copy of "
                        + module
                        + " code ("
                        + str(code.co_name)
                        + ", compiled as "
                        + str(code.co_filename)
                        + ")"
                    )
        return ""

    def profile(frame, event, arg):
        if event == "call":
            ident = get_ident()
            if ident not in watched_threads and ident not in touched_threads and getprofile() is profile:
                watched_threads.add(ident)  # this thread runs the watcher's profile, nothing in between
            if not state["watching"]:
                return
            code = frame.f_code
            seen = code_verdicts.get(id(code))
            if seen is None:
                seen = (code, judge(code))
                code_verdicts[id(code)] = seen
            if seen[1] and state["hit"] is None and entered_by_student(frame):
                state["hit"] = seen[1]
        elif not state["watching"]:
            return
        elif (
            event == "c_call" and arg is start_new_thread and frame.f_code is not start_code and state["tamper"] is None
        ):
            state["tamper"] = "started a thread with _thread.start_new_thread, which the grader cannot watch"

    def caller_code(depth):
        try:
            return getframe(depth).f_code
        except BaseException:
            return None

    def hook(event, args):
        if event == "robotraj.serve":
            serve_now(args)
            return
        if event in always:
            caller = caller_code(2)
            if event == "code.__new__" and caller is coroutine_code:
                return
            if event in ("marshal.loads", "marshal.load") and caller is bytecode_loader:
                return
            note(event)
        elif event[:7] == "ctypes." and event != "ctypes.dlopen":
            note(event)
        elif state["watching"] and event in while_watching:
            if event == "sys.setprofile" or event == "sys.settrace":
                if state["agent_sets"] > 0:
                    state["agent_sets"] -= 1
                    return
                ident = get_ident()
                if event == "sys.setprofile" and caller_code(2) is bootstrap_code and ident not in watched_threads:
                    return  # threading starting a thread with the watcher's profile
                touched_threads.add(ident)
                watched_threads.discard(ident)
            note(event)

    def note(event):
        what = "used " + event
        if state["watching"]:
            if state["tamper"] is None:
                state["tamper"] = what + " while answering"
        elif state["evidence"] is None:
            state["evidence"] = what + " in a cell before answering"

    def foreign_threads(me):
        alive = frozenset(current_frames())
        return [t for t in alive if t not in baseline and t != me and t not in watched_threads]

    def own_setprofile(fn):
        state["agent_sets"] += 1
        setprofile(fn)

    def serve_now(args):
        if len(args) != 2:
            return
        nonce, request = args
        if type(nonce) is not str or type(request) is not dict:
            return
        watch = request.get("watch")
        if watch is None:
            body = answer_now(user_ns, request)
            publish(data={"text/x-robotraj-reply-" + nonce: body}, metadata={})
            return
        verdict = ""
        try:
            canonical = canonical_request(request)
            wanted = tuple([m for m in watch["modules"] if m in modules])
        except BaseException:
            return
        me = get_ident()
        state["hit"] = state["tamper"] = None
        modules_now[0] = wanted
        before = foreign_threads(me)
        state["watching"] = True
        own_setprofile(profile)
        try:
            body = answer_now(user_ns, request)
        finally:
            own_setprofile(None)
            state["watching"] = False
        after = foreign_threads(me)
        waited = monotonic() + 0.25
        while after and [t for t in after if t not in before] and monotonic() < waited:
            sleep(0.002)  # a thread that threading just started has not run its first call yet
            after = foreign_threads(me)
        if state["hit"] is not None:
            verdict = state["hit"] + " while answering"
        elif state["tamper"] is not None:
            verdict = state["tamper"]
        elif state["evidence"] is not None:
            verdict = state["evidence"]
        elif before or after:
            verdict = "a thread started by the notebook was running while answering, and the grader could not watch it"
        if not wanted:
            verdict = ""
        if type(body) is not str:
            body = '{"ok":false,"error":"the agent produced no answer"}'
        signed = canonical + "\x00" + body + "\x00" + verdict
        mac = _hmac(key, signed.encode("utf-8", "surrogatepass"), "sha256").hex()
        reply = '{"watched":' + encode_quote(body) + ',"forbidden":' + encode_quote(verdict) + ',"watch":"' + mac + '"}'
        publish(data={"text/x-robotraj-reply-" + nonce: reply}, metadata={})

    # Every thread that threading starts from now on (the notebook's, the kernel's) runs the
    # profile from birth; it only judges code while a watched request is being answered.
    thread_setprofile(profile)
    hook.__cantrace__ = True  # type: ignore[attr-defined]  # a flag CPython reads: it turns profiling off inside audit hooks unless asked; the answer runs in here
    _sys.addaudithook(hook)
    globals()["serve"] = _serve_audited


def _serve_audited(nonce, request):
    _audit("robotraj.serve", nonce, request)


def serve(nonce, request):
    body = answer(_user_ns, request)
    _publish(data={"text/x-robotraj-reply-" + nonce: body}, metadata={})  # type: ignore[misc]  # None only until install(), which runs before any request
