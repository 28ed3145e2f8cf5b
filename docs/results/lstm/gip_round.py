"""One more round of gradual GiP (paper 000, Algorithm 1) on top of a fine-tuned model:
``MODEL`` (fine-tuned on the recordings in ``PRACTICE``, e.g. ``gip_tuning.py``'s
``lr-0.001/model.npz`` and the 36 practices it was tuned on) practises ``--pours N`` new
practice contexts of ``--container`` (the next N of the practice stream), recorded; the robot
weighs them (mean |scale - goal|: Algorithm 1's check of MODEL); MODEL is fine-tuned again
on all the practices so far, relabelled (``cbmc.runner.practice.fine_tune`` at
``--learning-rate``, 10 epochs a practice pour as the paper), and the new model pours the
campaign's 15 evaluation contexts and, with ``--verify M``, practises the M practice contexts
after the round's (not kept), as ``gip_tuning.py`` does. Ours, beside it: MODEL asked for
each goal less what the scale weighed the round's practices over theirs
(``cbmc.runner.practice.goal_offset_ml``, ``PouringLSTM``'s ``goal_offset_ml``) pours the
same contexts. With ``--verify``, MODEL practises the verification contexts too, so the
robot keeps what it weighs closest to the goals of the three (``robot_keeps``).
Why: fine-tuned once at 1e-3 on 36 practices, the measuring cup's pours over-pour by 5 ml
(gip-tuning.json); Algorithm 1's next round practises with that model, so its relabelled
pours hold the model's own over-pour.

Writes under OUT: ``round/practice.jsonl`` and ``round/practice.h5`` (the round's practices),
``model.npz``, ``episodes.jsonl`` (resumes), ``verify.jsonl`` (the new model's),
``base/verify.jsonl`` (MODEL's), ``calibrated/verify.jsonl`` and ``gip-round.json``.

    python docs/results/lstm/gip_round.py \
        docs/results/lstm/gip-tuning/measuring-cup/lr-0.001/model.npz \
        docs/results/lstm/gip-practice/measuring-cup/gip-36/practice.h5 /tmp/round \
        --container measuring-cup --pours 12 --learning-rate 1e-3 --finish-share 0.9 \
        --workers 2 --verify 12
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from statistics import mean

from committed import SEED
from fill_range import m0_training
from gip_tuning import FRAME, evaluate, verify
from self_practice import bundle

from cbmc.arguments import learning_rate, share
from cbmc.learners.sequence_set import read_sequence_set
from cbmc.runner.practice import (
    EPOCHS_PER_POUR,
    FINE_TUNE_LEARNING_RATE,
    fine_tune,
    goal_offset_ml,
    needs_tuning,
    practice_specs,
    run_series,
    series_error_ml,
    sha256,
)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("model", type=Path, help="the fine-tuned model (.npz)")
    parser.add_argument("practice", type=Path, help="the recordings it was tuned on (.h5)")
    parser.add_argument("out", type=Path)
    parser.add_argument("--container", default="measuring-cup")
    parser.add_argument("--pours", type=int, default=12, help="the round's practices")
    parser.add_argument("--learning-rate", type=learning_rate, default=FINE_TUNE_LEARNING_RATE)
    parser.add_argument("--finish-share", type=share, help="the skill's finish (default 0.5)")
    parser.add_argument("--verify", type=int, default=0, help="practice pours weighed after")
    parser.add_argument("--workers", type=int, default=1)
    args = parser.parse_args()
    for path, what in ((args.model, "model"), (args.practice, "practice recordings")):
        if not path.is_file():
            parser.error(f"no {what} at {path}")
    if args.pours < 1 or args.verify < 0 or args.workers < 1:
        parser.error("--pours and --workers must be >= 1, --verify >= 0")
    earlier = read_sequence_set(args.practice).pours
    options = () if args.finish_share is None else (("finish_share", args.finish_share),)
    first = len(earlier)  # the practice contexts after the ones MODEL was tuned on
    where, base, cal = args.out / "round", args.out / "base", args.out / "calibrated"
    specs = practice_specs(
        args.container, args.pours, str(args.model), where, SEED, first, FRAME, options
    )
    lines = run_series(specs, where / "practice.jsonl", args.workers)
    if len(lines) < len(specs):
        sys.exit(f"{len(specs) - len(lines)} practice pours failed: see {where}")
    recorded = bundle(lines, where, "docs/results/lstm/gip_round.py")
    new = read_sequence_set(recorded).pours
    model = args.out / "model.npz"
    epochs = EPOCHS_PER_POUR * (len(earlier) + len(new))
    if needs_tuning(model, args.learning_rate):  # a resume at another rate is refused
        print(f"fine-tuning on {len(earlier)} + {len(new)} pours, {epochs} epochs", flush=True)
        provenance = {"gip": "gradual", "container": args.container, "seed": SEED}
        fine_tune(args.model, [*earlier, *new], model, provenance, args.learning_rate, epochs, SEED)
    largest = m0_training()[1]
    result: dict[str, object] = {
        "made_by": "python docs/results/lstm/gip_round.py "
        + " ".join(sys.argv[1:]).replace(str(args.out), "OUT"),
        "container": args.container,
        "base_model": {"path": str(args.model), "sha256": sha256(args.model)},
        "earlier_practice": {"path": str(args.practice), "sha256": sha256(args.practice)},
        "earlier_pours": len(earlier),
        "round": {
            "contexts": [first, first + args.pours - 1],
            "pours": len(lines),
            "scale_error_ml": round(series_error_ml(lines), 2),
            "mean_abs_error_ml": round(mean(abs(x["error_ml"]) for x in lines), 2),
            "mean_error_ml": round(mean(x["error_ml"] for x in lines), 2),
        },
        "learning_rate": args.learning_rate,
        "epochs": epochs,
        "training_largest_v_initial_ml": largest,
        **dict(options),
    }
    offset = goal_offset_ml(lines)
    calibrated = (*options, ("goal_offset_ml", offset))
    result["goal_offset_ml"] = round(offset, 2)
    candidates = (  # what the round offers: key, its pours' label (None: poured before,
        # gip_tuning.py), model, the skill's options, the folder of its verification
        ("new model", "round", model, options, args.out),
        ("MODEL", None, args.model, options, base),
        ("MODEL asked for the goal - goal_offset_ml", "calibrated", args.model, calibrated, cal),
    )
    for key, label, which, told, _ in candidates:
        if label is not None:
            result[f"evaluation, {key}"] = evaluate(
                label, which, args.container, args.out, args.workers, told, largest
            )
    if args.verify:
        after = first + args.pours
        for key, _, which, told, where in candidates:
            result[f"verify, {key}"] = verify(
                which, args.container, where, after, args.verify, args.workers, told
            )
        result["robot_keeps"] = min(
            (result[f"verify, {key}"]["scale_error_ml"], key) for key, *_ in candidates
        )[1]
    (args.out / "gip-round.json").write_text(json.dumps(result, indent=1) + "\n")
    print(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
