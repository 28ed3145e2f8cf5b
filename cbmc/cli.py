"""The ``cbmc`` command line."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence


def _demo(args: argparse.Namespace) -> int:
    from cbmc.demo import run_demo

    result = run_demo(
        solver=args.solver, seed=args.seed, duration_s=args.duration, frame_path=args.frame
    )
    return 0 if result.finished else 1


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


def _solvers(args: argparse.Namespace) -> int:
    from cbmc.qp.backends import available_solvers

    print("\n".join(available_solvers()))
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="cbmc", description="Constraint-based motion control learned from demonstrations."
    )
    commands = parser.add_subparsers(dest="command", required=True)
    demo = commands.add_parser(
        "demo", help="run the pouring phases of pour.yaml on the kinematic Panda"
    )
    demo.add_argument("--solver", default="osqp", help="QP backend (see `cbmc solvers`)")
    demo.add_argument("--seed", type=int, default=0, help="seed of the maker position")
    demo.add_argument("--duration", type=float, default=60.0, help="time limit [s]")
    demo.add_argument("--frame", default=None, help="motion-frame file (default: pour.yaml)")
    demo.set_defaults(run=_demo)
    validate = commands.add_parser(
        "validate", help="check motion-frame files; one line per problem, FILE:LINE:COL"
    )
    validate.add_argument("files", nargs="+", metavar="FILE")
    validate.set_defaults(run=_validate)
    solvers = commands.add_parser("solvers", help="list the QP backends available here")
    solvers.set_defaults(run=_solvers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.run(args))
    except Exception as exc:  # a clear one-line error instead of a traceback
        from cbmc.errors import CbmcError

        if isinstance(exc, CbmcError):
            print(f"cbmc: error: {exc}", file=sys.stderr)
            return 2
        raise


if __name__ == "__main__":
    sys.exit(main())
