"""The action agreement of a ``[demos.llm]`` model with the hand labels (issue 22, points 3 and 6).

    python benchmarks/demos_llm_agreement.py --base-url URL --model NAME [--api-key-env OPENAI_API_KEY]
                                             [--timeout 60] [--max-tokens 400] [--cache DIR] [--limit N]
                                             [--xlsx ../shared/data/driving-thinking/driving-thinking.xlsx]
                                             [--labels tests/data/labelled_units.jsonl]
                                             [--transcripts ../shared/data/interview-transcripts]
                                             [--transcript-labels tests/data/labelled_transcript_units.jsonl]
                                             [--misses]

Asks the model for every hand-labelled unit of benchmarks/demos_accuracy.py (the spreadsheet's
splits, and the transcripts where the folder is there), as the build would (the same prompt, the
same checks, an answer that fails them falls back to the rules), and prints right / total per split,
the fallbacks with their reasons, and the rules' own agreement on the same units. Answers are cached
in ``--cache`` (default ``.mad-data-cache/llm`` here), so a second run is offline. Works with any
OpenAI-compatible endpoint (a hosted one, or a local server such as llama.cpp's or vLLM's). A bad
option is one ``error: ...`` line, exit 2.
"""

from __future__ import annotations

import argparse
import sys
from collections import Counter
from pathlib import Path

from pydantic import ValidationError

from mad_data.core.errors import InputError
from mad_data.core.options.demos import DemosSection
from mad_data.demos.accuracy import labelled, spreadsheet_labelled, transcript_units
from mad_data.demos.llm import PROMPT_SHA256, Client, llm_render
from mad_data.demos.structure import structure

ROOT = Path(__file__).resolve().parents[1]
_FLAGS = {"base_url": "--base-url", "model": "--model", "timeout_s": "--timeout", "max_tokens": "--max-tokens"}


def _arguments() -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--base-url", required=True)
    parser.add_argument("--model", required=True)
    parser.add_argument("--api-key-env", default=None)
    parser.add_argument("--timeout", type=float, default=60.0)
    parser.add_argument("--max-tokens", type=int, default=400)
    parser.add_argument("--cache", type=Path, default=Path(".mad-data-cache/llm"))
    parser.add_argument("--limit", type=int, default=None, help="only the first N labelled units")
    parser.add_argument("--xlsx", type=Path, default=ROOT.parent / "shared/data/driving-thinking/driving-thinking.xlsx")
    parser.add_argument("--labels", type=Path, default=ROOT / "tests/data/labelled_units.jsonl")
    parser.add_argument("--transcripts", type=Path, default=ROOT.parent / "shared/data/interview-transcripts")
    parser.add_argument("--transcript-labels", type=Path, default=ROOT / "tests/data/labelled_transcript_units.jsonl")
    parser.add_argument("--misses", action="store_true")
    return parser.parse_args()


def _options(args: argparse.Namespace) -> DemosSection:
    llm = {
        "enabled": True,
        "base_url": args.base_url,
        "model": args.model,
        "api_key_env": args.api_key_env,
        "timeout_s": args.timeout,
        "max_tokens": args.max_tokens,
    }
    try:
        return DemosSection.model_validate({"llm": llm})
    except ValidationError as exc:
        error = exc.errors()[0]
        flag = _FLAGS.get(str(error["loc"][-1]), "--base-url/--model")
        raise SystemExit(_fail(f"{flag}: {error['msg'].removeprefix('Value error, ')}")) from None


def _fail(message: str) -> int:
    print(f"error: {message}", file=sys.stderr)
    return 2


def _pairs(args: argparse.Namespace) -> list:
    pairs = spreadsheet_labelled(args.xlsx, args.labels)
    if args.transcripts.is_dir() and args.transcript_labels.is_file():
        pairs += labelled(transcript_units(args.transcripts), args.transcript_labels, "line")
    return pairs[: args.limit] if args.limit else pairs


def _line(name: str, right: int, total: int) -> str:
    return f"{name:11} {right:4d} / {total:<4d} {100 * right / total if total else 0:5.1f} %"


def main() -> int:
    args = _arguments()
    options = _options(args)
    try:
        pairs = _pairs(args)
        client = Client(options.llm, args.cache)
        right, rules_right, total = Counter(), Counter(), Counter()
        fallbacks: Counter = Counter()
        misses = []
        for row, unit in pairs:
            rules = structure(unit, options)
            outcome = llm_render(unit, unit.condition, rules, options, args.cache, client)
            if outcome.fallback:
                fallbacks[outcome.fallback.split(" (")[0].split(": ")[0]] += 1
                print(f"warning: {unit.unit_id}: fell back to the rules: {outcome.fallback}", file=sys.stderr)
            for split in (row["split"], "all"):
                total[split] += 1
                right[split] += outcome.action == row["action"]
                rules_right[split] += rules.action == row["action"]
            if outcome.action != row["action"]:
                misses.append((row["split"], unit.unit_id, row["action"], outcome.action))
    except InputError as exc:
        return _fail(str(exc))
    print(f"model {options.llm.model}, prompt sha256 {PROMPT_SHA256}, {client.asked} request(s), the rest cached")
    for split in total:
        print(_line(split, right[split], total[split]))
    print(f"fallbacks {sum(fallbacks.values()):6d} / {total['all']}")
    for reason, count in fallbacks.most_common():
        print(f"  {count:4d}  {reason}")
    print(_line("rules, all", rules_right["all"], total["all"]))
    if args.misses:
        for split, unit_id, gold, got in misses:
            print(f"miss {split:5} {unit_id}: labelled {gold}, answered {got}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
