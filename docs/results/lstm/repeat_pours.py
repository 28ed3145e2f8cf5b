"""Does a pour repeat? M0 pours the committed campaign's contexts given (``paper002-cup:3``:
the same name, fill, goal and start), each ``--times`` times in this one process, and writes
each outcome with a hash of its 60 Hz record (tilt, omega, wrist F/T, scale): the same hash
is the same pour to the last bit. Run it under another package copy (``PYTHONPATH``) to
compare code versions; it imports only what the package has had since ``c3cc60d``.

    python docs/results/lstm/repeat_pours.py OUT.json paper002-cup:3 similar-cup:0 \
        --times 2 --label HEAD
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
from pathlib import Path

import numpy as np

from cbmc.learners.lstm_skill import PouringLSTM
from cbmc.motion_frame import load_motion_frame
from cbmc.runner.evaluation.pours import EVAL_STREAM
from cbmc.runner.pour_trial import default_frame, draw_pour_context, run_pour

M0 = Path(__file__).parent / "learners" / "m0.npz"
SEED = 1  # the committed campaign's --seed


def pour_once(container: str, index: int) -> dict[str, object]:
    """One pour of context ``index`` of ``container``: its outcome and its record's hash."""
    context = draw_pour_context(container, SEED, index, EVAL_STREAM)
    frame = load_motion_frame(default_frame()).bind({}, use_defaults=True)
    _, pour = run_pour(frame, context, PouringLSTM.from_weights(M0), f"m0_{container}_{index:03d}")
    record = np.ascontiguousarray(pour.steps)
    return {
        "name": f"m0_{container}_{index:03d}",
        "poured_ml": pour.attrs["poured_ml"],
        "spilled_ml": pour.attrs["spilled_ml"],
        "record_sha256": hashlib.sha256(record.tobytes()).hexdigest()[:16],
        "record_rows": len(record),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=Path)
    parser.add_argument("contexts", nargs="+", help="CONTAINER:INDEX")
    parser.add_argument("--times", type=int, default=1)
    parser.add_argument("--label", default="", help="which code ran (a commit)")
    args = parser.parse_args()
    try:
        contexts = [(c, int(i)) for c, i in (x.rsplit(":", 1) for x in args.contexts)]
    except ValueError:
        parser.error("contexts are CONTAINER:INDEX, e.g. paper002-cup:3")
    if args.times < 1:
        parser.error("--times must be >= 1")
    pours = [pour_once(c, i) for _ in range(args.times) for c, i in contexts]
    environment = {k: os.environ.get(k) for k in ("PYTHONHASHSEED", "OMP_NUM_THREADS")}
    report = {
        "made_by": f"python docs/results/lstm/repeat_pours.py {args.out} "
        f"{' '.join(args.contexts)} --times {args.times} --label {args.label}",
        "label": args.label,
        "environment": environment,
        "pours": pours,
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(report, indent=1) + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
