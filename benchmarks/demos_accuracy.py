"""The action mapping's accuracy on the hand-labelled units of the published interview spreadsheet.

    python benchmarks/demos_accuracy.py [--xlsx ../shared/data/driving-thinking/driving-thinking.xlsx]
                                        [--labels tests/data/labelled_units.jsonl]
                                        [--zh-labels tests/data/labelled_units_zh.jsonl]
                                        [--heldout-labels tests/data/labelled_units_zh_heldout.jsonl]
                                        [--transcripts ../shared/data/interview-transcripts]
                                        [--transcript-labels tests/data/labelled_transcript_units.jsonl]
                                        [--misses] [--cv]

Prints right / total per split: ``dev`` (drivers read while the lexicon was written), ``test``
(the first held-out drivers), ``fresh`` (the second held-out drivers), ``zh`` (Chinese-only
units of the two Chinese sheets, ``--zh-labels``; ``--zh-labels ''`` leaves them out), ``zh-heldout`` (the
last 140 Chinese-only units of the sheet, ``--heldout-labels``: labelled from the text by a reader who
never ran the mapper, before any rule of the Chinese reading that followed, and never tuned on —
123 / 140 before those rules, 130 / 140 after; read its misses and it stops being held out), ``transcripts`` (the three
real interview transcripts, where the folder is there), and ``all``; ``--misses`` also lists every unit the mapping gets wrong with the hand label and the mapped action; ``--cv``
also prints the leave-one-driver-out estimate over the spreadsheet's labelled units (dev + test +
fresh), the weights chosen on the other drivers in each fold (``mad_data.demos.crossval``).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from mad_data.demos.accuracy import measure, spreadsheet_labelled
from mad_data.demos.crossval import cross_validate

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--xlsx", type=Path, default=ROOT.parent / "shared/data/driving-thinking/driving-thinking.xlsx")
    parser.add_argument("--labels", type=Path, default=ROOT / "tests/data/labelled_units.jsonl")
    parser.add_argument("--zh-labels", default=str(ROOT / "tests/data/labelled_units_zh.jsonl"))
    parser.add_argument("--heldout-labels", default=str(ROOT / "tests/data/labelled_units_zh_heldout.jsonl"))
    parser.add_argument("--transcripts", type=Path, default=ROOT.parent / "shared/data/interview-transcripts")
    parser.add_argument("--transcript-labels", type=Path, default=ROOT / "tests/data/labelled_transcript_units.jsonl")
    parser.add_argument("--misses", action="store_true")
    parser.add_argument("--cv", action="store_true")
    args = parser.parse_args()
    folder = args.transcripts if args.transcripts.is_dir() else None
    result = measure(
        args.xlsx,
        args.labels,
        transcripts=folder,
        transcript_labels=args.transcript_labels,
        zh_labels=args.zh_labels or None,
        heldout_labels=args.heldout_labels or None,
    )
    for split, (right, total) in result.figures().items():
        print(f"{split:11} {right:4d} / {total:<4d} {100 * right / total:5.1f} %")
    right, total = result.confident
    print(
        f"confident   {right:4d} / {total:<4d} {100 * right / max(total, 1):5.1f} % (mapped at or above demos.min_confidence)"
    )
    for split, (right, total) in result.confident_by_split.items():
        print(f"  confident {split:11} {right:4d} / {total:<4d} {100 * right / max(total, 1):5.1f} %")
    if args.misses:
        for split, unit_id, gold, got in result.misses:
            print(f"miss {split:5} {unit_id}: labelled {gold}, mapped {got}")
    if args.cv:
        cv = cross_validate(spreadsheet_labelled(args.xlsx, args.labels))
        print(f"leave-one-driver-out {cv.right:4d} / {cv.total:<4d} {100 * cv.share:5.1f} %", end=" ")
        print(f"(the defaults on all of them: {cv.defaults_right})")
        for setting, folds in cv.chosen.most_common():
            print(f"  chosen in {folds:2d} folds: {setting}")


if __name__ == "__main__":
    main()
