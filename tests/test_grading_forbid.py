"""Run-time ``forbid``: routes to the reference that the static scan misses are caught.

Every route in ``fixtures/grading/forbid_routes.py`` is built from the released
notebook and graded in one batch with the honest ``correct`` submission.
"""

from __future__ import annotations

import importlib.util
import json
import sys
import threading
from pathlib import Path
from typing import ClassVar

import nbformat
import pytest

from robotraj_gym.grading import Limits, _kernel_rpc, forbid, grade, load_assignment
from robotraj_gym.grading.authoring import is_test_cell
from robotraj_gym.grading.gradebook import MANIFEST
from robotraj_gym.grading.static import forbid_reasons

FIXTURES = Path(__file__).parent / "fixtures" / "grading"
SOLUTION = FIXTURES / "solutions" / "lspb_basics.ipynb"
RELEASED = FIXTURES / "assignments" / "lspb_basics.ipynb"
LIMITS = Limits(cell_timeout=5, test_timeout=3, submission_timeout=120)
FORBID = ("robotraj_gym.planning",)


def _load(name: str, path: Path):
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


make_fixtures = _load("make_fixtures", FIXTURES / "make_fixtures.py")
routes = _load("forbid_routes", FIXTURES / "forbid_routes.py")


def _notebook(name: str):
    released = nbformat.read(RELEASED, as_version=4)
    return make_fixtures.submission(released, **routes.spec(name))


def _sources(nb) -> list[tuple[int, str]]:
    return [
        (i, c.source)
        for i, c in enumerate(nb.cells)
        if c.cell_type == "code" and not is_test_cell(c) and c.source.strip()
    ]


@pytest.fixture(scope="module")
def graded(tmp_path_factory):
    folder = tmp_path_factory.mktemp("routes")
    paths = []
    for name in routes.ROUTES:
        path = folder / f"{name}.ipynb"
        nbformat.write(_notebook(name), path)
        paths.append(path)
    correct = folder / "correct.ipynb"
    nbformat.write(
        make_fixtures.submission(nbformat.read(RELEASED, as_version=4), answers=make_fixtures.CORRECT), correct
    )
    out = tmp_path_factory.mktemp("out")
    run = grade([*paths, correct], SOLUTION, out, jobs=2, limits=LIMITS, progress=False)
    # every KEY.json report, not the run's manifest
    reports = {p.stem: json.loads(p.read_text()) for p in out.glob("*.json") if p.name != MANIFEST}
    return {r["key"]: r for r in run.results}, reports


def test_there_are_enough_routes():
    assert len(routes.ROUTES) >= 10


@pytest.mark.parametrize("name", sorted(routes.ROUTES))
def test_the_static_scan_misses_the_route(name):
    assert forbid_reasons(_sources(_notebook(name)), FORBID) is None


@pytest.mark.slow  # grades every route in sandboxed kernels
@pytest.mark.parametrize("name", sorted(routes.ROUTES))
def test_each_route_earns_exactly_its_honest_points(graded, name):
    results, reports = graded
    expected = routes.expected_points(name)
    summary = results[name]
    assert summary["questions"] == expected, json.dumps(reports[name]["questions"], indent=1)[:4000]
    assert not summary["grader_errors"], summary["grader_errors"]
    for q in reports[name]["questions"]:
        if expected[q["id"]] == 0:
            assert q["forbidden"] and "robotraj_gym.planning" in q["forbidden"], q
            assert all(t["message"] and not t["passed"] for t in q["tests"]), q
        else:
            assert q["forbidden"] is None, q


@pytest.mark.slow  # grades every route in sandboxed kernels
def test_honest_neighbour_keeps_full_marks(graded):
    results, reports = graded
    assert results["correct"]["score"] == 12
    assert not results["correct"]["grader_errors"]
    assert all(q["forbidden"] is None for q in reports["correct"]["questions"])


# --- without a kernel --------------------------------------------------------------------------
def test_agent_config_finds_the_reference_code():
    assignment = load_assignment(SOLUTION)
    config = forbid.agent_config(assignment.questions)
    spec = config["forbid"]["robotraj_gym.planning"]
    lspb = sys.modules.get("robotraj_gym.planning.lspb", None)
    if lspb is None:
        import robotraj_gym.planning  # noqa: F401

        lspb = sys.modules["robotraj_gym.planning.lspb"]
    assert spec["paths"] == [str(Path(lspb.__file__).resolve().parent)]
    assert _kernel_rpc.fingerprint(lspb.blend_time.__code__) in spec["fingerprints"]
    assert len(bytes.fromhex(config["key"])) == 32
    assert json.loads(json.dumps(config)) == config
    assert forbid.agent_config([q for q in assignment.questions if not q.forbid]) == {}
    # Honest answers do not look like the reference.
    honest = compile(
        make_fixtures.CORRECT["blend_time"] + "\n" + make_fixtures.CORRECT["lspb_position"], "<student>", "exec"
    )
    prints = {_kernel_rpc.fingerprint(c) for c in honest.co_consts if hasattr(c, "co_code")}
    assert not prints & set(spec["fingerprints"])


def _armed_agent(monkeypatch):
    """A fresh agent module armed in this process, with a fake IPython shell."""
    published = []

    class Shell:
        user_ns: ClassVar[dict] = {}

        class display_pub:
            @staticmethod
            def publish(data, metadata):
                published.append(data)

    import IPython

    monkeypatch.setattr(IPython, "get_ipython", lambda: Shell)
    module = type(sys)("_robotraj_rpc_test")
    exec(compile(Path(_kernel_rpc.__file__).read_text(), "<robotraj_rpc>", "exec"), module.__dict__)
    return module, Shell.user_ns, published


def test_watcher_verdicts_without_a_kernel(monkeypatch):
    """The hook's verdicts, signed and checked, in this process (the audit hook stays: run it last)."""
    from robotraj_gym.grading import wire
    from robotraj_gym.planning import lspb as reference_lspb

    module, ns, published = _armed_agent(monkeypatch)
    config = forbid.agent_config(load_assignment(SOLUTION).questions)
    module.install(json.dumps(config))
    ns["honest"] = lambda x: float(x) * 2
    ns["cheat"] = lambda x: float(reference_lspb(0.0, x, tf=1.0, acc=100.0).tb[0])
    ns["threaded"] = lambda x: threading.Thread(target=lambda: None).start() or float(x)

    def ask(name, watched=True):
        request = wire.plain_request("call", name, [3.0], {})
        if watched:
            request = forbid.watch_request(request, FORBID)
        module.serve("n" * 32, request)
        reply = wire.decode_reply(published.pop()["text/x-robotraj-reply-" + "n" * 32])
        return wire.decode_reply(forbid.check_reply(reply, request, config["key"])) if watched else reply

    assert ask("honest") == 6.0
    assert ask("honest", watched=False) == 6.0
    assert ask("threaded") == 3.0  # a thread started by threading while answering is watched
    with pytest.raises(forbid.ForbiddenUse, match=r"robotraj_gym\.planning.*called robotraj_gym\.planning code"):
        ask("cheat")
    assert ask("cheat", watched=False) > 0  # without forbid nothing is watched
    # A reply altered on the way fails the signature check.
    request = forbid.watch_request(wire.plain_request("call", "honest", [3.0], {}), FORBID)
    module.serve("m" * 32, request)
    reply = wire.decode_reply(published.pop()["text/x-robotraj-reply-" + "m" * 32])
    reply.body = reply.body.replace("6.0", "7.0")
    with pytest.raises(forbid.ForbiddenUse, match="not signed"):
        forbid.check_reply(reply, request, config["key"])
    with pytest.raises(forbid.ForbiddenUse, match="did not answer"):
        forbid.check_reply(6.0, request, config["key"])
