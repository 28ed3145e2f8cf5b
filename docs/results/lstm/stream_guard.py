"""The LSTM with the stream guard (``cbmc.learners.stream_guard``, ours, beyond paper 000)
on a campaign's contexts, each pour beside the same pour without it.

``episodes.jsonl``: the model (``--weights``; its pours named ``--prefix``, as the
campaign named them) pours the campaign's contexts (``cbmc.runner.evaluation.pours``'s
``pour_specs`` through ``committed.pour_again``: the same names, fills and goals) in
``--containers`` with ``stream_guard`` and ``--finish-share`` (``--without``: the same
pours without the guard), held from ``--grasp``; each line also says how long
the guard held the tilt under the network's (``stream_limited_s``). Resumes from the
ledger. ``against.json``: each pour beside the same pour of ``--against`` (``low_pour.py``).
With ``--practice``, the campaign's practice contexts instead (``practice_specs``: GiP's,
named ``practice_<container>_NNNN``, recorded under ``practice/``; nothing to set them
beside): where a guard's constant
is chosen, not on the evaluation's contexts. With ``--calibrate N``, the model is first
calibrated with the guard (``cbmc.runner.practice.calibrate``: one goal offset over N
practice contexts from ``--calibrate-first`` on, default 8, in each of the nine training
containers; the self-practice used contexts 0-7 there; under ``calibration/``), and the
calibrated model pours.

    python docs/results/lstm/stream_guard.py /tmp/stream \\
        --weights docs/results/lstm/self-practice-lip-1cm/model.npz \\
        --against docs/results/lstm/self-practised-ours/episodes.jsonl.gz --workers 2
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from committed import SEED, pour_again, set_beside

from cbmc.robots.containers import CONTAINERS
from cbmc.robots.scene import DEFAULT_GRASP, GRASPS
from cbmc.runner.evaluation.pours import SIMILAR
from cbmc.runner.pour_trial import default_frame
from cbmc.runner.practice import calibrate, practice_specs, run_series


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out")
    parser.add_argument("--weights", type=Path, required=True)
    parser.add_argument("--prefix", default="m0", help="the pours' model name (default m0)")
    parser.add_argument("--containers", default=",".join(SIMILAR), help="Table I's by default")
    parser.add_argument("--pours", type=int, default=15)
    parser.add_argument("--finish-share", type=float, default=0.9)
    parser.add_argument("--practice", action="store_true", help="the practice contexts")
    parser.add_argument("--reach-share", type=float, help="the guard's (default REACH_SHARE)")
    parser.add_argument("--without", action="store_true", help="the same pours, no guard")
    parser.add_argument("--grasp", choices=sorted(GRASPS), default=DEFAULT_GRASP)
    parser.add_argument("--calibrate", type=int, default=0, metavar="N")
    parser.add_argument("--calibrate-first", type=int, default=8)
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--against", help="a ledger to set every pour beside")
    args = parser.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    options: tuple[tuple[str, object], ...] = (("finish_share", args.finish_share),)
    if not args.without:
        options = (("stream_guard", True), *options)
    if args.reach_share is not None:
        options += (("stream_reach_share", args.reach_share),)
    containers, frame, weights = args.containers.split(","), str(default_frame()), str(args.weights)
    if args.calibrate:
        training = [c.name for c in CONTAINERS.values() if c.group == "training"]
        done = calibrate(
            weights, training, args.calibrate_first, args.calibrate, out / "calibration",
            SEED, args.workers, frame=frame, options=options, grasp=args.grasp,
        )  # fmt: skip
        text = json.dumps({"containers": training, **done}, indent=1) + "\n"
        (out / "calibration" / "calibration.json").write_text(text, encoding="utf-8")
        weights = done["model"]
    if args.practice:
        specs = [
            s
            for c in containers
            for s in practice_specs(
                c,
                args.pours,
                weights,
                out / "practice" / c,
                SEED,
                0,
                frame,
                options,
                args.grasp,
            )
        ]
        run_series(specs, out / "episodes.jsonl", args.workers)
    else:  # the campaign's contexts, as every script beside it pours them
        pour_again(
            out, containers, frame, options, args.pours, workers=args.workers,
            model=Path(weights), grasp=args.grasp, name=args.prefix,
        )  # fmt: skip
    if args.against and not args.practice:
        set_beside(out / "episodes.jsonl", out / "against.json", args.against)


if __name__ == "__main__":
    main()
