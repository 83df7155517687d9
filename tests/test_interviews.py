"""Interview readers: segmentation with spans, the spreadsheet layout, speaker-turn transcripts
(the sample's and real ones), JSONL, bilingual alignment."""

from __future__ import annotations

import json
import zipfile
from collections import Counter
from pathlib import Path

import pytest

from conftest import RAW, shared
from mad_data.core.driving_conditions import condition_named, condition_of_header, parse_condition
from mad_data.core.errors import InputError
from mad_data.interviews import (
    InterviewOptions,
    SegmentationOptions,
    read_interview_file,
    read_interviews,
    read_jsonl,
    read_transcript,
    read_xlsx,
    segment,
)
from mad_data.interviews.transcript import parse_transcript
from mad_data.sample import interviews as sample_interviews
from mad_data.sample.roster import roster

SEED = 20240624


def texts(segments):
    return [s.text for s in segments]


# --- segmentation ------------------------------------------------------------------------------


def test_segments_keep_exact_spans_and_markers():
    text = '"1. 先看左边\n2）再看右边 // 然后加速\n【掉头】慢慢转\n"'
    found = segment(text)
    assert texts(found) == ["先看左边", "再看右边", "然后加速", "慢慢转"]
    for s in found:
        assert text[s.start : s.end] == s.text
    assert [s.marker for s in found] == ["number", "number", "//", "heading"]
    assert [s.number for s in found] == ["1.", "2）", None, None]
    assert found[3].heading == "掉头"
    assert [s.line for s in found] == [1, 2, 2, 3]


def test_heading_alone_names_the_units_below_it():
    text = "【出停车场】\n1.先左再右\n2. 踩着刹车\n\n【路口转弯】\n1. 提前踩刹车"
    found = segment(text)
    assert texts(found) == ["先左再右", "踩着刹车", "提前踩刹车"]
    assert [s.heading for s in found] == ["出停车场", "出停车场", "路口转弯"]


def test_wrapped_line_continues_the_unit_unless_disabled():
    text = "3）如果远处有车，根据车速来判断，\n一般50米提前看。\nNext line"
    assert texts(segment(text)) == ["如果远处有车，根据车速来判断，\n一般50米提前看。", "Next line"]
    off = SegmentationOptions(join_continuations=False)
    assert texts(segment(text, off)) == ["如果远处有车，根据车速来判断，", "一般50米提前看。", "Next line"]
    assert texts(segment("a // b", SegmentationOptions(slashes=False))) == ["a // b"]


def test_inline_numbers_only_on_request():
    text = "习惯：1）先看左边 2）然后看右边；3）如果远处有车"
    assert len(segment(text)) == 1
    assert texts(segment(text, SegmentationOptions(inline_numbers=True))) == [
        "习惯：1）先看左边",
        "然后看右边；",
        "如果远处有车",
    ]


def test_decimal_numbers_are_not_item_numbers():
    assert texts(segment("1.5 m behind the car")) == ["1.5 m behind the car"]


def test_conditions_from_headers_questions_and_names():
    assert condition_of_header("转弯 Turning") == "turning"
    assert condition_of_header("掉头 U-turning") == "u_turn"
    assert condition_of_header("稳速直行") == "steady_straight"
    assert condition_named("Let me pause here. This is you making a U-turn. Can you walk me through it?") == "u_turn"
    assert condition_named("视频放到直行加速这一段了。") == "straight_accelerating"
    assert condition_named("How was the weather?") is None
    assert parse_condition("crossing an intersection") == "crossing_intersection"
    assert parse_condition("lane_change_overtake") == "lane_change_overtake"


# --- the sample study's transcripts --------------------------------------------------------------


@pytest.fixture(scope="module")
def sample_units():
    units, warnings = read_interviews(RAW / "interviews")
    return units, warnings


def test_sample_units_match_the_generator(sample_units):
    """Every decision process the generator wrote is read back, with its condition and, in
    bilingual files, aligned with its Chinese original."""
    units, warnings = sample_units
    assert warnings == []
    for driver in roster():
        truth = sample_interviews._build(driver, SEED)
        mine = [
            u
            for u in units
            if u.driver_id == driver.driver_id and u.condition is not None and u.text_en in {t.en for t in truth.units}
        ]
        assert [(u.text_en, u.condition) for u in mine] == [(t.en, t.condition) for t in truth.units]
        if truth.bilingual:
            assert [u.text_zh for u in mine] == [t.zh for t in truth.units]
            assert {u.alignment for u in mine} == {"aligned"}


def test_sample_spans_lines_and_questions(sample_units):
    units, _ = sample_units
    for u in units:
        text = (RAW / u.source).read_text(encoding="utf-8")
        assert text[u.span_start : u.span_end] == u.text
        assert text.count("\n", 0, u.span_start) + 1 == u.line
        if u.zh_span_start is not None:
            assert text[u.zh_span_start : u.zh_span_end] == u.text_zh
    d03 = [u for u in units if u.driver_id == "D03" and u.condition == "crossing_intersection"]
    assert [u.marker for u in d03] == ["start", "//", "//"]
    assert d03[0].unit_id == "interviews/D03.txt#L82.1"
    assert d03[0].question == "I see. Here you were crossing an intersection. Why did you drive the way you did?"
    assert d03[0].speaker == "Speaker 1"  # in D03 the interviewer is Speaker 2
    closing = [u for u in units if u.driver_id == "D03" and u.text == "Thank you."]
    assert closing and closing[0].condition is None  # the closing remark ends the last condition


def test_sample_interviewer_is_found_in_every_file():
    for driver in roster():
        truth = sample_interviews._build(driver, SEED)
        transcript = parse_transcript("x", (RAW / "interviews" / f"{driver.driver_id}.txt").read_text(encoding="utf-8"))
        from mad_data.interviews.transcript import assign_roles

        assert assign_roles(transcript, InterviewOptions()) == []
        askers = {t.speaker for t in transcript.turns if t.role == "interviewer"}
        assert askers == {f"Speaker {truth.interviewer}"}


# --- real transcripts ----------------------------------------------------------------------------


def test_real_transcript_headers_and_roles():
    folder = shared("interview-transcripts")
    p10 = parse_transcript("p10", (folder / "optimised_P10-A-1.txt").read_text(encoding="utf-8"))
    assert p10.header.title == "Translated Conversation"
    assert p10.header.started == "2024-08-15T18:31"
    assert p10.header.duration_s == 1 * 3600 + 19 * 60 + 33
    assert p10.header.keywords[:3] == ("Driving", "habits", "driver")
    p12 = parse_transcript("p12", (folder / "optimised_P12-A-1.txt").read_text(encoding="utf-8"))
    assert p12.header.duration_s == 59 * 60 + 29
    p04 = parse_transcript("p04", (folder / "optimised_P04-A-1.txt").read_text(encoding="utf-8"))
    assert p04.header.started is None and p04.header.keywords[0] == "Braking"  # this file has no date line
    styles = Counter(t.style for t in p10.turns)
    assert set(styles) == {"bold-own", "plain-own", "plain-inline", "bold-inline"}


def test_real_transcripts_find_the_interviewee_per_block():
    folder = shared("interview-transcripts")
    units, notes = read_transcript(folder / "optimised_P10-A-1.txt")
    # lines 821-869 are a chunk in which the speaker numbers are swapped: Speaker 2 asks there
    assert notes[0] == f"{folder / 'optimised_P10-A-1.txt'}:821: Speaker 2 asks the questions in lines 821-869"
    # and two questions move on to moments the condition table does not name: their answers get none
    assert [n.split(":")[1] for n in notes[1:]] == ["165", "1099"]
    assert "names no driving condition the phrase table knows: optimised_P10-A-1.txt#L169.1 get none" in notes[1]
    assert next(u for u in units if u.unit_id == "optimised_P10-A-1.txt#L169.1").condition is None
    speakers = Counter(u.speaker for u in units)
    assert speakers["Speaker 2"] > 150 and speakers["Driver"] == 9 and speakers["Person 2"] == 11
    assert all(u.speaker == "Speaker 1" for u in units if 821 <= u.line <= 869)
    text = (folder / "optimised_P10-A-1.txt").read_text(encoding="utf-8")
    for u in units:
        assert text[u.span_start : u.span_end] == u.text
        assert u.driver_id == "P10" and u.language == "en" and u.question
    for name in ("optimised_P04-A-1.txt", "optimised_P12-A-1.txt"):
        units, notes = read_transcript(folder / name)
        assert all("names no driving condition" in n for n in notes) and len(units) > 150
        assert {u.speaker for u in units} <= {"Speaker 2", "Driver"}
    # a question naming a condition sets it for the answers that follow
    turning = [u for u in units if u.condition == "turning"]
    assert turning and all(u.question for u in turning)


def test_forced_interviewer_and_unreadable_files(tmp_path):
    path = tmp_path / "D01.txt"
    path.write_text(
        "Speaker 1: Hello?\nSpeaker 2: Hi.\nSpeaker 1: How do you turn right?\nSpeaker 2: I slow down.\n",
        encoding="utf-8",
    )
    units, _ = read_transcript(path)
    assert [u.text for u in units] == ["Hi.", "I slow down."]
    assert units[1].condition == "turning"
    forced, _ = read_transcript(path, InterviewOptions(interviewer="Speaker 2"))
    assert [u.text for u in forced] == ["Hello?", "How do you turn right?"]
    (tmp_path / "D02.txt").write_text("no turns here\n", encoding="utf-8")
    with pytest.raises(InputError, match="no speaker turns"):
        read_transcript(tmp_path / "D02.txt")
    (tmp_path / "D03.txt").write_text("Speaker 1: one\nSpeaker 1: two\n", encoding="utf-8")
    with pytest.raises(InputError, match="cannot tell the interviewer") as info:
        read_transcript(tmp_path / "D03.txt")
    assert info.value.line == 1
    (tmp_path / "D04.txt").write_bytes(b"Speaker 1: \xff\n")
    with pytest.raises(InputError, match="not UTF-8"):
        read_transcript(tmp_path / "D04.txt")
    (tmp_path / "notes.txt").write_text("Speaker 1: a?\nSpeaker 2: b\n", encoding="utf-8")
    with pytest.raises(InputError, match="no driver id"):
        read_transcript(tmp_path / "notes.txt")


# --- the interview dataset's spreadsheet -------------------------------------------------------


@pytest.fixture(scope="module")
def xlsx_units():
    path = shared("driving-thinking", "driving-thinking.xlsx")
    return path, *read_xlsx(path)


def test_xlsx_reads_all_three_sheets_with_cells_and_spans(xlsx_units):
    path, units, warnings = xlsx_units
    sheets = Counter(u.sheet for u in units)
    assert set(sheets) == {"Original Interview ver.", "Supplementary ver.", "Bilingual ver."}
    assert len({u.driver_id for u in units}) == 24
    assert warnings == ["driving-thinking.xlsx: Bilingual ver.!A4: read 'oridinary' as 'ordinary'"]
    groups = {(u.driver_id, u.group) for u in units}
    assert ("D02", "ordinary") in groups and ("D08", "professional") in groups and ("D11", "professional") in groups
    import openpyxl

    book = openpyxl.load_workbook(path, read_only=True, data_only=True)
    cells = {}
    for u in units:
        key = (u.sheet, u.cell)
        if key not in cells:
            cells[key] = book[u.sheet][u.cell].value
        assert cells[key][u.span_start : u.span_end] == u.text
        if u.zh_cell:
            zh = book[u.sheet][u.zh_cell].value
            assert zh[u.zh_span_start : u.zh_span_end] == u.text_zh
    book.close()
    assert len({u.unit_id for u in units}) == len(units)


def test_xlsx_first_cell_of_each_sheet(xlsx_units):
    _, units, _ = xlsx_units
    first = {u.sheet: u for u in reversed(units)}
    original = [u for u in units if u.sheet == "Original Interview ver." and u.cell == "B2"]
    assert [u.text for u in original] == [
        "先踩刹车，刹车慢下来再打方向盘；分左右转向情况，弯中间会补油。",
        "回方向习惯慢一些，靠着轮胎带着方向盘回，根据车速，一般单手搓。",
        "先车头探出去，便于观察直行的机动车和非机动车。",
    ]
    assert original[0].alignment == "chinese_only" and original[0].condition == "turning"
    c3 = [u for u in units if u.sheet == "Bilingual ver." and u.cell == "C3"]
    assert len(c3) == 3 and {u.alignment for u in c3} == {"aligned"}
    assert c3[0].text.startswith("First, apply the brakes") and c3[0].text_zh.startswith("先踩刹车")
    assert c3[0].zh_cell == "B3" and c3[1].marker == "line"
    assert first["Bilingual ver."].driver_id == "D01"


def test_xlsx_bilingual_alignment_says_when_it_does_not_align(xlsx_units):
    _, units, _ = xlsx_units
    k3 = [u for u in units if u.sheet == "Bilingual ver." and u.cell in ("J3", "K3")]
    assert {u.alignment for u in k3} == {"unaligned: 3 Chinese unit(s), 1 English unit(s)"}
    assert Counter(u.language for u in k3) == {"zh": 3, "en": 1}
    c15 = [u for u in units if u.sheet == "Bilingual ver." and u.cell == "C15"]
    assert len(c15) == 12 and {u.alignment for u in c15} == {"aligned (English heading lines read as headings)"}
    assert c15[0].heading == "Exiting Parking Lots" and c15[0].text_zh == "先左再右，看对面，习惯。"
    bilingual = Counter(u.alignment.split(":")[0].split(" (")[0] for u in units if u.sheet == "Bilingual ver.")
    assert bilingual["aligned"] == 238 and bilingual["unaligned"] == 45
    unaligned_cells = {
        u.cell
        for u in units
        if u.sheet == "Bilingual ver." and u.alignment.startswith("unaligned") and u.language == "en"
    }
    assert unaligned_cells == {"K3", "C5", "G11", "M11", "C13", "E13", "C25", "K25"}
    g16 = [u for u in units if u.sheet == "Bilingual ver." and u.cell == "G16"]
    assert {u.alignment for u in g16} == {"aligned (without joining continued lines)"} and len(g16) == 4
    whole, _ = read_xlsx(shared("driving-thinking", "driving-thinking.xlsx"), InterviewOptions(unaligned="whole_cell"))
    k3 = [u for u in whole if u.sheet == "Bilingual ver." and u.cell == "K3"]
    assert len(k3) == 1 and k3[0].alignment.startswith("whole_cell: 3 Chinese") and k3[0].text_zh.startswith("不会让车")


def test_xlsx_limits_and_damaged_files(tmp_path):
    path = shared("driving-thinking", "driving-thinking.xlsx")
    with pytest.raises(InputError, match="max_cells"):
        read_xlsx(path, InterviewOptions(max_cells=100))
    with pytest.raises(InputError, match="max_file_bytes"):
        read_xlsx(path, InterviewOptions(max_file_bytes=1000))
    bad = tmp_path / "bad.xlsx"
    bad.write_bytes(b"not a zip")
    with pytest.raises(InputError, match="not a zip"):
        read_xlsx(bad)
    broken = tmp_path / "broken.xlsx"
    with zipfile.ZipFile(broken, "w") as archive:
        archive.writestr("hello.txt", "x")
    with pytest.raises(InputError, match="cannot open the workbook"):
        read_xlsx(broken)


def test_xlsx_unknown_condition_header_names_the_cell(tmp_path):
    openpyxl = pytest.importorskip("openpyxl")
    book = openpyxl.Workbook()
    sheet = book.active
    sheet.title = "S"
    sheet.append(["司机编号", "转弯", "倒车入库"])
    sheet.append(["D01（普通司机）", "先减速", "慢慢倒"])
    book.save(tmp_path / "t.xlsx")
    with pytest.raises(InputError) as info:
        read_xlsx(tmp_path / "t.xlsx")
    assert str(info.value).endswith(
        "S!C1: unknown driving condition '倒车入库'; expected one of "
        "['turning', 'entering_main_road', 'steady_straight', 'straight_accelerating', "
        "'lane_change_overtake', 'u_turn', 'crossing_intersection']"
    )
    sheet["C1"] = "掉头"
    sheet.append(["oops", "x"])
    book.save(tmp_path / "t.xlsx")
    with pytest.raises(InputError, match=r"S!A3: expected a driver id"):
        read_xlsx(tmp_path / "t.xlsx")


# --- JSONL ---------------------------------------------------------------------------------------


def test_jsonl_units_and_errors(tmp_path):
    path = tmp_path / "units.jsonl"
    rows = [
        {"driver_id": "D01", "text": "I slowed down.", "condition": "掉头"},
        {"driver_id": "D02", "text": "先减速", "condition": "turning", "id": "x1"},
    ]
    path.write_text(
        "# study units\n" + "\n".join(json.dumps(r, ensure_ascii=False) for r in rows) + "\n\n", encoding="utf-8"
    )
    units, _ = read_interview_file(path)
    assert [(u.unit_id, u.condition, u.language, u.line) for u in units] == [
        ("units.jsonl#L2", "u_turn", "en", 2),
        ("units.jsonl#x1", "turning", "zh", 3),
    ]
    for bad, message in (
        (b'{"driver_id": "D01"}', "text: expected a non-empty string"),
        (b'{"driver_id": "D01", "text": "x", "condition": "parking"}', "unknown driving condition"),
        (b'{"driver_id": "D01", "text": "x", "mood": 1}', "unknown field"),
        (b'{"driver_id": "D01", "text": "x"', "not valid JSON"),
    ):
        path.write_bytes(b'{"driver_id": "D01", "text": "fine"}\n' + bad + b"\n")
        with pytest.raises(InputError, match=message) as info:
            read_jsonl(path)
        assert info.value.line == 2


def test_folder_reader_skips_other_files(tmp_path):
    (tmp_path / "D01.txt").write_text("Speaker 1: How do you turn right?\nSpeaker 2: I slow down.\n", encoding="utf-8")
    (tmp_path / "notes.md").write_text("x", encoding="utf-8")
    units, warnings = read_interviews(tmp_path, prefix="interviews")
    assert [u.unit_id for u in units] == ["interviews/D01.txt#L2.1"]
    assert len(warnings) == 1 and "notes.md: not an interview format" in warnings[0]
    with pytest.raises(InputError, match="not an interview format"):
        read_interview_file(tmp_path / "notes.md")
    with pytest.raises(InputError, match="interview folder not found"):
        read_interviews(Path(tmp_path / "missing"))


def test_options_from_the_study_config():
    from mad_data.core.options.demos import DemosSection, demos_options
    from mad_data.interviews import interview_options
    from mad_data.study_plan.config import load_config

    config = load_config(RAW)
    options = interview_options(config)
    assert isinstance(options, InterviewOptions) and options.folder == "interviews"
    assert options.interviewer == "auto" and options.segmentation.join_continuations is True
    assert isinstance(demos_options(config), DemosSection) and demos_options(config).k_risky == 4
    with pytest.raises(Exception, match="extra"):
        InterviewOptions(folder="x", interviewr="Speaker 1")
