"""One evaluation pour of the committed campaign's contexts (``pour_specs``: the same name,
fill, goal and start), recorded, with its sensors once a second: to see how a pour ended.
Writes the recording (a sequence data set: tilt, omega, wrist F/T, scale at 60 Hz) and a
JSON with the ledger line and the 1 Hz samples (time [s], tilt [deg], omega [deg/s], scale
[ml]).

    python docs/results/lstm/trace_pour.py \
        docs/results/lstm/gip-practice/measuring-cup/gip-36/model.npz measuring-cup 2 \
        docs/results/lstm/gip-practice/measuring-cup/trace-002 [--finish-share 0.9]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import replace
from pathlib import Path

from committed import POURS, SEED

from cbmc.arguments import share
from cbmc.learners.sequence_set import read_sequence_set
from cbmc.runner.evaluation.pours import pour_specs
from cbmc.runner.pour_trial import default_frame
from cbmc.runner.practice import run_pour_spec


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("weights", type=Path)
    parser.add_argument("container")
    parser.add_argument("index", type=int, help=f"the context, 0-{POURS - 1}")
    parser.add_argument("out", type=Path, help="writes OUT.h5 and OUT.json")
    parser.add_argument("--finish-share", type=share, help="the skill's finish (default 0.5)")
    args = parser.parse_args()
    if not args.weights.is_file() or not 0 <= args.index < POURS:
        parser.error(f"need a weights file and an index in 0-{POURS - 1}")
    options = () if args.finish_share is None else (("finish_share", args.finish_share),)
    spec = pour_specs(
        "trace",
        "lstm",
        (args.container,),
        POURS,
        SEED,
        str(args.weights),
        str(default_frame()),
        options,
    )[args.index]
    record = args.out.parent / f"{args.out.name}.h5"  # OUT may hold dots: a rate, 0.001
    done = run_pour_spec(replace(spec, record=str(record)))
    if "error" in done:
        sys.exit(done["error"])
    pour = read_sequence_set(record).pours[0]
    t, tilt = pour.channel("time_s"), pour.channel("tilt_rad")
    omega, scale = pour.channel("angular_velocity_rad_s"), pour.channel("scale_ml")
    every = 60  # the recording's 60 Hz: one sample a second
    samples = [
        [
            round(float(t[k]), 2),
            round(math.degrees(float(tilt[k])), 2),
            round(math.degrees(float(omega[k])), 2),
            round(float(scale[k]), 1),
        ]
        for k in range(0, len(t), every)
    ]
    out = {
        "made_by": "python docs/results/lstm/trace_pour.py " + " ".join(sys.argv[1:]),
        "line": done["line"],
        "samples": {"columns": ["time_s", "tilt_deg", "omega_deg_s", "scale_ml"], "rows": samples},
    }
    (args.out.parent / f"{args.out.name}.json").write_text(json.dumps(out, indent=1) + "\n")
    print(json.dumps(out["line"]))


if __name__ == "__main__":
    main()
