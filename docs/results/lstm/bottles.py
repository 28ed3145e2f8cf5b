"""The bottles again with the plant's opening-limited outflow (``cbmc.robots.reservoir``: the
orifice law over the submerged part of the opening and, once the liquid covers it, Wallis's
flooding limit), each pour beside the committed campaign's, whose plant let a bottle past 90
degrees dump its body of liquid through the neck at up to litres a second.

1. ``episodes.jsonl``: M0 (``learners/m0.npz``) pours the campaign's contexts in
   ``--containers`` (the same names, fills and goals; resumed from the ledger).
2. With ``--gip N``: batch GiP per container as the campaign's (N of its practice contexts,
   under ``gip/<container>/``; ``--learning-rate``: the fine-tuning's, default the paper's
   1e-4), and the fine-tuned model pours the same contexts (``gip-<container>_...``); with
   ``--calibrate M`` that model, calibrated on M practice contexts after GiP's
   (``cbmc practice --calibrate``; ours), pours them too (``cal-<container>_...``).
3. ``against-campaign.json``: each pour beside the committed campaign's (``low_pour.py
   --against``). ``--frame``: another motion frame for every pour (``reach/``);
   ``--weights``: another model than M0 pours (and is the base of GiP); ``--grasp left``:
   the hand holds the container from its left in every pour and practice
   (``cbmc.robots.scene.GRASPS``).

    python docs/results/lstm/bottles.py docs/results/lstm/bottles --gip 12 --workers 2
"""

from __future__ import annotations

from pathlib import Path

from committed import pour_again, pour_again_parser, set_beside

from cbmc import arguments
from cbmc.runner.pour_trial import default_frame
from cbmc.runner.practice import skill_options


def main() -> None:
    parser = pour_again_parser(__doc__.splitlines()[0])
    parser.add_argument("--learning-rate", type=arguments.learning_rate, default=None)
    parser.add_argument("--calibrate", type=int, default=0, help="calibration practices")
    parser.add_argument("--finish-share", type=arguments.share, default=None)
    args = parser.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    options = skill_options(False, args.finish_share)
    pour_again(
        out,
        args.containers.split(","),
        str(args.frame or default_frame()),
        options,
        args.pours,
        args.gip,
        args.workers,
        args.learning_rate,
        args.calibrate,
        args.weights,
        args.grasp,
    )
    set_beside(out / "episodes.jsonl", out / "against-campaign.json", args.against)


if __name__ == "__main__":
    main()
