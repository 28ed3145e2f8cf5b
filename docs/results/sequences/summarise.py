"""Summarise the shipped sequence data set: pours per container and style, how close the
modelled demonstrators came to v_desired, spills, the scale against the counted particles.

    python docs/results/sequences/summarise.py data/sequences.h5 \
        > docs/results/sequences/summary.json
"""

from __future__ import annotations

import json
import sys
from collections import defaultdict

import numpy as np

from cbmc.learners.sequence_set import read_sequence_set


def _stats(pours: list) -> dict[str, float]:
    error = np.array([p.attrs["poured_ml"] - p.attrs["v_desired_ml"] for p in pours])
    spilled = np.array([p.attrs["spilled_ml"] for p in pours])
    scale = np.array([p.attrs["scale_ml"] - p.attrs["poured_ml"] for p in pours])
    duration = np.array([p.channel("time_s")[-1] for p in pours])
    # what the glass held at the pour's end, this pour and the drinks before it (truth)
    glass = np.array([p.attrs["poured_ml"] + p.attrs["glass_before_ml"] for p in pours])
    return {
        "pours": len(pours),
        "mean_abs_error_ml": round(float(np.mean(np.abs(error))), 2),
        "mean_error_ml": round(float(np.mean(error)), 2),
        "sd_error_ml": round(float(np.std(error)), 2),
        "spilling_pours": int(np.sum(spilled > 0)),
        "mean_spilled_ml": round(float(np.mean(spilled)), 2),
        "max_abs_scale_minus_poured_ml": round(float(np.max(np.abs(scale))), 2),
        "scale_within_2ml_of_poured": int(np.sum(np.abs(scale) <= 2.0)),
        # the glass overflows: a pile of spheres holds less than the glass's 583 ml
        "largest_glass_content_where_scale_agrees_ml": _largest(glass[np.abs(scale) <= 2.0]),
        "smallest_glass_content_where_scale_disagrees_ml": _smallest(glass[np.abs(scale) > 2.0]),
        "mean_duration_s": round(float(np.mean(duration)), 2),
    }


def _largest(values: np.ndarray) -> float | None:
    return round(float(values.max()), 1) if values.size else None


def _smallest(values: np.ndarray) -> float | None:
    return round(float(values.min()), 1) if values.size else None


def main(path: str) -> dict:
    data = read_sequence_set(path)
    by_container, by_style = defaultdict(list), defaultdict(list)
    for pour in data.pours:
        by_container[str(pour.attrs["container"])].append(pour)
        by_style[str(pour.attrs["style"])].append(pour)
    samples = sum(p.steps.shape[0] for p in data.pours)
    return {
        "file": path,
        "rate_hz": data.rate_hz,
        "made_by": str(data.attrs.get("made_by", "")),
        "code_commit": str(data.attrs.get("code_commit", "")),
        "samples": samples,
        "all": _stats(data.pours),
        "by_style": {k: _stats(v) for k, v in sorted(by_style.items())},
        "by_container": {k: _stats(v) for k, v in sorted(by_container.items())},
    }


if __name__ == "__main__":
    print(json.dumps(main(sys.argv[1] if len(sys.argv) > 1 else "data/sequences.h5"), indent=1))
