"""How well ``VolumeModel`` predicts what a pour moves out of the cup: 10-fold
cross-validation over the turntable demonstrations the window did not cut short, grouped by
task (a task's pours are held out together, so that a retry never sits beside its first
try), with the model ``SVMSearch`` fits (the state without p). Beside it, the same pours'
spill by their rate (volume out / t_p), the reason ``SVMSearch.plan_volume`` prefers pours
no faster than the successful demonstrations' median rate (``typical_success_ml_s``).

    python docs/results/svm/volume_cv.py docs/results/svm/volume-cv.json
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from cbmc.data import turntable_table
from cbmc.learners.svm_search import VolumeModel
from cbmc.learners.tilt_profile import PARAMETERS
from cbmc.runner.turntable import CONTEXT
from cbmc.runner.turntable_demos import read_rows

FOLDS = 10
RATE_EDGES_ML_S = (0.0, 60.0, 100.0, 150.0, 200.0, 400.0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out")
    args = parser.parse_args()
    rows = [r for r in read_rows(turntable_table()) if not r["cut_short"]]
    columns = (*CONTEXT, *PARAMETERS)
    states = np.array([[float(r[c]) for c in columns] for r in rows])
    out = np.array([float(r["sensed_out_ml"]) for r in rows])
    tasks = sorted({r["task"] for r in rows})
    fold_of = {task: i % FOLDS for i, task in enumerate(tasks)}
    folds = np.array([fold_of[r["task"]] for r in rows])
    without_p = list(range(1, len(columns)))
    predicted = np.empty_like(out)
    for k in range(FOLDS):
        test = folds == k
        model = VolumeModel(without_p).fit(states[~test], out[~test])
        predicted[test] = model.predict(states[test])
    error = np.abs(predicted - out)
    rate = out / states[:, columns.index("pour_time_s")]
    spilled = np.array([float(r["spilled_ml"]) for r in rows])
    success = np.array([bool(r["success"]) for r in rows])
    by_rate = []
    for low, high in zip(RATE_EDGES_ML_S[:-1], RATE_EDGES_ML_S[1:], strict=True):
        inside = (rate >= low) & (rate < high)
        by_rate.append(
            {
                "rate_ml_s": [low, high],
                "pours": int(inside.sum()),
                "spilling_over_3_ml": int((spilled[inside] > 3.0).sum()),
                "mean_spilled_ml": round(float(spilled[inside].mean()), 2)
                if inside.any()
                else None,
            }
        )
    report = {
        "made_by": f"python docs/results/svm/volume_cv.py {args.out}",
        "pours": len(rows),
        "tasks": len(tasks),
        "folds": FOLDS,
        "mean_abs_error_ml": round(float(error.mean()), 2),
        "median_abs_error_ml": round(float(np.median(error)), 2),
        "share_within_7_5_ml": round(float(np.mean(error <= 7.5)), 3),
        "share_within_15_ml": round(float(np.mean(error <= 15.0)), 3),
        "fastest_success_ml_s": round(float(rate[success].max()), 1),
        "typical_success_ml_s": round(float(np.median(rate[success])), 1),
        "spill_by_rate": by_rate,
    }
    with open(args.out, "w", encoding="utf-8") as f:
        json.dump(report, f, indent=1)


if __name__ == "__main__":
    main()
