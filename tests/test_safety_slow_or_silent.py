"""Issue 26 point 10 (slow or silent elsewhere): the transcript reader is linear, nested JSON is
bounded, run names are escaped in the report, instruction-like interview text is flagged. Each
case generates its input here; the full-size measurements are in ``benchmarks/``."""

import time

from mad_data.interviews.segment import LineIndex, segment
from mad_data.interviews.transcript import read_transcript


def test_the_transcript_reader_counts_line_breaks_once(tmp_path):
    # one 4 MB answer, then 3,000 short turns: counting the lines before each turn again read
    # 12 GB of text (8 s here); bisecting line starts reads it once
    long = "**Speaker 2:**\nTell me about the drive.\n\n**Speaker 1:**\n" + "It was calm, " * 300_000 + "\n"
    short = "**Speaker 2:**\nWhy?\n\n**Speaker 1:**\nI slowed down.\n\n"
    path = tmp_path / "D01.txt"
    path.write_text(long + short * 3000, encoding="utf-8")
    start = time.perf_counter()
    units, _ = read_transcript(path)
    assert time.perf_counter() - start < 3.0
    assert len(units) == 3001
    lines = path.read_text(encoding="utf-8").splitlines()
    assert units[-1].text == "I slowed down." and units[-1].line == len(lines) - 1 == 18_004
    assert [u.line for u in units[:3]] == [5, 10, 16]


def test_segments_get_the_same_lines_with_a_line_index():
    text = "intro\n\n1. first\n2. second // third\n\nlast line\n"
    plain = segment(text, start=7)
    indexed = segment(text, start=7, lines=LineIndex(text))
    assert [(s.text, s.line) for s in indexed] == [(s.text, s.line) for s in plain]
    assert [s.line for s in plain] == [3, 4, 4, 6]
    assert [s.line for s in segment(text, start=7, first_line=10, lines=LineIndex(text))] == [12, 13, 13, 15]
