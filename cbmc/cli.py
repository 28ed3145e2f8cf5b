"""The ``cbmc`` command line."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import NoReturn

from cbmc import arguments
from cbmc.errors import CbmcError
from cbmc.learners.lstm_skill import FINISH_SHARE
from cbmc.learners.registry import (
    CAMPAIGN_LEARNERS,
    LEARNERS,
    STREAMED_CAMPAIGNS,
    STREAMED_LEARNERS,
)
from cbmc.qp.backends import DEFAULT_SOLVER
from cbmc.runner.evaluation.campaign import CONDITIONS


def _kinematic(args: argparse.Namespace) -> int:
    from cbmc.runner.kinematic import run_kinematic

    result = run_kinematic(
        solver=args.solver, seed=args.seed, duration_s=args.duration, frame_path=args.frame
    )
    return 0 if result.ok else 1


def _validate(args: argparse.Namespace) -> int:
    from cbmc.motion_frame import MotionFrameError, load_motion_frame

    status = 0
    for path in args.files:
        try:
            frame = load_motion_frame(path)
        except MotionFrameError as exc:
            for problem in exc.problems:
                print(problem, file=sys.stderr)
            status = 2
            continue
        params = frame.parameters()
        defaults = sum(1 for p in params.values() if p.learn and p.value is not None)
        print(
            f"{path}: ok: {frame.problem}, {len(frame.objects)} objects, "
            f"{len(frame.phases)} phases ({', '.join(p.name for p in frame.phases)}), "
            f"{len(params)} parameters, {len(frame.placeholders)} placeholders "
            f"({defaults} with defaults)"
        )
    return status


def _run(args: argparse.Namespace) -> int:
    import json
    import os

    if args.video:  # MuJoCo picks its OpenGL backend when first imported: headless EGL
        os.environ.setdefault("MUJOCO_GL", "egl")

    from cbmc.motion_frame import load_motion_frame
    from cbmc.motion_frame.compile import check_observed, held_height
    from cbmc.runner.episode import format_result, load_bounds, run_episode, scene_for_seed
    from cbmc.runner.held import held_container

    kind = _scene_kind(args.scene)
    cup = _container(args.container)
    frame = load_motion_frame(args.frame)
    bounds = load_bounds(args.bounds) if args.bounds else {}
    frame = frame.bind(bounds, use_defaults=True)
    config = scene_for_seed(args.seed, args.fill, kind=kind, container=cup)
    check_observed(frame, config.observed_frames)
    held_height(frame, held_container(config.cup))
    if args.record:
        from cbmc.robots.recording import EpisodeStore

        EpisodeStore(args.record)  # an existing file must be an episode store: fail now
    video = None
    if args.video:
        from cbmc.runner.video import VideoWriter

        video = VideoWriter(args.video)
    recorder = None
    if args.record:
        from cbmc.robots.recording import EpisodeRecorder

        recorder = EpisodeRecorder()
    try:
        result = run_episode(
            frame,
            config,
            solver=args.solver,
            max_time_s=args.max_time,
            on_step=video.on_step if video else None,
            recorder=recorder,
        )
    finally:
        if video is not None:
            video.close()
    if recorder is not None:
        from cbmc.runner.episode import record_episode

        name = record_episode(args.record, result, recorder, frame_path=args.frame)
        print(f"recorded episode {name!r} in {args.record}", file=sys.stderr)
    if args.json:
        print(json.dumps(result.to_dict()))
    else:
        print(format_result(result))
    return 0 if result.ok else 1


def _view(args: argparse.Namespace) -> int:
    import os

    if not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"):
        print(
            "cbmc: error: no display here (DISPLAY is not set); the interactive viewer needs "
            "one. Use `cbmc run ... --video out.mp4` for a headless video.",
            file=sys.stderr,
        )
        return 2
    import time

    import mujoco.viewer

    from cbmc.motion_frame import load_motion_frame
    from cbmc.runner.episode import format_result, run_episode, scene_for_seed

    kind = _scene_kind(args.scene)
    frame = load_motion_frame(args.frame).bind({}, use_defaults=True)
    config = scene_for_seed(args.seed, args.fill, kind=kind, container=_container(args.container))
    viewer = None

    def show(plant: object) -> None:
        nonlocal viewer
        if viewer is None:
            viewer = mujoco.viewer.launch_passive(plant.model, plant.data)
        if plant.data.time % 0.02 < plant.dt:  # ~50 Hz redraws, close to real time
            viewer.sync()
            time.sleep(0.01)

    result = run_episode(frame, config, solver=args.solver, on_step=show)
    print(format_result(result))
    return 0 if result.ok else 1


def _demos_sequences(args: argparse.Namespace) -> int:
    from cbmc.robots.recording import EpisodeStore
    from cbmc.runner.sequence_export import export_sequence_set

    if not EpisodeStore(args.file).episodes():
        raise CbmcError(f"{args.file}: holds no recorded episode")
    summary = export_sequence_set(args.file, args.out, rate_hz=args.rate)
    print(
        f"{summary['pours']} pours of {summary['episodes']} episodes -> {args.out}"
        + (f" ({len(summary['skipped'])} never tilted)" if summary["skipped"] else "")
    )
    return 0


def _demos_info(args: argparse.Namespace) -> int:
    import json

    from cbmc.learners.sequence_set import sequence_set_info

    info = sequence_set_info(args.file)
    if args.json:
        print(json.dumps(info))
    else:
        print(
            f"{args.file}: {info['episodes']} pours at {info['rate_hz']:g} Hz from "
            f"{len(info['containers'])} containers ({', '.join(info['containers'])}); "
            f"channels: {', '.join(info['channels'])}"
        )
    return 0


def _demos_features(args: argparse.Namespace) -> int:
    from cbmc.learners.features import rows_from_store, write_table
    from cbmc.motion_frame import load_motion_frame
    from cbmc.robots.recording import EpisodeStore
    from cbmc.runner.evaluation.evaluate import default_frame

    path = args.frame or default_frame()
    frame = load_motion_frame(path)
    if len(frame.phases) != 3:
        raise CbmcError(
            f"{path}: the segmentation gives 3 phases, the frame has {len(frame.phases)}"
        )
    names = [phase.name for phase in frame.phases]
    if not EpisodeStore(args.file).episodes():
        raise CbmcError(f"{args.file}: holds no recorded episode")
    count = write_table(rows_from_store(args.file, names), args.out)
    print(f"{count} episodes -> {args.out}")
    return 0


def _demos_generate(args: argparse.Namespace) -> int:
    from cbmc.runner.demonstrations import PARTICIPANTS, generate

    if args.protocol == "turntable":
        return _demos_turntable(args)
    if args.tasks is not None:
        raise CbmcError("--tasks applies to --protocol turntable only")
    if args.participants > len(PARTICIPANTS):
        raise CbmcError(
            f"--participants {args.participants}: there are {len(PARTICIPANTS)} modelled "
            "participants (use 1-6)"
        )
    count = sum(
        1
        for _ in generate(
            args.out, args.participants, args.seed, args.workers, protocol_name=args.protocol
        )
    )
    print(f"{count} demonstrations added to {args.out}")
    return 0


def _demos_turntable(args: argparse.Namespace) -> int:
    import json

    from cbmc.runner.turntable_demos import demonstration_stats, generate_turntable, read_rows

    if args.out.suffix != ".csv":
        raise CbmcError(f"--out {args.out}: the turntable protocol writes a CSV table (FILE.csv)")
    count = generate_turntable(args.out, args.tasks or 75, args.seed, args.workers)
    print(f"{count} pours -> {args.out}")
    print(json.dumps(demonstration_stats(read_rows(args.out))))
    return 0


def _demos_record(args: argparse.Namespace) -> int:
    from cbmc.robots.recording import EpisodeStore
    from cbmc.runner.teleop import record_interactive

    EpisodeStore(args.out)  # an existing file must be an episode store: fail now
    return record_interactive(args.out, args.fill, args.seed, args.participant)


def _solvers(args: argparse.Namespace) -> int:
    from cbmc.qp.backends import available_solvers

    print("\n".join(available_solvers()))
    return 0


def _containers(args: argparse.Namespace) -> int:
    from cbmc.robots.containers import table_lines

    print("\n".join(table_lines()))
    return 0


def _train(args: argparse.Namespace) -> int:
    from cbmc.runner.evaluation.evaluate import default_table, train

    learner = train(args.learner, args.table or default_table(), args.out)
    used = [r for r in learner.fit_report() if r["source"] != "interquartile"]
    print(f"{args.learner} fitted on {learner.n_samples_} demonstrations -> {args.out}")
    for row in used:
        print(f"  {row['variable']:<48} R2_adj {row['r2_adj']:.3f}  rmse {row['rmse']:.4g}")
    return 0


def _campaign_report(
    args: argparse.Namespace, table: str, failed: int, what: str, as_json: object
) -> int:
    """After a campaign: print its table; exit 1 if some of its runs failed, else print the
    JSON summary when asked (``--json``) and exit 0."""
    import json

    print((Path(args.out) / table).read_text(encoding="utf-8"))
    if failed:
        print(
            f"{failed} {what} failed; see {args.out}/errors.jsonl "
            "(they are run again when the campaign is resumed)",
            file=sys.stderr,
        )
        return 1
    if args.json:
        print(json.dumps(as_json))
    return 0


def _evaluate_drinks(args: argparse.Namespace) -> int:

    from cbmc.runner.evaluation.drinks import evaluate_drinks

    summary = evaluate_drinks(
        args.out,
        args.learner,
        sequences=25 if args.episodes is None else args.episodes,
        workers=args.workers,
        executor=args.executor,
        seed=args.seed,
        frame=args.frame,
    )
    failed = len(summary["sequences_failed"])
    return _campaign_report(args, "drinks.md", failed, "sequences", summary["headline"])


def _need_torch(what: str) -> None:
    """Torch (the ``lstm`` extra) before the work starts: exit 2 and one line without it."""
    from importlib.util import find_spec

    if find_spec("torch") is None:
        raise CbmcError(
            f"{what} trains the LSTM in torch: pip install torch==2.13.0 "
            "'cbmc-pouring[lstm]' (or -e '.[lstm]' in a clone)"
        )


def _weights(path: str | None) -> str | None:
    """``path`` if it holds LSTM weights (checked before the work starts)."""
    if path is None:
        return None
    from cbmc.learners.lstm import load_weights

    try:
        load_weights(path)
    except ValueError as exc:
        raise CbmcError(str(exc)) from None
    return path


def _evaluate_lstm(args: argparse.Namespace) -> int:
    from cbmc.runner.evaluation.pours import evaluate_lstm

    _need_torch("cbmc evaluate --learner lstm")
    summary = evaluate_lstm(
        args.out,
        pours=15 if args.episodes is None else args.episodes,
        practice=args.practice,
        round_pours=args.round_pours,
        rounds=args.rounds,
        epochs=args.epochs,
        workers=args.workers,
        seed=args.seed,
        weights=_weights(args.weights),
        frame=args.frame,
        executor=args.executor,
        surge_guard=args.surge_guard,
        stream_guard=args.stream_guard,
        finish_share=args.finish_share,
        **({} if args.gip_learning_rate is None else {"gip_learning_rate": args.gip_learning_rate}),
        calibrate_pours=args.calibrate or 0,
        grasp=args.grasp or DEFAULT_GRASP_NAME,
        novel_grasp=args.novel_grasp,
    )
    failed = summary["pours_failed_to_run"]
    return _campaign_report(args, "tables.md", failed, "pours", summary["headline"])


def _practice(args: argparse.Namespace) -> int:
    import json

    from cbmc.runner.practice import (
        FINE_TUNE_LEARNING_RATE,
        calibrate,
        gip_batch,
        gip_gradual,
        skill_options,
        write_json,
    )

    _need_torch("cbmc practice")
    container = _container(args.container)
    base = _weights(args.weights)
    options = skill_options(args.surge_guard, args.finish_share, args.stream_guard)
    rate = FINE_TUNE_LEARNING_RATE if args.learning_rate is None else args.learning_rate
    out = Path(args.out)
    pours = args.pours or (36 if args.mode == "batch" else 10)  # paper 000's
    if args.mode == "batch":
        result = gip_batch(
            base,
            container,
            pours,
            out,
            args.seed,
            args.workers,
            options=options,
            learning_rate=rate,
            grasp=args.grasp,
        )
        drawn = pours
    else:
        result = gip_gradual(
            base,
            container,
            pours,
            out,
            args.satisfactory_ml,
            args.rounds,
            args.seed,
            args.workers,
            options=options,
            learning_rate=rate,
            grasp=args.grasp,
        )
        drawn = pours * len(result["rounds"])
    if args.calibrate is not None:  # on practice contexts after every one drawn so far
        result["calibration"] = calibrate(
            result["model"],
            container,
            drawn,
            args.calibrate,
            out,
            args.seed,
            args.workers,
            options=options,
            grasp=args.grasp,
        )
    write_json(out / "practice.json", result)
    print(json.dumps(result))
    return 0


def _evaluate_svm(args: argparse.Namespace) -> int:
    from cbmc.runner.evaluation.svm import evaluate_svm

    summary = evaluate_svm(
        args.out,
        tasks=8 if args.episodes is None else args.episodes,
        tries=3 if args.tries is None else args.tries,
        workers=args.workers,
        executor=args.executor,
        seed=args.seed,
        table=args.table,
        frame=args.frame,
    )
    failed = len(summary["tasks_failed"])
    return _campaign_report(args, "svm.md", failed, "tasks", summary["headline"])


def _evaluate_qmatrix(args: argparse.Namespace) -> int:
    from cbmc.runner.evaluation.qmatrix import evaluate_qmatrix

    summary = evaluate_qmatrix(
        args.out,
        series=4 if args.episodes is None else args.episodes,
        trials=4 if args.tries is None else args.tries,
        workers=args.workers,
        executor=args.executor,
        seed=args.seed,
        frame=args.frame,
    )
    failed = len(summary["series_failed"])
    return _campaign_report(args, "qmatrix.md", failed, "series", summary["headline"])


def _evaluate(args: argparse.Namespace) -> int:
    lstm_only = (
        ("--surge-guard", args.surge_guard),
        ("--stream-guard", args.stream_guard),
        ("--finish-share", args.finish_share),
        ("--gip-learning-rate", args.gip_learning_rate),
        ("--calibrate", args.calibrate),
        ("--grasp", args.grasp),
        ("--novel-grasp", args.novel_grasp),
    )
    for flag, given in lstm_only:
        if given not in (None, False) and args.learner != "lstm":
            raise CbmcError(f"{flag} is for --learner lstm (paper 000's pours)")
    if args.learner == "lstm":
        return _evaluate_lstm(args)
    if args.learner == "svm":
        return _evaluate_svm(args)
    if args.learner == "qmatrix":
        return _evaluate_qmatrix(args)
    if args.learner in STREAMED_LEARNERS:
        return _evaluate_drinks(args)
    from cbmc.runner.evaluation.evaluate import evaluate

    if args.episodes is None:
        args.episodes = 200
    conditions = [c.strip() for c in args.conditions.split(",") if c.strip()]
    summary = evaluate(
        args.out,
        conditions,
        args.episodes,
        workers=args.workers,
        executor=args.executor,
        learner=args.learner,
        table=args.table,
        frame=args.frame,
        seed=args.seed,
        record=not args.no_record,
    )
    failed = summary["failed_episodes"]
    return _campaign_report(args, "table2.md", failed, "episodes", summary["table2"])


def _pour(args: argparse.Namespace) -> int:
    import os

    if args.video:
        os.environ.setdefault("MUJOCO_GL", "egl")
    import json

    from cbmc.runner.pour import pour

    result, text, record = pour(
        seed=args.seed,
        condition=args.condition,
        table=args.table,
        video=args.video,
        plot=args.plot,
        fill=args.fill,
        cup_xy=args.cup_at,
    )
    print(json.dumps(record) if args.json else text)
    written = [str(p) for p in (args.video, args.plot) if p and p.exists()]
    if written:
        print(f"wrote {', '.join(written)}", file=sys.stderr if args.json else sys.stdout)
    return 0 if result.ok else 1


TABLE_HELP = "feature table CSV (default: the shipped demonstrations)"
SCENE_HELP = "the scene kind: a name of cbmc.robots.scene.SCENE_KINDS, e.g. glass"


def _scene_kind(name: str) -> str:
    """``name`` if it is a scene kind; else the one-line error argparse would give. Checked
    in the command, not by the parser: the registry imports MuJoCo, which must not load before
    a command has chosen its OpenGL backend."""
    from cbmc.robots.scene import SCENE_KINDS

    if name not in SCENE_KINDS:
        kinds = ", ".join(map(repr, SCENE_KINDS))
        raise CbmcError(f"argument --scene: invalid choice: {name!r} (choose from {kinds})")
    return name


CONTAINER_HELP = "the container the arm pours from (`cbmc containers`)"
DEFAULT_GRASP_NAME = "behind"
"""``cbmc.robots.scene.DEFAULT_GRASP``, here without importing MuJoCo to parse a command line
(a test holds the two equal)."""
GRASP_HELP = (
    "where the hand holds the container from in every pour and practice: behind (default) "
    "or left (cbmc.robots.scene.GRASPS; ours, beyond paper 000)"
)
FINISH_HELP = (
    f"lstm: the skill brings the cup upright itself once its tilt back has passed this share "
    f"of its largest tilt (PouringLSTM's finish_share; default {FINISH_SHARE:g})"
)
STREAM_HELP = (
    "the LSTM's pours and practices with the stream guard (cbmc.learners.stream_guard: the "
    "tilt held where the wetted arc of the lip stays over the glass; ours, beyond paper 000)"
)


def _container(name: str) -> str:
    """``name`` if it is a container of the registry; else a one-line error."""
    from cbmc.robots.containers import CONTAINERS

    if name not in CONTAINERS:
        raise CbmcError(f"argument --container: unknown container {name!r} (see `cbmc containers`)")
    return name


class OneLineParser(argparse.ArgumentParser):
    """A parser whose usage errors are one line (``cbmc run: error: ...``), exit status 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(
        prog="cbmc", description="Constraint-based motion control learned from demonstrations."
    )
    commands = parser.add_subparsers(dest="command", required=True)
    kinematic = commands.add_parser(
        "kinematic",
        help="run the phases of pour.yaml on the kinematic Panda (no physics, no liquid)",
    )
    kinematic.add_argument(
        "--solver", default=DEFAULT_SOLVER, help="QP backend (see `cbmc solvers`)"
    )
    kinematic.add_argument(
        "--seed", type=arguments.seed, default=0, help="seed of the maker position"
    )
    kinematic.add_argument(
        "--duration", type=arguments.duration_s, default=60.0, help="time limit [s]"
    )
    kinematic.add_argument(
        "--frame", type=arguments.existing_file, help="motion-frame file (default: pour.yaml)"
    )
    kinematic.set_defaults(run=_kinematic)
    validate = commands.add_parser(
        "validate", help="check motion-frame files; one line per problem, FILE:LINE:COL"
    )
    validate.add_argument("files", nargs="+", metavar="FILE")
    validate.set_defaults(run=_validate)
    run = commands.add_parser("run", help="run one pouring episode in the MuJoCo plant")
    run.add_argument(
        "frame",
        metavar="FRAME",
        type=arguments.existing_file,
        help="motion-frame file, e.g. motionframes/pour.yaml",
    )
    run.add_argument("--fill", type=arguments.fraction, default=0.5, help="fill of the cup (0-1)")
    run.add_argument(
        "--seed", type=arguments.seed, default=0, help="seed of the cup's start position"
    )
    run.add_argument("--scene", default="pancake", help=SCENE_HELP)
    run.add_argument("--container", default="paper002-cup", help=CONTAINER_HELP)
    run.add_argument(
        "--bounds",
        type=arguments.existing_file,
        help="JSON/YAML file of parameter bounds (else the defaults)",
    )
    run.add_argument("--solver", default=DEFAULT_SOLVER)
    run.add_argument("--max-time", type=arguments.duration_s, default=60.0, help="time limit [s]")
    run.add_argument(
        "--video", type=arguments.output_file, help="write a headless MP4 of the episode"
    )
    run.add_argument("--json", action="store_true", help="print one JSON object")
    run.add_argument(
        "--record",
        metavar="FILE.h5",
        type=arguments.output_file,
        help="append the episode to this HDF5 store",
    )
    run.set_defaults(run=_run)
    view = commands.add_parser("view", help="run an episode in the interactive MuJoCo viewer")
    view.add_argument("frame", metavar="FRAME", type=arguments.existing_file)
    view.add_argument("--fill", type=arguments.fraction, default=0.5)
    view.add_argument("--seed", type=arguments.seed, default=0)
    view.add_argument("--scene", default="pancake", help=SCENE_HELP)
    view.add_argument("--container", default="paper002-cup", help=CONTAINER_HELP)
    view.add_argument("--solver", default=DEFAULT_SOLVER)
    view.set_defaults(run=_view)
    demos = commands.add_parser("demos", help="demonstrations: generate, feature tables")
    demo_commands = demos.add_subparsers(dest="demos_command", required=True)
    generate = demo_commands.add_parser(
        "generate", help="naive demonstrators run a protocol (HDF5, resumable)"
    )
    generate.add_argument(
        "--protocol",
        choices=("paper002", "glass", "drinks", "turntable"),
        default="paper002",
        help="paper002: onto the maker (6 participants x 30); glass: water into the glass on "
        "the scale from the 9 training containers, 288 pours (papers 000 and 004); drinks: "
        "paper 004's four 100 ml drinks in a row, each in a fresh glass (18 sequences); "
        "turntable: paper 003's pours onto the moving maker, failures kept with the "
        "parameter each demonstrator would change, up to 3 pours per task (a CSV table)",
    )
    generate.add_argument(
        "--tasks",
        type=arguments.count,
        default=None,
        help="turntable: how many tasks (default 75)",
    )
    generate.add_argument(
        "--participants", type=arguments.count, default=6, help="how many of the 6 (1-6)"
    )
    generate.add_argument(
        "--out", required=True, metavar="FILE.h5|FILE.csv", type=arguments.output_file
    )
    generate.add_argument("--seed", type=arguments.seed, default=0)
    generate.add_argument("--workers", type=arguments.count, default=1)
    generate.set_defaults(run=_demos_generate)
    record = demo_commands.add_parser(
        "record", help="pour by hand (keyboard) in the MuJoCo viewer and record the episode"
    )
    record.add_argument("--out", required=True, metavar="FILE.h5", type=arguments.output_file)
    record.add_argument("--fill", type=arguments.fraction, default=0.5)
    record.add_argument("--seed", type=arguments.seed, default=0)
    record.add_argument("--participant", default="human")
    record.set_defaults(run=_demos_record)
    features = demo_commands.add_parser(
        "features", help="segment recorded episodes and write the feature table (CSV)"
    )
    features.add_argument("file", metavar="FILE.h5", type=arguments.existing_file)
    features.add_argument("--out", required=True, metavar="FILE.csv", type=arguments.output_file)
    features.add_argument(
        "--frame",
        type=arguments.existing_file,
        help="motion frame whose phase names label the columns (default: pour.yaml)",
    )
    features.set_defaults(run=_demos_features)
    sequences = demo_commands.add_parser(
        "sequences", help="cut recorded glass demonstrations into the sequence data set (HDF5)"
    )
    sequences.add_argument("file", metavar="FILE.h5", type=arguments.existing_file)
    sequences.add_argument("--out", required=True, metavar="OUT.h5", type=arguments.output_file)
    sequences.add_argument(
        "--rate", type=arguments.rate_hz, default=60.0, help="samples per second (paper 000: 60)"
    )
    sequences.set_defaults(run=_demos_sequences)
    info = demo_commands.add_parser("info", help="what a sequence data set holds")
    info.add_argument("file", metavar="FILE.h5", type=arguments.existing_file)
    info.add_argument("--json", action="store_true", help="print one JSON object")
    info.set_defaults(run=_demos_info)
    train = commands.add_parser("train", help="fit a learner on a feature table (joblib)")
    train.add_argument("--learner", default="rf", choices=list(LEARNERS))
    train.add_argument("--table", type=arguments.existing_file, help=TABLE_HELP)
    train.add_argument("--out", required=True, metavar="FILE.joblib", type=arguments.output_file)
    train.set_defaults(run=_train)
    evaluate = commands.add_parser(
        "evaluate",
        help="a paper's evaluation as a resumable campaign: rf (paper 002: Table II/III, "
        "Fig. 3), phmm / hmm-gmr (paper 004: four drinks in a row into the glass), lstm "
        "(paper 000: single pours, constant-velocity baselines, GiP), svm (paper 003: SVM "
        "search and failure refinement onto the turntable, against the random forest), qmatrix "
        "(paper 001: tilt steps learned online from the scale, trials in sequence, against GP "
        "regression)",
    )
    evaluate.add_argument(
        "--learner",
        default="rf",
        choices=[*CAMPAIGN_LEARNERS, *STREAMED_CAMPAIGNS, "svm", "qmatrix"],
    )
    evaluate.add_argument(
        "--conditions",
        default="learned,fixed,monitored",
        help=f"comma-separated, of: {', '.join(CONDITIONS)}",
    )
    evaluate.add_argument(
        "--episodes",
        type=arguments.count,
        default=None,
        help="per condition (default 200); for phmm / hmm-gmr: four-drink sequences per "
        "learner (default 25), plus one on an unseen container; for lstm: pours per "
        "container and model (default 15); for svm: tasks per table speed (default 8); for "
        "qmatrix: series (contexts) per condition (default 4)",
    )
    evaluate.add_argument(
        "--tries",
        type=arguments.count,
        default=None,
        help="svm: pours per task at most, the first and the refined ones (default 3); "
        "qmatrix: trials in a row per series (default 4)",
    )
    evaluate.add_argument(
        "--practice",
        type=arguments.count,
        default=36,
        help="lstm: batch GiP practice pours (paper: 36)",
    )
    evaluate.add_argument(
        "--round-pours", type=arguments.count, default=10, help="lstm: gradual GiP per round"
    )
    evaluate.add_argument(
        "--rounds", type=arguments.count, default=3, help="lstm: gradual GiP fine-tunings"
    )
    evaluate.add_argument(
        "--epochs", type=arguments.count, default=150, help="lstm: M0's training epochs"
    )
    evaluate.add_argument(
        "--weights", type=arguments.existing_file, help="lstm: M0 weights (default: trained)"
    )
    evaluate.add_argument(
        "--surge-guard",
        action="store_true",
        help="lstm: the LSTM's pours and practices with the surge guard "
        "(cbmc.learners.surge_guard; ours, beyond paper 000; the baselines stay without it)",
    )
    evaluate.add_argument("--stream-guard", action="store_true", help="lstm: " + STREAM_HELP)
    evaluate.add_argument("--finish-share", type=arguments.share, help=FINISH_HELP)
    evaluate.add_argument(
        "--gip-learning-rate",
        type=arguments.learning_rate,
        help="lstm: every GiP fine-tuning's learning rate (default: paper 000's, 1e-4)",
    )
    evaluate.add_argument(
        "--calibrate",
        type=arguments.count,
        metavar="N",
        help="lstm: each batch GiP's model calibrated on N more practices, and Table III's "
        "after-GiP pours with it (cbmc practice --calibrate; ours, beyond paper 000)",
    )
    evaluate.add_argument("--grasp", type=arguments.grasp, help="lstm: " + GRASP_HELP)
    evaluate.add_argument(
        "--novel-grasp",
        type=arguments.grasp,
        help="lstm: the novel containers' grasp instead (their pours, GiP practices and "
        "calibration; default: --grasp's), e.g. left for the bottles, the cups as --grasp",
    )
    evaluate.add_argument("--workers", type=arguments.count, default=1)
    evaluate.add_argument("--executor", choices=["process", "ray"], default="process")
    evaluate.add_argument("--out", required=True, metavar="DIR", type=arguments.output_folder)
    evaluate.add_argument("--table", type=arguments.existing_file, help=TABLE_HELP)
    evaluate.add_argument(
        "--frame",
        type=arguments.existing_file,
        help="motion frame (default: pour.yaml; lstm: pour-stream.yaml)",
    )
    evaluate.add_argument(
        "--seed", type=arguments.seed, default=1, help="seed of the unseen contexts"
    )
    evaluate.add_argument("--no-record", action="store_true", help="keep no HDF5 recordings")
    evaluate.add_argument("--json", action="store_true", help="also print Table II as JSON")
    evaluate.set_defaults(run=_evaluate)
    practice = commands.add_parser(
        "practice",
        help="paper 000's generalization in practice: practise pours in a new container, "
        "relabel them, fine-tune the LSTM (a new weights file with its provenance)",
    )
    practice.add_argument("--learner", choices=["lstm"], default="lstm")
    practice.add_argument("--container", required=True, help=CONTAINER_HELP)
    practice.add_argument(
        "--pours",
        type=arguments.count,
        default=None,
        help="practice pours (default 36); gradual: per round (default 10), as paper 000",
    )
    practice.add_argument(
        "--weights", required=True, type=arguments.existing_file, help="the model to practise"
    )
    practice.add_argument("--mode", choices=["batch", "gradual"], default="batch")
    practice.add_argument(
        "--rounds", type=arguments.count, default=3, help="gradual: at most this many fine-tunings"
    )
    practice.add_argument(
        "--satisfactory-ml",
        type=float,
        default=5.0,
        help="gradual: stop below this mean |scale - goal| [ml]",
    )
    practice.add_argument(
        "--surge-guard",
        action="store_true",
        help="practise with the surge guard (cbmc.learners.surge_guard: the wrist F/T caps "
        "the tilt after a bottle's dump; ours, beyond paper 000)",
    )
    practice.add_argument("--stream-guard", action="store_true", help=STREAM_HELP)
    practice.add_argument("--finish-share", type=arguments.share, help=FINISH_HELP)
    practice.add_argument(
        "--learning-rate",
        type=arguments.learning_rate,
        help="the fine-tuning's learning rate (default: paper 000's, 1e-4)",
    )
    practice.add_argument(
        "--calibrate",
        type=arguments.count,
        metavar="N",
        help="then N more practices with the fine-tuned model and model-calibrated.npz, asked "
        "for each goal less what the scale weighed them over (ours, beyond paper 000)",
    )
    practice.add_argument(
        "--grasp", type=arguments.grasp, default=DEFAULT_GRASP_NAME, help=GRASP_HELP
    )
    practice.add_argument("--workers", type=arguments.count, default=1)
    practice.add_argument("--seed", type=arguments.seed, default=0)
    practice.add_argument("--out", required=True, metavar="DIR", type=arguments.output_folder)
    practice.set_defaults(run=_practice)
    pour = commands.add_parser(
        "pour", help="the main job: learn from the shipped demonstrations, pour once, monitored"
    )
    pour.add_argument(
        "--seed",
        type=arguments.seed,
        default=0,
        help="seed of the unseen context (what is not given)",
    )
    pour.add_argument("--fill", type=arguments.fraction, help="fill of the cup (0-1)")
    pour.add_argument(
        "--cup-at",
        type=arguments.cup_position,
        metavar="X,Y",
        help="the cup's start on the table [m], e.g. 0.45,-0.2",
    )
    pour.add_argument("--json", action="store_true", help="print one JSON object")
    pour.add_argument("--condition", choices=CONDITIONS, default="monitored")
    pour.add_argument("--table", type=arguments.existing_file, help=TABLE_HELP)
    pour.add_argument(
        "--video",
        type=arguments.optional_output_file,
        default="pour.mp4",
        help="MP4 path ('' for none)",
    )
    pour.add_argument(
        "--plot",
        type=arguments.optional_output_file,
        default="pour-timeline.png",
        help="timeline plot ('' for none)",
    )
    pour.set_defaults(run=_pour)
    solvers = commands.add_parser("solvers", help="list the QP backends available here")
    solvers.set_defaults(run=_solvers)
    containers = commands.add_parser(
        "containers", help="list the pouring containers (height, diameter, capacity, opening)"
    )
    containers.set_defaults(run=_containers)
    return parser


def user_errors() -> tuple[type[Exception], ...]:
    """The exceptions a user's input can cause, from cbmc and from its leaf packages (which
    do not import cbmc's errors): each is printed as one line, exit status 2."""
    from cbmc.learners.sequence_set import SequenceSetError
    from cbmc.learners.sequences import SequenceError
    from cbmc.learners.table import TableError
    from cbmc.robots.errors import RobotModelError
    from cbmc.robots.recording import RecordingError
    from cbmc.robots.urdf import RobotDescriptionError

    return (
        CbmcError,
        TableError,
        RobotModelError,
        RobotDescriptionError,
        RecordingError,
        SequenceError,
        SequenceSetError,
    )


def main(argv: Sequence[str] | None = None) -> int:
    """Run one ``cbmc`` command; returns its exit status (2: a usage or input mistake)."""
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as exc:  # --help (0) or a usage error, already printed (2)
        return exc.code if isinstance(exc.code, int) else 2
    try:
        return int(args.run(args))
    except KeyboardInterrupt:
        print("cbmc: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # a clear one-line error instead of a traceback
        from cbmc.robots.errors import PlantUnstableError

        if isinstance(exc, PlantUnstableError):  # the physics, not the user's input
            print(f"cbmc: error: {exc}", file=sys.stderr)
            return 1
        if isinstance(exc, user_errors()):
            message = str(exc)
        elif isinstance(exc, OSError) and exc.strerror:  # the disk, not cbmc
            message = f"{exc.filename}: {exc.strerror}" if exc.filename else exc.strerror
        elif isinstance(exc, UnicodeDecodeError):
            message = f"a file is not UTF-8 text ({exc.reason} at byte {exc.start})"
        else:
            raise
        print(f"cbmc: error: {message}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
