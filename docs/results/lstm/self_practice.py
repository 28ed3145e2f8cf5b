"""M0 practised in its own training containers and fine-tuned on what it did there (ours,
beyond paper 000), then Table I again: GiP's relabelling (Sec. III-B) used against exposure
bias instead of for a new container.

M0 is trained on demonstrations: in closed loop it sees its own tilts and the plant's
volumes, and stops 13-19 ml short at high fills (docs/results.md, "Paper 000"). Here it
pours ``--pours`` practices in each of the nine containers of its training set
(``cbmc.runner.practice.practice_specs``: fills and goals drawn as the evaluation's, from
the practices' own random stream), each relabelled with what it poured (v_desired := the
scale's final reading), and is fine-tuned on the demonstrations together with them
(``--epochs`` at ``--learning-rate``; the last epoch kept). No evaluation container and no
evaluation context is used before Table I: the similar containers, the 15 contexts each of
the campaign, poured by the fine-tuned model. The committed M0's pours with the same code
(``finish/episodes.jsonl``) are the comparison.

With ``--gip N``, Table III after batch GiP too: the fine-tuned model practises N pours in
each novel container and is fine-tuned on them as the campaign does (``gip_batch``: the
paper's learning rate and epochs, the campaign's practice contexts), then pours the
campaign's 15 contexts there; the practices are its pours before GiP.

Steps resume (ledgers, the model files). Writes under OUT: ``practice.jsonl`` and
``practice.h5`` (the practice recordings, one sequence data set), ``model.npz``,
``episodes.jsonl``, ``gip/<container>/`` and ``gip-episodes.jsonl`` (with ``--gip``) and
``self-practice.json``.

    python docs/results/lstm/self_practice.py docs/results/lstm/finish/episodes.jsonl \
        docs/results/lstm/self-practice --pours 8 --workers 2 [--gip 12]
"""

from __future__ import annotations

import argparse
import json
import shutil
from pathlib import Path
from typing import Any

from committed import M0, POURS, SEED

from cbmc.data import sequence_set
from cbmc.learners.sequence_set import read_sequence_set, write_sequence_set
from cbmc.runner.evaluation.campaign import read_ledger
from cbmc.runner.evaluation.pours import (
    NOVEL,
    SIMILAR,
    by_container,
    mean_over,
    pour_specs,
    pour_stats,
)
from cbmc.runner.pour_trial import default_frame
from cbmc.runner.practice import fine_tune, gip_batch, practice_specs, recordings, run_series

STYLE = "paper000"  # M0's training pours (cbmc.runner.evaluation.pours.train_m0)


def bundle(
    lines: list[dict[str, Any]], where: Path, made_by: str = "docs/results/lstm/self_practice.py"
) -> Path:
    """The practice recordings of ``lines`` in one file, ``where/practice.h5``; the single
    recordings under ``where/recordings`` go once it is written."""
    path = where / "practice.h5"
    if not path.exists():
        attrs = {"rate_hz": 60.0, "made_by": made_by}
        write_sequence_set(path, recordings(lines), attrs)
    shutil.rmtree(where / "recordings", ignore_errors=True)
    return path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("baseline", help="the committed M0's Table I pours with this code")
    parser.add_argument("out")
    parser.add_argument("--pours", type=int, default=8, help="practices per container")
    parser.add_argument("--epochs", type=int, default=30)
    parser.add_argument("--learning-rate", type=float, default=1e-3)
    parser.add_argument("--gip", type=int, default=0, help="practices per novel container")
    parser.add_argument("--workers", type=int, default=1)
    args = parser.parse_args()
    out = Path(args.out)
    demos = [p for p in read_sequence_set(sequence_set()).pours if p.attrs.get("style") == STYLE]
    containers = sorted({str(p.attrs["container"]) for p in demos})
    specs = [s for c in containers for s in practice_specs(c, args.pours, str(M0), out, SEED)]
    practice = run_series(specs, out / "practice.jsonl", args.workers)
    practised = read_sequence_set(bundle(practice, out)).pours
    model = out / "model.npz"
    if not model.exists():
        provenance = {
            "self_practice": {"containers": containers, "pours_per_container": args.pours},
            "demonstrations": len(demos),
        }
        fine_tune(M0, [*demos, *practised], model, provenance, args.learning_rate, args.epochs)
    table = pour_specs("self", "lstm", SIMILAR, POURS, SEED, str(model), default_frame())
    lines = run_series(table, out / "episodes.jsonl", args.workers)
    baseline = list(read_ledger(Path(args.baseline)).values())
    tables = {"m0": by_container(baseline, "m0"), "self_practised": by_container(lines, "self")}
    report = {
        "made_by": f"python docs/results/lstm/self_practice.py {args.baseline} {args.out} "
        f"--pours {args.pours} --epochs {args.epochs} --learning-rate {args.learning_rate} "
        f"--workers {args.workers}",
        "base_model": str(M0.relative_to(Path(__file__).parents[3])),
        "practice_containers": containers,
        "practice": pour_stats(practice),
        "practice_failed_to_run": len(specs) - len(practice),
        "fine_tuning": {"epochs": args.epochs, "learning_rate": args.learning_rate},
        "table1": tables,
        "similar_mean_abs_error_ml": {k: mean_over(t, SIMILAR[1:]) for k, t in tables.items()},
    }
    if args.gip:
        report["made_by"] += f" --gip {args.gip}"
        frame = default_frame()
        gip, practised_in = {}, {}
        for c in NOVEL:
            gip[c] = gip_batch(model, c, args.gip, out / "gip" / c, SEED, args.workers, frame=frame)
            practised_in[c] = list(read_ledger(out / "gip" / c / "practice.jsonl").values())
            bundle(practised_in[c], out / "gip" / c)
        after = [
            spec
            for c in NOVEL
            for spec in pour_specs(f"gip-{c}", "lstm", (c,), POURS, SEED, gip[c]["model"], frame)
        ]
        done = run_series(after, out / "gip-episodes.jsonl", args.workers)
        report["table3"] = {
            c: {
                "before_gip_practice": pour_stats(practised_in[c]),
                "after_gip": pour_stats([x for x in done if x["container"] == c]),
            }
            for c in NOVEL
        }
        report["novel_after_gip_mean_abs_error_ml"] = mean_over(
            {c: t["after_gip"] for c, t in report["table3"].items()}, NOVEL
        )
    (out / "self-practice.json").write_text(json.dumps(report, indent=1) + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
