"""The drinks campaign's results on the sequences a choice was not screened on: every
condition's drinks from paper 002's cup in sequences ``--from`` on (default 8: the
``-7states`` condition's range of states was chosen after a screen on sequences 0-7).

    python docs/results/phmm/held_out.py docs/results/phmm/episodes.jsonl.gz \
        docs/results/phmm/held-out.json --from 8
"""

from __future__ import annotations

import argparse
import gzip
import json

from cbmc.runner.evaluation.drinks import COMPARED, summarise


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("ledger")
    parser.add_argument("out")
    parser.add_argument("--from", dest="first", type=int, default=8)
    args = parser.parse_args()
    with gzip.open(args.ledger, "rt", encoding="utf-8") as f:
        lines = [json.loads(line) for line in f if line.strip()]
    kept = [line for line in lines if line["index"] >= args.first]
    learners = [name for name in COMPARED["phmm"] if any(x["learner"] == name for x in kept)]
    summary = summarise(kept, learners)
    report = {
        "made_by": f"python docs/results/phmm/held_out.py {args.ledger} {args.out} "
        f"--from {args.first}",
        "sequences_from": args.first,
        "by_learner": {name: block["all"] for name, block in summary["by_learner"].items()},
    }
    with open(args.out, "w", encoding="utf-8") as f:
        json.dump(report, f, indent=1)


if __name__ == "__main__":
    main()
