"""The poured-vs-tilt figure of docs/plant.md from ``benchmarks/liquid.py``'s JSON.

    python docs/results/liquid/plot.py docs/results/liquid/batter.json [water.json ...]

Writes ``pour_vs_tilt.png`` next to the first file: for each fill, the volume out of the cup
against the tilt (solid: the plant, tilted at the benchmark's rate; dashed: the quasi-static
level surface), one panel per liquid.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main(paths: list[str]) -> None:
    runs = [json.loads(Path(p).read_text()) for p in paths]
    fig, axes = plt.subplots(1, len(runs), figsize=(6.2 * len(runs), 4.4), squeeze=False)
    for ax, run in zip(axes[0], runs, strict=True):
        for k, (fill, curve) in enumerate(run["poured_vs_tilt"].items()):
            color = f"C{k}"
            deg, ml = zip(*curve, strict=True)
            ax.plot(deg, ml, color=color, label=f"fill {fill}")
            level = run["level_surface_vs_tilt"][fill]
            ax.plot([d for d, _ in level], [m for _, m in level], "--", color=color)
        ax.axhline(54.75, color="0.5", lw=0.8)
        ax.set_ylim(0, 100)
        ax.set_xlabel("tilt [deg]")
        ax.set_ylabel("out of the cup [ml]")
        ax.set_title(
            f"{run['liquid']}: tilted at {run['rate_deg_s']:g} deg/s about the lip "
            f"(dashed: level surface)",
            fontsize=9,
        )
        ax.legend(fontsize=8, loc="upper left")
    out = Path(paths[0]).with_name("pour_vs_tilt.png")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    print(out)


if __name__ == "__main__":
    main(sys.argv[1:])
