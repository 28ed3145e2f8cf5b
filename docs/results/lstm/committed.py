"""What the committed paper-000 campaign ran with, for the scripts beside it: its M0
(``learners/m0.npz``) and its ``--episodes`` and ``--seed`` (``campaign.json``), so that a
script pours the campaign's own contexts (``pour_again``)."""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path
from typing import Any

from cbmc.robots.scene import DEFAULT_GRASP, GRASPS
from cbmc.runner.evaluation.pours import pour_specs
from cbmc.runner.practice import calibrate, gip_batch, run_series

HERE = Path(__file__).parent
M0 = HERE / "learners" / "m0.npz"
POURS, SEED = 15, 1  # the committed campaign's --episodes and --seed


def pour_again(
    out: Path,
    containers: list[str],
    frame: str,
    options: tuple[tuple[str, Any], ...] = (),
    pours: int = POURS,
    gip: int = 0,
    workers: int = 1,
    learning_rate: float | None = None,
    calibrate_pours: int = 0,
    model: Path = M0,
    grasp: str = DEFAULT_GRASP,
    name: str | None = None,
) -> None:
    """M0 (or ``model``, its pours named after the file, ``model-2_wine-bottle_000``, or
    ``name``: ``m0`` for a model that stands in for the campaign's M0) pours
    the campaign's contexts in ``containers`` (ledger ``out/episodes.jsonl``, resumed), with
    the skill's ``options``. With ``gip`` practices: batch GiP per container as
    the campaign's (``gip_batch``, under ``out/gip/<container>/``; ``learning_rate``: the
    fine-tuning's, default the paper's) and the fine-tuned model pours them too
    (``gip-<container>_...``); with ``calibrate_pours`` as well, that model calibrated on as
    many practice contexts after GiP's (``calibrate``) pours them (``cal-<container>_...``).
    ``grasp``: where the hand holds the container from in every pour and practice
    (``cbmc.robots.scene.GRASPS``)."""
    ledger = out / "episodes.jsonl"

    def pour(prefix: str, weights: str | Path, chosen: list[str]) -> None:
        specs = pour_specs(prefix, "lstm", chosen, pours, SEED, str(weights), frame, options, grasp)
        run_series(specs, ledger, workers)

    pour(name or ("m0" if model == M0 else model.stem), model, containers)
    rate = {} if learning_rate is None else {"learning_rate": learning_rate}
    for c in containers if gip else ():
        folder = out / "gip" / c
        tuned = gip_batch(
            model, c, gip, folder, SEED, workers, frame=frame, options=options, grasp=grasp, **rate
        )
        pour(f"gip-{c}", tuned["model"], [c])
        if calibrate_pours:
            done = calibrate(
                tuned["model"], c, gip, calibrate_pours, folder, SEED, workers, frame=frame,
                options=options, grasp=grasp,
            )  # fmt: skip
            pour(f"cal-{c}", done["model"], [c])


def set_beside(ledger: Path, comparison: Path, against: str) -> None:
    """Each pour of ``ledger`` beside the same pour of ``against`` (``low_pour.py``)."""
    script = str(HERE / "low_pour.py")
    command = [sys.executable, script, str(ledger), str(comparison), "--against", against]
    subprocess.run(command, check=True)


def pour_again_parser(description: str) -> argparse.ArgumentParser:
    """The arguments every ``pour_again`` script takes: OUT, ``--containers`` (the bottles by
    default), ``--pours``, ``--gip``, ``--workers``, ``--frame``, ``--weights``,
    ``--grasp`` and ``--against``."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("out")
    parser.add_argument("--containers", default="narrow-neck-bottle,wine-bottle")
    parser.add_argument("--pours", type=int, default=POURS)
    parser.add_argument("--gip", type=int, default=0, help="practices per container for GiP")
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--frame", help="the pours' motion frame (default: pour-stream.yaml)")
    parser.add_argument(
        "--weights", type=Path, default=M0, help="the model that pours (default: the M0)"
    )
    parser.add_argument(
        "--grasp",
        choices=sorted(GRASPS),
        default=DEFAULT_GRASP,
        help="where the hand holds it from",
    )
    parser.add_argument(
        "--against",
        default=str(HERE / "episodes.jsonl.gz"),
        help="the ledger each pour is set beside (default: the committed campaign's)",
    )
    return parser
