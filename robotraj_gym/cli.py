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

    def progress(name: str) -> None:
        print(f"self-testing {name} ...", file=sys.stderr, flush=True)

    try:
        status = release(
            args.solutions_dir,
            args.assignments_dir,
            check=args.check,
            self_test_solutions=args.self_test,
            seed=args.seed,
            progress=progress,
        )
    except (AuthoringError, FileNotFoundError) as exc:
        print(f"robotraj release: {exc}", file=sys.stderr)
        return 2
    for test in status.refused:
        print(f"robotraj release: not released: {test.explain()}", file=sys.stderr)
    if args.check:
        for path in status.stale:
            print(f"out of date: {path}")
        for path in status.extra:
            print(f"no solution for: {path}")
        if status.refused:
            return 2
        if status.stale or status.extra:
            print(f"run: robotraj release {args.solutions_dir} {args.assignments_dir}", file=sys.stderr)
            return 1
        print(f"{args.assignments_dir} is up to date")
        return 0
    for path in status.written:
        print(f"wrote {path}")
    if not status.written and not status.refused:
        print(f"{args.assignments_dir} is already up to date")
    for path in status.extra:
        print(f"warning: {path} has no solution notebook", file=sys.stderr)
    graded = [t for t in status.self_tests if t.max_score > 0]
    if graded and not status.refused:
        print(f"self-test: {len(graded)} solutions earn full marks against their own tests ({graded[0].isolation})")
    return 2 if status.refused else 0


def _add_release(sub) -> None:
    p = sub.add_parser(
        "release",
        help="self-test the solutions, then write student notebooks (solutions stubbed, hidden tests removed)",
    )
    p.add_argument("solutions_dir", metavar="SOLUTIONS_DIR", help="folder of solution notebooks")
    p.add_argument("assignments_dir", metavar="ASSIGNMENTS_DIR", help="folder for the student notebooks")
    p.add_argument("--check", action="store_true", help="write nothing; exit 1 when ASSIGNMENTS_DIR is out of date")
    p.add_argument(
        "--self-test",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="grade each solution against its own tests first; refuse any without full marks "
        "(default: on when writing, off with --check)",
    )
    p.add_argument("--seed", type=int, metavar="N", help="seed of the self-test's random test inputs (default: fresh)")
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


def _points(value: float) -> str:
    return f"{value:g} point" + ("" if value == 1 else "s")


def _check(args: argparse.Namespace) -> int:
    from .grading import AuthoringError, check  # lazy: nbclient and the course extra

    try:
        result = check(args.notebook, overrides=_limit_overrides(args))
    except (AuthoringError, FileNotFoundError) as exc:
        print(f"robotraj check: {exc}", file=sys.stderr)
        return 2
    for note in result.notes:
        print(f"note: {note}")
    # Cells first: a failing import in cell 2 explains the NameErrors of every test below.
    for cell in result.cells:
        print(f"cell {cell['index'] + 1} ({cell['status']}): {cell['message']}")
    failed = bool(result.notes or result.grader_errors)
    for q in result.questions:
        passed = sum(t.passed for t in q.tests)
        failed = failed or passed < len(q.tests)
        if q.manual:  # nothing to test: the instructor scores it in review
            print(f"{q.id}: written answer, graded by hand ({_points(q.max_points)})")
            continue
        if not q.tests:
            print(f"{q.id}: not checked here (hidden tests only)")
            continue
        checked = sum(t.max_points for t in q.tests)
        print(f"{q.id}: {passed}/{len(q.tests)} public tests passed, {q.points:g} / {checked:g} points")
        if q.forbidden:
            print(f"    0 points: {q.forbidden}")
        for t in q.tests:
            if not t.passed and not q.forbidden:
                print(f"    {t.name}: {t.message}")
    print(f"public tests: {result.score:g} / {result.max_score:g} points")
    for error in result.grader_errors:
        print(f"grader error (tell your instructor): {error.splitlines()[0]}", file=sys.stderr)
    print("Hidden tests also count toward your grade: passing the public tests does not mean full marks.")
    return 1 if failed else 0


def _add_check(sub) -> None:
    p = sub.add_parser(
        "check",
        help="run a notebook and its public tests the way the grader does (exit 1 when any fails)",
        description="Run your notebook in a fresh kernel and its public tests the way the grader does. "
        "Exit status: 0 when every public test passes, 1 otherwise, 2 when the notebook cannot be read.",
    )
    p.add_argument("notebook", metavar="NOTEBOOK", help="your assignment notebook")
    _add_limit_options(p)
    p.set_defaults(handler=_check)


def _late_policy(args: argparse.Namespace):
    from .grading.gradebook import LatePolicy, parse_time  # lazy: the course kit

    if args.deadline is None:
        if args.late_penalty is not None:
            raise ValueError("--late-penalty needs a --deadline")
        return None
    return LatePolicy(parse_time(args.deadline, "--deadline"), args.late_penalty or 0.0, args.late_cap)


def _grade(args: argparse.Namespace) -> int:
    from .grading import AuthoringError, SandboxUnavailableError, find_solution, grade  # lazy: the course extra

    try:
        solution = find_solution(args.assignment, args.solutions)
        extra = {"file_regex": args.file_regex} if args.file_regex else {}
        run = grade(
            args.submissions,
            solution,
            args.out,
            jobs=args.jobs,
            overrides=_limit_overrides(args),
            seed=args.seed,
            unsafe_sandbox=args.unsafe_sandbox,
            roster=args.roster,
            late=_late_policy(args),
            timestamps=args.timestamps,
            **extra,
        )
    except (AuthoringError, FileNotFoundError, SandboxUnavailableError, ValueError) as exc:
        print(f"robotraj grade: {exc}", file=sys.stderr)
        return 2
    for warning in run.warnings:
        print(f"warning: {warning}", file=sys.stderr)
    if args.unsafe_sandbox:
        print(
            "warning: graded with --unsafe-sandbox: kernels were not isolated (recorded in every report)",
            file=sys.stderr,
        )
    scores = [r["score"] for r in run.results]
    top = max((r["max_score"] for r in run.results), default=0)
    print(f"graded {len(scores)} notebooks (seed {run.seed}); mean {sum(scores) / len(scores):.2f} / {top:g}")
    print(f"wrote {Path(args.out) / 'grades.csv'} and a .json and .html per submission")
    pending = sum(r.get("grade", {}).get("pending", 0) > 0 for r in run.results)
    if pending:
        print(f"{pending} submissions have written answers to review: robotraj review {args.out} --serve")
    for error in run.grader_errors:
        print(f"grader error: {error}", file=sys.stderr)
    for wrong in run.wrong_assignment:
        print(f"error: {wrong}", file=sys.stderr)
    return 1 if run.grader_errors or run.wrong_assignment else 0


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
    p.add_argument("--roster", metavar="CSV", help="students: a CSV with student_id, name (and email, section, ...)")
    p.add_argument(
        "--file-regex",
        metavar="REGEX",
        help="finds the student of a submission: searched in its path, with a group (?P<student_id>...) "
        "(default: the file name without .ipynb)",
    )
    p.add_argument("--deadline", metavar="TIME", help="ISO 8601, e.g. 2025-03-14T23:59 (local time unless +HH:MM)")
    p.add_argument(
        "--late-penalty",
        type=float,
        metavar="F",
        help="fraction of the points earned lost per started day after --deadline (e.g. 0.1)",
    )
    p.add_argument(
        "--late-cap", type=float, default=1.0, metavar="F", help="largest fraction a late penalty takes (default 1)"
    )
    p.add_argument(
        "--timestamps",
        metavar="CSV",
        help="submission times: a CSV with submission (file name) and timestamp (default: file modification times)",
    )
    _add_limit_options(p)
    p.set_defaults(handler=_grade)


def _review(args: argparse.Namespace) -> int:
    from .grading import gradebook, review  # lazy: the course kit (Flask only with --serve)

    try:
        if args.serve:
            review.serve(args.grades_dir, port=args.port)
            return 0
        if args.submission is None or args.question is None or (args.points is None) == (not args.clear):
            print(
                "robotraj review: give --serve, or --submission, --question and --points P (or --clear)",
                file=sys.stderr,
            )
            return 2
        state = review.record(
            args.grades_dir, args.submission, args.question, None if args.clear else args.points, args.comment
        )
    except (gradebook.GradebookError, ValueError) as exc:
        print(f"robotraj review: {exc}", file=sys.stderr)
        return 2
    print(f"{state['reviewed']} of {state['total']} written answers reviewed")
    return 0


def _add_review(sub) -> None:
    p = sub.add_parser("review", help="score written answers (scriptable, or --serve a local review page)")
    p.add_argument("grades_dir", metavar="GRADES_DIR", help="the --out folder of robotraj grade")
    p.add_argument("--serve", action="store_true", help="serve the review page on 127.0.0.1")
    p.add_argument("--port", type=int, default=8765, help="port of the review page (default 8765)")
    p.add_argument("--submission", metavar="NAME", help="the submission (its name in grades.csv)")
    p.add_argument("--question", metavar="Q", help="the written question's id")
    p.add_argument("--points", type=float, metavar="P", help="its score, 0 to the question's points")
    p.add_argument("--comment", metavar="TEXT", help="a comment for the student (kept when omitted)")
    p.add_argument("--clear", action="store_true", help="remove the score (the answer is pending again)")
    p.set_defaults(handler=_review)


def _export(args: argparse.Namespace) -> int:
    from .grading import gradebook  # lazy: the course kit

    try:
        path = gradebook.export(
            args.grades_dir, args.format, args.out, title=args.title, allow_pending=args.allow_pending
        )
    except (gradebook.GradebookError, ValueError) as exc:
        print(f"robotraj export: {exc}", file=sys.stderr)
        return 2
    print(f"wrote {path}")
    return 0


def _add_export(sub) -> None:
    p = sub.add_parser("export", help="write grades as an upload file for Canvas, Moodle or a plain CSV")
    p.add_argument("grades_dir", metavar="GRADES_DIR", help="the --out folder of robotraj grade")
    p.add_argument("--format", required=True, choices=("canvas", "moodle", "csv"))
    p.add_argument("--out", metavar="FILE", help="where to write (default GRADES_DIR/export-FORMAT.csv)")
    p.add_argument("--title", help="the assignment's name in the LMS gradebook (default: the assignment's name)")
    p.add_argument(
        "--allow-pending", action="store_true", help="export even while written answers are not reviewed yet"
    )
    p.set_defaults(handler=_export)


# The demo names, known without importing the simulator (so that commands
# that must work without PyBullet, such as grading, never load it).
_DEMOS = ("example-7.1", "agent", "via-points", "cartesian-hazards", "servo-period")
# The demos that write a GIF for slides (robotraj_gym.apps.slides): the lecture widgets moved step by step.
_SLIDE_DEMOS = ("via-points", "cartesian-hazards", "servo-period")


def _demo(args: argparse.Namespace) -> int:
    from .sim import GuiUnavailableError  # lazy: PyBullet

    out = Path(args.out) if args.out else Path("figures") / f"demo-{args.name}.png"
    if args.name != "agent" and (args.model or args.episodes is not None or not args.physics):
        print(
            f"robotraj demo: --model, --episodes and --no-physics belong to the agent demo, not {args.name}",
            file=sys.stderr,
        )
        return 2
    if args.name in _SLIDE_DEMOS:
        return _slide_demo(args)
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


def _slide_demo(args: argparse.Namespace) -> int:
    if args.gui:
        print(f"robotraj demo: {args.name} writes a GIF for slides; it has no --gui", file=sys.stderr)
        return 2
    from .apps.slides import run_slide  # lazy: ipywidgets, matplotlib and, for servo-period, PyBullet

    gif = Path(args.gif) if args.gif else Path("figures") / f"demo-{args.name}.gif"
    out = Path(args.out) if args.out else Path("figures") / f"demo-{args.name}.png"
    run_slide(args.name, gif=gif, out=out)
    return 0


def _add_demo(sub) -> None:
    p = sub.add_parser("demo", help="run a demo on a simulated arm (headless; --gui opens PyBullet's window)")
    p.add_argument(
        "name",
        choices=_DEMOS,
        help="example-7.1: the chapter's example on the 2R arm; agent: a trained policy against the straight move; "
        "via-points, cartesian-hazards, servo-period: GIFs for slides (default figures/demo-NAME.gif)",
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


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a whole number, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {value}")
    return value


def _train(args: argparse.Namespace) -> int:
    from .apps.training import train  # lazy: Gymnasium, PyBullet, stable-baselines3 (the rl extra)
    from .rl import (  # lazy: Gymnasium and PyBullet
        RllibConfigError,
        RllibSettings,
        RllibUnavailable,
        TrainConfig,
        TrainSetupError,
        check_env_id,
        check_setup,
    )
    from .rl.config import HyperparameterError  # lazy: as above

    rllib_asked = args.ray_address is not None or args.env_runners is not None
    try:
        check_env_id(args.env)
        rllib = RllibSettings(args.ray_address, args.env_runners, args.hyperparams) if rllib_asked else None
        if args.engine == "rllib":
            rllib = rllib or RllibSettings(hyperparams=args.hyperparams)
        config = TrainConfig(
            env_id=args.env,
            algo=args.algo or ("ppo" if args.engine == "rllib" else "sac"),
            timesteps=args.timesteps or 0,  # 0: the hyperparameter entry's n_timesteps
            seed=args.seed,
            n_envs=args.n_envs or 0,
            conf_file=args.conf_file,
            out=args.out,
            env_kwargs=args.env_kwargs,
            physics=args.physics,
            eval_every=args.eval_every,
            eval_episodes=args.eval_episodes,
            hyperparams={} if args.engine == "rllib" else args.hyperparams,  # rllib's are RLlib's names
            progress_bar=not args.no_progress,
        )
        check_setup(config, overwrite=args.overwrite, engine=args.engine)
        result = train(config, engine=args.engine, rllib=rllib)
    except (RllibConfigError, RllibUnavailable, HyperparameterError, TrainSetupError) as exc:
        print(f"robotraj train: {exc}", file=sys.stderr)
        return 2
    print(
        f"trained {config.algo} ({args.engine}) on {config.env_id} for {config.timesteps} "
        f"{'episodes' if config.algo == 'bandit' else 'steps'} in {result.wall_seconds:.0f} s"
    )
    print(f"held-out success at the end: {100 * result.final_success:.0f}%")
    print(f"wrote {result.model_path}, {result.config_path}, {result.curve_csv}, {result.curve_png}")
    return 0


def _add_train(sub) -> None:
    p = sub.add_parser("train", help="train an agent on a RoboTraj env (stable-baselines3, or Ray RLlib)")
    p.add_argument("--env", default="RoboTraj/ViaPoint2R-v0", help="Gymnasium id (default RoboTraj/ViaPoint2R-v0)")
    p.add_argument(
        "--engine",
        choices=("sb3", "rllib"),
        default="sb3",
        help="sb3: stable-baselines3 (default); rllib: Ray RLlib, local or on a cluster (the rllib extra, docs/rllib.md)",
    )
    p.add_argument(
        "--algo",
        choices=("ppo", "sac", "td3", "bandit"),
        default=None,
        help="default sac on sb3 (the tuned one), ppo on rllib; bandit: the reward-model bandit over candidate plans",
    )
    p.add_argument(
        "--timesteps",
        type=_positive_int,
        default=None,
        help="environment steps (default: the hyperparameter file's n_timesteps, 60000 for sac)",
    )
    p.add_argument(
        "--conf-file",
        default=None,
        help="hyperparameters in the RL Zoo format (default: robotraj_gym/rl/hyperparams/<algo>.yml)",
    )
    p.add_argument("--seed", type=int, default=0)
    p.add_argument(
        "--n-envs",
        type=_positive_int,
        default=None,
        help="parallel envs (sb3: SubprocVecEnv when > 1; rllib: env runners when > 1; default: the file's, else 1)",
    )
    p.add_argument("--out", default="runs/viapoint2r", help="folder for model, config and learning curve")
    p.add_argument("--overwrite", action="store_true", help="replace the run in an --out that is not empty")
    p.add_argument("--env-kwargs", type=_json_object, default={}, help="JSON object passed to gymnasium.make")
    p.add_argument(
        "--hyperparams",
        type=_json_object,
        default={},
        help="JSON object overriding the tuned defaults (rllib: PPOConfig.training() names, and model_config)",
    )
    p.add_argument(
        "--physics",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="simulate dynamics (default: the env's own default)",
    )
    p.add_argument("--eval-every", type=int, default=5_000, help="steps between held-out evaluations (learning curve)")
    p.add_argument("--eval-episodes", type=int, default=50)
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--ray-address", help="rllib: join this Ray cluster, e.g. 10.0.0.1:6379 (default: a local Ray)")
    p.add_argument("--env-runners", type=int, help="rllib: RLlib env runners (default: --n-envs when > 1, else 0)")
    p.set_defaults(handler=_train)


def _evaluate(args: argparse.Namespace) -> int:
    from .rl import RllibUnavailable, evaluate_baseline, evaluate_model  # lazy: Gymnasium, PyBullet, the rl extra

    if (args.model is None) == (args.baseline is None):
        print("robotraj evaluate: give exactly one of --model PATH or --baseline NAME", file=sys.stderr)
        return 2
    if args.model:
        try:  # the engine (sb3 or rllib) is read from the config.json beside the model
            result = evaluate_model(
                args.model, episodes=args.episodes, seed=args.seed, env_id=args.env, env_kwargs=args.env_kwargs
            )
        except (RllibUnavailable, FileNotFoundError) as exc:
            print(f"robotraj evaluate: {exc}", file=sys.stderr)
            return 2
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
    p.add_argument(
        "--model",
        help="OUT/model.zip (sb3) or OUT/checkpoint (rllib) written by robotraj train; "
        "the config.json beside it gives the engine and the env",
    )
    p.add_argument("--baseline", choices=("straight", "random", "heuristic", "cem", "oracle"))
    p.add_argument("--env", default=None, help="Gymnasium id (default: the model's, or RoboTraj/ViaPoint2R-v0)")
    p.add_argument("--env-kwargs", type=_json_object, default=None, help="JSON object passed to gymnasium.make")
    p.add_argument("--episodes", type=int, default=100)
    p.add_argument("--seed", type=int, default=0, help="picks the held-out seeds (never used in training)")
    p.add_argument("--json", help="also write the result as JSON here")
    p.set_defaults(handler=_evaluate)


_COMMANDS = (
    _add_figure,
    _add_release,
    _add_check,
    _add_grade,
    _add_review,
    _add_export,
    _add_demo,
    _add_train,
    _add_evaluate,
)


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
