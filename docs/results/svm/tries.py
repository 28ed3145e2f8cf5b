"""Paper 003's evaluation as a figure: per table speed and learner, the share of tasks
poured within the p +- 15 ml band by the first, second and third try (cumulative), and each
try's error (poured - p) against the try's index.

    python docs/results/svm/tries.py docs/results/svm/episodes.jsonl.gz docs/results/svm/tries.png
"""

from __future__ import annotations

import gzip
import json
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

LEARNERS = ("svm", "svm-recovery", "rf", "svm-volume")
COLOURS = {
    "svm": "tab:blue",
    "svm-recovery": "tab:green",
    "rf": "tab:orange",
    "svm-volume": "tab:red",
}


def main(ledger: str, out: str) -> None:
    opener = gzip.open if ledger.endswith(".gz") else open
    with opener(ledger, "rt", encoding="utf-8") as f:
        lines = [json.loads(text) for text in f if text.strip()]
    speeds = sorted({line["speed_rad_s"] for line in lines})
    fig, axes = plt.subplots(
        2, len(speeds), figsize=(4.2 * len(speeds), 7.5), sharey="row", squeeze=False
    )
    for col, speed in enumerate(speeds):
        top, bottom = axes[0, col], axes[1, col]
        for n, learner in enumerate(LEARNERS):
            mine = [x for x in lines if x["learner"] == learner and x["speed_rad_s"] == speed]
            if not mine:
                continue
            within = [
                np.mean([any(t["success"] for t in x["tries"][:k]) for x in mine])
                for k in (1, 2, 3)
            ]
            top.bar(
                np.arange(3) + 0.2 * (n - 1.5), within, 0.19, label=learner, color=COLOURS[learner]
            )
            for x in mine:
                errors = [t["poured_ml"] - x["p_ml"] for t in x["tries"]]
                bottom.plot(
                    np.arange(1, len(errors) + 1) + 0.06 * (n - 1.5),
                    errors,
                    "o-",
                    color=COLOURS[learner],
                    alpha=0.45,
                    ms=3,
                    lw=0.8,
                )
        tasks = len({x["index"] for x in lines if x["speed_rad_s"] == speed})
        top.set_title(f"table at {speed:.2f} rad/s ({tasks} tasks)")
        top.set_xticks(range(3), ["1st try", "by 2nd", "by 3rd"])
        top.set_ylim(0, 1.05)
        bottom.axhspan(-15, 15, color="0.85")
        bottom.set_xticks([1, 2, 3])
        bottom.set_xlabel("try")
    axes[0, 0].set_ylabel("tasks within p +- 15 ml, no spill")
    axes[1, 0].set_ylabel("poured - p [ml]")
    axes[0, 0].legend()
    fig.tight_layout()
    fig.savefig(out, dpi=110)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
