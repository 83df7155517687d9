"""The action mapping's accuracy on the hand-labelled units of the published interview spreadsheet.

    python benchmarks/demos_accuracy.py [--xlsx ../shared/data/driving-thinking/driving-thinking.xlsx]
                                        [--labels tests/data/labelled_units.jsonl]
                                        [--transcripts ../shared/data/interview-transcripts]
                                        [--transcript-labels tests/data/labelled_transcript_units.jsonl]
                                        [--misses]

Prints right / total per split: ``dev`` (drivers read while the lexicon was written), ``test``
(the first held-out drivers), ``fresh`` (the second held-out drivers), ``transcripts`` (the three
real interview transcripts, where the folder is there), and ``all``; ``--misses`` also lists every unit the mapping gets wrong with the hand label and the mapped action.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from mad_data.demos.accuracy import measure

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--xlsx", type=Path, default=ROOT.parent / "shared/data/driving-thinking/driving-thinking.xlsx")
    parser.add_argument("--labels", type=Path, default=ROOT / "tests/data/labelled_units.jsonl")
    parser.add_argument("--transcripts", type=Path, default=ROOT.parent / "shared/data/interview-transcripts")
    parser.add_argument("--transcript-labels", type=Path, default=ROOT / "tests/data/labelled_transcript_units.jsonl")
    parser.add_argument("--misses", action="store_true")
    args = parser.parse_args()
    folder = args.transcripts if args.transcripts.is_dir() else None
    result = measure(args.xlsx, args.labels, transcripts=folder, transcript_labels=args.transcript_labels)
    for split, (right, total) in result.figures().items():
        print(f"{split:11} {right:4d} / {total:<4d} {100 * right / total:5.1f} %")
    if args.misses:
        for split, unit_id, gold, got in result.misses:
            print(f"miss {split:5} {unit_id}: labelled {gold}, mapped {got}")


if __name__ == "__main__":
    main()
