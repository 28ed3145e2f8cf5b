"""Paper 001's evaluation as a figure: each series' error (poured - goal) against the trial
index, per condition, the Q-matrix carried from trial to trial (the GP pours once), and the
mean |error| per trial index.

    python docs/results/qmatrix/trials.py docs/results/qmatrix/episodes.jsonl.gz \
        docs/results/qmatrix/trials.png
"""

from __future__ import annotations

import gzip
import json
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

CONDITIONS = (
    "qmatrix-7",
    "qmatrix-2",
    "qmatrix-7-batter",
    "qmatrix-7-fine",
    "qmatrix-7-topup",
    "gp",
    "gp-onset",
)
COLOURS = {
    "qmatrix-7": "tab:blue",
    "qmatrix-2": "tab:green",
    "qmatrix-7-batter": "tab:brown",
    "qmatrix-7-fine": "tab:purple",
    "qmatrix-7-topup": "tab:cyan",
    "gp": "tab:orange",
    "gp-onset": "tab:red",
}


def main(ledger: str, out: str) -> None:
    opener = gzip.open if ledger.endswith(".gz") else open
    with opener(ledger, "rt", encoding="utf-8") as f:
        lines = [json.loads(text) for text in f if text.strip()]
    series = [x for x in lines if x.get("condition") != "demo"]
    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4.2))
    for n, condition in enumerate(CONDITIONS):
        mine = [x["trials"] for x in series if x["condition"] == condition]
        colour, shift = COLOURS[condition], 0.04 * (n - 3)
        for trials in mine:
            ok = [t for t in trials if t["ok"]]
            left.plot(
                [t["trial"] + shift for t in ok],
                [t["error_ml"] for t in ok],
                "o-",
                color=colour,
                alpha=0.5,
                ms=3,
                lw=0.8,
            )
        longest = max((len(t) for t in mine), default=0)
        means = [
            [abs(t[k]["error_ml"]) for t in mine if len(t) > k and t[k]["ok"]]
            for k in range(longest)
        ]
        points = [(k + 1, float(np.mean(m))) for k, m in enumerate(means) if m]
        if not points:  # every trial failed (paper 001's GP never started to pour)
            right.plot([], [], "x", color=colour, label=f"{condition}: every trial failed")
            continue
        right.plot(*zip(*points, strict=True), "o-", color=colour, label=condition)
    left.axhspan(-2, 2, color="0.85")
    left.axhline(0.0, color="0.5", lw=0.6)
    left.set_xlabel("trial")
    left.set_ylabel("poured - goal [ml]")
    left.set_title("each series (trials in a row, one context)")
    right.axhline(2.0, color="0.5", ls="--", lw=0.8, label="goal: 2 ml")
    right.set_xlabel("trial")
    right.set_ylabel("mean |poured - goal| [ml]")
    right.set_ylim(bottom=0)
    right.legend()
    for ax in (left, right):
        ax.set_xticks(range(1, 1 + max(len(x["trials"]) for x in series)))
    fig.tight_layout()
    fig.savefig(out, dpi=110)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
