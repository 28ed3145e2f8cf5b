"""The novel containers' errors against their fill and goal: per container and model of the
committed campaign (``episodes.jsonl.gz``), its pours split at the largest v_initial of M0's
training set (``data/sequences.h5``, checked against the sha256 that
``learners/m0-training.json`` records), with the mean error, |error| and spill of each side;
the correlation of the error with v_initial and with v_desired (the goal, at most 300 ml:
the two go together), and a least-squares fit of the error to both. The setting (h, kappa)
of each container beside the training set's ranges.

    python docs/results/lstm/fill_range.py docs/results/lstm/fill-range.json
"""

from __future__ import annotations

import argparse
import hashlib
import json
from pathlib import Path
from statistics import mean
from typing import Any

import numpy as np

from cbmc.learners.sequence_set import read_sequence_set
from cbmc.runner.evaluation.campaign import read_ledger

HERE = Path(__file__).parent
ROOT = HERE.parents[2]
TRAINING_SET = ROOT / "data" / "sequences.h5"
NOVEL = ("wine-bottle", "narrow-neck-bottle", "measuring-cup")


def _side(lines: list[dict[str, Any]]) -> dict[str, Any]:
    if not lines:
        return {"pours": 0}
    return {
        "pours": len(lines),
        "v_initial_ml": [
            round(min(x["v_initial_ml"] for x in lines), 1),
            round(max(x["v_initial_ml"] for x in lines), 1),
        ],
        "mean_error_ml": round(mean(x["error_ml"] for x in lines), 2),
        "mean_abs_error_ml": round(mean(abs(x["error_ml"]) for x in lines), 2),
        "mean_spilled_ml": round(mean(x["spilled_ml"] for x in lines), 2),
        "timed_out": sum(x["ended_by"] != "converged" for x in lines),
    }


def split_by_fill(lines: list[dict[str, Any]], largest_ml: float) -> dict[str, Any]:
    """Pours (ledger lines) in all, within and beyond ``largest_ml`` of v_initial; the
    correlation of their error with v_initial and v_desired, and error ~ const + b v_initial +
    c v_desired [ml] fitted."""
    v = np.array([x["v_initial_ml"] for x in lines])
    goal = np.array([x["v_desired_ml"] for x in lines])
    e = np.array([x["error_ml"] for x in lines])
    fit = np.linalg.lstsq(np.c_[np.ones_like(v), v, goal], e, rcond=None)[0]
    return {
        "all": _side(lines),
        "within_training_v_initial": _side([x for x in lines if x["v_initial_ml"] <= largest_ml]),
        "beyond_training_v_initial": _side([x for x in lines if x["v_initial_ml"] > largest_ml]),
        "corr_error_v_initial": round(float(np.corrcoef(v, e)[0, 1]), 3),
        "corr_error_v_desired": round(float(np.corrcoef(goal, e)[0, 1]), 3),
        "corr_v_initial_v_desired": round(float(np.corrcoef(v, goal)[0, 1]), 3),
        "error_fit_ml": {
            "const": round(float(fit[0]), 2),
            "per_ml_v_initial": round(float(fit[1]), 4),
            "per_ml_v_desired": round(float(fit[2]), 4),
        },
    }


def m0_training(path: Path = TRAINING_SET) -> tuple[dict[str, Any], float]:
    """``training_range`` of M0's training set (checked against the sha256 that
    ``learners/m0-training.json`` records) and its largest v_initial [ml]."""
    record = json.loads((HERE / "learners" / "m0-training.json").read_text())
    training = training_range(path, record["data_sha256"])
    return training, max(t["v_initial_ml"][1] for t in training.values())


def training_range(path: Path, sha256: str) -> dict[str, Any]:
    """Per container of the training set: its pours, v_initial range [ml], h [m], kappa [1/m]."""
    digest = hashlib.sha256(path.read_bytes()).hexdigest()
    if digest != sha256:
        raise SystemExit(f"{path}: sha256 {digest} is not M0's training set ({sha256})")
    by: dict[str, list[Any]] = {}
    for pour in read_sequence_set(path).pours:
        by.setdefault(str(pour.attrs["container"]), []).append(pour.attrs)
    return {
        name: {
            "pours": len(a),
            "v_initial_ml": [
                round(min(float(x["v_initial_ml"]) for x in a), 1),
                round(max(float(x["v_initial_ml"]) for x in a), 1),
            ],
            "h_m": round(float(a[0]["h_m"]), 4),
            "kappa_1_m": round(float(a[0]["kappa_1_m"]), 2),
        }
        for name, a in sorted(by.items())
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=Path)
    parser.add_argument("--ledger", type=Path, default=HERE / "episodes.jsonl.gz")
    parser.add_argument("--training-set", type=Path, default=TRAINING_SET)
    args = parser.parse_args()

    from cbmc.robots.containers import container

    training, largest = m0_training(args.training_set)
    lines = [x for x in read_ledger(args.ledger).values() if x["learner"] == "lstm"]
    novel: dict[str, Any] = {}
    for name in NOVEL:
        spec = container(name)
        entry: dict[str, Any] = {
            "h_m": round(spec.height_m, 4),
            "kappa_1_m": round(2.0 / spec.diameter_m, 2),
        }
        for model in ("m0", "gip"):
            own = [
                x
                for x in lines
                if x["container"] == name and ("/gip/" in str(x["weights"])) == (model == "gip")
            ]
            entry[model] = split_by_fill(own, largest)
        novel[name] = entry
    out = {
        "made_by": "python docs/results/lstm/fill_range.py " + str(args.out),
        "ledger": str(args.ledger.relative_to(ROOT) if args.ledger.is_absolute() else args.ledger),
        "training_largest_v_initial_ml": largest,
        "training": training,
        "novel": novel,
    }
    args.out.write_text(json.dumps(out, indent=1) + "\n")
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
