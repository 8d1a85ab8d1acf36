"""The ``robotraj`` command. It only parses arguments and calls library functions.

Each subcommand is one ``_add_<name>(subparsers)`` function that declares
its arguments and sets ``handler``; ``_COMMANDS`` lists them. A handler
imports the layer it calls when it runs, so that each command loads only
what it needs (``robotraj grade`` never loads Gymnasium, PyBullet or
matplotlib; ``robotraj --help`` loads none of them).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from . import __version__


def _figure(args: argparse.Namespace) -> int:
    from .apps.figures import UnknownFigureError, list_figures, save_figure  # lazy: matplotlib, and PyBullet for 7.10

    if args.list or not args.name:
        for name, description in list_figures():
            print(f"{name:<14} {description}")
        return 0
    out = Path(args.out) if args.out else Path("figures") / f"fig-{args.name}.png"
    try:
        path = save_figure(args.name, out)
    except UnknownFigureError as exc:
        print(f"robotraj figure: {exc}", file=sys.stderr)
        return 2
    print(f"wrote {path}")
    return 0


def _add_figure(sub) -> None:
    p = sub.add_parser("figure", help="draw one of the chapter's figures to a file (headless)")
    p.add_argument("name", nargs="?", help="figure name, e.g. 7.6 or example-7.1 (see --list)")
    p.add_argument("--out", help="output path; the suffix picks the format (default figures/fig-NAME.png)")
    p.add_argument("--list", action="store_true", help="list the figures that exist")
    p.set_defaults(handler=_figure)


def _release(args: argparse.Namespace) -> int:
    from .grading import AuthoringError, release  # lazy: nbformat and the course extra

    try:
        status = release(args.solutions_dir, args.assignments_dir, check=args.check)
    except (AuthoringError, FileNotFoundError) as exc:
        print(f"robotraj release: {exc}", file=sys.stderr)
        return 2
    if args.check:
        for path in status.stale:
            print(f"out of date: {path}")
        for path in status.extra:
            print(f"no solution for: {path}")
        if status.stale or status.extra:
            print(f"run: robotraj release {args.solutions_dir} {args.assignments_dir}", file=sys.stderr)
            return 1
        print(f"{args.assignments_dir} is up to date")
        return 0
    for path in status.written:
        print(f"wrote {path}")
    if not status.written:
        print(f"{args.assignments_dir} is already up to date")
    for path in status.extra:
        print(f"warning: {path} has no solution notebook", file=sys.stderr)
    return 0


def _add_release(sub) -> None:
    p = sub.add_parser("release", help="write student notebooks (solutions stubbed, hidden tests removed)")
    p.add_argument("solutions_dir", metavar="SOLUTIONS_DIR", help="folder of solution notebooks")
    p.add_argument("assignments_dir", metavar="ASSIGNMENTS_DIR", help="folder for the student notebooks")
    p.add_argument("--check", action="store_true", help="write nothing; exit 1 when ASSIGNMENTS_DIR is out of date")
    p.set_defaults(handler=_release)


def _limit_overrides(args: argparse.Namespace) -> dict:
    given = {
        "cell_timeout": args.cell_timeout,
        "test_timeout": args.test_timeout,
        "submission_timeout": args.submission_timeout,
        "memory_mb": args.memory_mb,
    }
    return {k: v for k, v in given.items() if v is not None}


def _add_limit_options(p) -> None:
    # Defaults come from the notebook's robotraj.limits metadata, else the grader's (60 s, 10 s, 900 s, 2048 MiB).
    p.add_argument("--cell-timeout", type=float, metavar="S", help="seconds per cell")
    p.add_argument("--test-timeout", type=float, metavar="S", help="seconds per test unless the test sets its own")
    p.add_argument("--submission-timeout", type=float, metavar="S", help="seconds per notebook in all")
    p.add_argument("--memory-mb", type=int, metavar="MB", help="address-space limit of the kernel in MiB")


def _check(args: argparse.Namespace) -> int:
    from .grading import AuthoringError, check  # lazy: nbclient and the course extra

    try:
        result = check(args.notebook, overrides=_limit_overrides(args))
    except (AuthoringError, FileNotFoundError) as exc:
        print(f"robotraj check: {exc}", file=sys.stderr)
        return 2
    for note in result.notes + [c["message"] for c in result.cells if c["status"] in ("timeout", "crashed")]:
        print(f"note: {note}")
    for q in result.questions:
        passed = sum(t.passed for t in q.tests)
        print(
            f"{q.id}: {passed}/{len(q.tests)} public tests passed ({q.points:g} of {sum(t.max_points for t in q.tests):g} points checked here)"
        )
        if q.forbidden:
            print(f"    0 points: {q.forbidden}")
        for t in q.tests:
            if not t.passed and not q.forbidden:
                print(f"    {t.name}: {t.message}")
    print(f"public tests: {result.score:g} / {result.max_score:g} points")
    print("Hidden tests also count toward your grade: passing the public tests does not mean full marks.")
    return 0


def _add_check(sub) -> None:
    p = sub.add_parser("check", help="run a notebook and its public tests the way the grader does")
    p.add_argument("notebook", metavar="NOTEBOOK", help="your assignment notebook")
    _add_limit_options(p)
    p.set_defaults(handler=_check)


def _grade(args: argparse.Namespace) -> int:
    from .grading import AuthoringError, SandboxUnavailableError, find_solution, grade  # lazy: the course extra

    try:
        solution = find_solution(args.assignment, args.solutions)
        run = grade(
            args.submissions,
            solution,
            args.out,
            jobs=args.jobs,
            overrides=_limit_overrides(args),
            seed=args.seed,
            unsafe_sandbox=args.unsafe_sandbox,
        )
    except (AuthoringError, FileNotFoundError, SandboxUnavailableError) as exc:
        print(f"robotraj grade: {exc}", file=sys.stderr)
        return 2
    if args.unsafe_sandbox:
        print(
            "warning: graded with --unsafe-sandbox: kernels were not isolated (recorded in every report)",
            file=sys.stderr,
        )
    scores = [r["score"] for r in run.results]
    top = max((r["max_score"] for r in run.results), default=0)
    print(f"graded {len(scores)} notebooks (seed {run.seed}); mean {sum(scores) / len(scores):.2f} / {top:g}")
    print(f"wrote {Path(args.out) / 'grades.csv'} and a .json and .html per submission")
    for error in run.grader_errors:
        print(f"grader error: {error}", file=sys.stderr)
    return 1 if run.grader_errors else 0


def _add_grade(sub) -> None:
    p = sub.add_parser("grade", help="grade submitted notebooks into grades.csv, JSON reports and HTML feedback")
    p.add_argument("submissions", nargs="+", metavar="SUBMISSIONS", help="notebooks, or folders searched for *.ipynb")
    p.add_argument(
        "--assignment",
        required=True,
        metavar="NAME",
        help="solution notebook stem (SOLUTIONS/NAME.ipynb) or a path to it",
    )
    p.add_argument(
        "--solutions", default="solutions", metavar="DIR", help="folder of solution notebooks (default ./solutions)"
    )
    p.add_argument("--out", required=True, metavar="DIR", help="folder for grades.csv and the per-submission reports")
    p.add_argument("--jobs", type=int, default=1, metavar="N", help="notebooks graded in parallel (default 1)")
    p.add_argument(
        "--seed",
        type=int,
        metavar="N",
        help="seed of the tests' random inputs (default: fresh each run, recorded in the reports)",
    )
    p.add_argument(
        "--unsafe-sandbox",
        action="store_true",
        help="grade even where bubblewrap cannot isolate the kernels (weaker local sandbox; recorded in every report)",
    )
    _add_limit_options(p)
    p.set_defaults(handler=_grade)


# The demo names, known without importing the simulator (so that commands
# that must work without PyBullet, such as grading, never load it).
_DEMOS = ("example-7.1", "agent")


def _demo(args: argparse.Namespace) -> int:
    from .sim import GuiUnavailableError  # lazy: PyBullet

    out = Path(args.out) if args.out else Path("figures") / f"demo-{args.name}.png"
    if args.name != "agent" and (args.model or args.episodes is not None or not args.physics):
        print(
            f"robotraj demo: --model, --episodes and --no-physics belong to the agent demo, not {args.name}",
            file=sys.stderr,
        )
        return 2
    try:
        if args.name == "agent":
            if not args.model:
                print("robotraj demo agent: give --model PATH (a model.zip written by robotraj train)", file=sys.stderr)
                return 2
            if not Path(args.model).is_file():
                print(f"robotraj demo agent: no model at {args.model}", file=sys.stderr)
                return 2
            from .apps.agent_demo import agent_demo  # lazy: stable-baselines3 (the rl extra) and matplotlib

            agent_demo(
                args.model,
                out=out,
                gif=args.gif,
                gui=args.gui,
                episodes=args.episodes or 3,
                seed=args.seed,
                physics=args.physics,
            )
        else:
            from .apps.sim_demo import run_demo  # lazy: matplotlib

            run_demo(args.name, out=out, gif=args.gif, gui=args.gui)
    except GuiUnavailableError as exc:
        print(f"robotraj demo: {exc}", file=sys.stderr)
        return 2
    return 0


def _add_demo(sub) -> None:
    p = sub.add_parser("demo", help="run a demo on a simulated arm (headless; --gui opens PyBullet's window)")
    p.add_argument(
        "name",
        choices=_DEMOS,
        help="example-7.1: the chapter's example on the 2R arm; agent: a trained policy against the straight move",
    )
    p.add_argument("--out", help="figure to write (default figures/demo-NAME.png)")
    p.add_argument("--gif", help="also write a GIF of the run(s) to this path")
    p.add_argument("--gui", action="store_true", help="also show the run in PyBullet's window (needs a display)")
    p.add_argument("--model", help="agent: a model.zip written by robotraj train")
    p.add_argument("--episodes", type=int, default=None, help="agent: how many held-out episodes (default 3)")
    p.add_argument("--seed", type=int, default=0, help="agent: picks the held-out seeds, as robotraj evaluate --seed")
    p.add_argument(
        "--physics",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="agent: execute with dynamics (default) or ideal tracking",
    )
    p.set_defaults(handler=_demo)


def _json_object(text: str) -> dict:
    try:
        value = json.loads(text)
    except json.JSONDecodeError as exc:
        raise argparse.ArgumentTypeError(f"not valid JSON: {exc}") from None
    if not isinstance(value, dict):
        raise argparse.ArgumentTypeError("must be a JSON object, e.g. '{\"n_vias\": 2}'")
    return value


def _train(args: argparse.Namespace) -> int:
    from .apps.training import train  # lazy: Gymnasium, PyBullet, stable-baselines3 (the rl extra)
    from .rl import TrainConfig  # lazy: Gymnasium and PyBullet

    config = TrainConfig(
        env_id=args.env,
        algo=args.algo,
        timesteps=args.timesteps,
        seed=args.seed,
        n_envs=args.n_envs,
        out=args.out,
        env_kwargs=args.env_kwargs,
        physics=args.physics,
        eval_every=args.eval_every,
        eval_episodes=args.eval_episodes,
        hyperparams=args.hyperparams,
        progress_bar=not args.no_progress,
    )
    result = train(config)
    print(f"trained {config.algo} on {config.env_id} for {config.timesteps} steps in {result.wall_seconds:.0f} s")
    print(f"held-out success at the end: {100 * result.final_success:.0f}%")
    print(f"wrote {result.model_path}, {result.config_path}, {result.curve_csv}, {result.curve_png}")
    return 0


def _add_train(sub) -> None:
    p = sub.add_parser("train", help="train a stable-baselines3 agent on a RoboTraj env")
    p.add_argument("--env", default="RoboTraj/ViaPoint2R-v0", help="Gymnasium id (default RoboTraj/ViaPoint2R-v0)")
    p.add_argument("--algo", choices=("ppo", "sac", "td3"), default="sac", help="default sac (the tuned one)")
    p.add_argument("--timesteps", type=int, default=60_000, help="environment steps (default 60000)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--n-envs", type=int, default=1, help="parallel envs (SubprocVecEnv when > 1; default 1)")
    p.add_argument("--out", default="runs/viapoint2r", help="folder for model, config and learning curve")
    p.add_argument("--env-kwargs", type=_json_object, default={}, help="JSON object passed to gymnasium.make")
    p.add_argument("--hyperparams", type=_json_object, default={}, help="JSON object overriding the tuned defaults")
    p.add_argument(
        "--physics",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="simulate dynamics (default: the env's own default)",
    )
    p.add_argument("--eval-every", type=int, default=5_000, help="steps between held-out evaluations (learning curve)")
    p.add_argument("--eval-episodes", type=int, default=50)
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(handler=_train)


def _evaluate(args: argparse.Namespace) -> int:
    from .rl import evaluate_baseline, evaluate_model  # lazy: Gymnasium, PyBullet, stable-baselines3

    if (args.model is None) == (args.baseline is None):
        print("robotraj evaluate: give exactly one of --model PATH or --baseline NAME", file=sys.stderr)
        return 2
    if args.model:
        result = evaluate_model(
            args.model, episodes=args.episodes, seed=args.seed, env_id=args.env, env_kwargs=args.env_kwargs
        )
    else:
        result = evaluate_baseline(
            args.baseline,
            env_id=args.env or "RoboTraj/ViaPoint2R-v0",
            episodes=args.episodes,
            seed=args.seed,
            env_kwargs=args.env_kwargs,
        )
    print(result.markdown())
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(result.to_json(), indent=2))
        print(f"wrote {args.json}")
    return 0


def _add_evaluate(sub) -> None:
    p = sub.add_parser(
        "evaluate", help="success, collisions, duration, tracking error with 95%% intervals on held-out seeds"
    )
    p.add_argument("--model", help="a model.zip written by robotraj train (its config.json gives the env)")
    p.add_argument("--baseline", choices=("straight", "random", "heuristic", "cem"))
    p.add_argument("--env", default=None, help="Gymnasium id (default: the model's, or RoboTraj/ViaPoint2R-v0)")
    p.add_argument("--env-kwargs", type=_json_object, default=None, help="JSON object passed to gymnasium.make")
    p.add_argument("--episodes", type=int, default=100)
    p.add_argument("--seed", type=int, default=0, help="picks the held-out seeds (never used in training)")
    p.add_argument("--json", help="also write the result as JSON here")
    p.set_defaults(handler=_evaluate)


_COMMANDS = (_add_figure, _add_release, _add_check, _add_grade, _add_demo, _add_train, _add_evaluate)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="robotraj",
        description="Trajectory planning for robot arms: chapter figures, simulation demos, RL training, graded notebooks.",
    )
    parser.add_argument("--version", action="version", version=f"robotraj-gym {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for add in _COMMANDS:
        add(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "handler", None):
        parser.print_help()
        return 2
    return int(args.handler(args) or 0)


if __name__ == "__main__":
    sys.exit(main())
