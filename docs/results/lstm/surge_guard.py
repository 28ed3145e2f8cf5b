"""M0 with the surge guard (``cbmc.learners.surge_guard``, ours, beyond paper 000) on the
committed campaign's contexts, and where its limit comes from.

1. ``demo-outflow.json``: the largest outflow over 0.2 s of each of paper 000's
   demonstrations (the particles leaving the container, counted: evaluation data, used
   here only to choose the guard's constant ``SURGE_ML_S``), per container.
2. ``episodes.jsonl``: M0 (``learners/m0.npz``) with ``surge_guard=True`` pours the
   campaign's contexts (``cbmc.runner.evaluation.pours.pour_specs``: the same names, fills
   and goals) in ``--containers``; each line also lists the guard's firings (``surges``).
   Resumes from the ledger.
3. With ``--gip N``, batch GiP with the guard in each container as the campaign's
   (``cbmc.runner.practice.gip_batch``: M0, N practices of the campaign's practice contexts,
   the paper's fine-tuning; under ``gip/<container>/``), then the fine-tuned model with the
   guard pours the campaign's contexts (``gip-<container>_...``, as the campaign names them).
4. ``against-no-guard.json``: each pour beside the same pour of the committed campaign
   (``episodes.jsonl.gz``, no guard; ``--against`` another ledger): ``low_pour.py
   --against``. ``--frame``: another motion frame for the pours (``reach/``).

    python docs/results/lstm/surge_guard.py docs/results/lstm/surge/narrow-neck-bottle \
        --containers narrow-neck-bottle --gip 12 --workers 2
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from committed import pour_again, pour_again_parser, set_beside

from cbmc.data import sequence_set
from cbmc.learners.sequence_set import read_sequence_set
from cbmc.runner.pour_trial import default_frame

WINDOW_S = 0.2  # the guard's window (SurgeGuard's default)
GUARD = (("surge_guard", True),)  # the skill's options (PourSpec.options)


def demo_outflow() -> dict[str, object]:
    """Per container of paper 000's demonstrations: the largest outflow over ``WINDOW_S``
    [ml/s] of its pours (median, largest)."""
    data = read_sequence_set(sequence_set())
    peaks: dict[str, list[float]] = {}
    for pour in data.pours:
        if pour.attrs.get("style") != "paper000":
            continue
        t = pour.channel("time_s").astype(float)
        in_cup = pour.channel("in_cup_ml").astype(float)
        n = int(round(WINDOW_S * float(data.attrs["rate_hz"])))
        rate = (in_cup[:-n] - in_cup[n:]) / (t[n:] - t[:-n])
        peaks.setdefault(str(pour.attrs["container"]), []).append(float(rate.max()))
    every = [p for ps in peaks.values() for p in ps]
    return {
        "window_s": WINDOW_S,
        "pours": len(every),
        "largest_ml_s": round(max(every), 1),
        "by_container": {
            c: {"median_ml_s": round(float(np.median(ps)), 1), "largest_ml_s": round(max(ps), 1)}
            for c, ps in sorted(peaks.items())
        },
    }


def main() -> None:
    parser = pour_again_parser(__doc__.splitlines()[0])
    args = parser.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    made_by = "docs/results/lstm/surge_guard.py (step 1, whatever OUT)"
    outflow = {"made_by": made_by, **demo_outflow()}
    (out / "demo-outflow.json").write_text(json.dumps(outflow, indent=1) + "\n", encoding="utf-8")
    containers, frame = args.containers.split(","), str(args.frame or default_frame())
    pour_again(
        out, containers, frame, GUARD, args.pours, args.gip, args.workers,
        model=args.weights, grasp=args.grasp,
    )  # fmt: skip
    set_beside(out / "episodes.jsonl", out / "against-no-guard.json", args.against)


if __name__ == "__main__":
    main()
