"""The synthetic interview transcripts: deterministic, well-formed, and shaped like the study's."""

from __future__ import annotations

import datetime as dt
import pathlib
import re
from collections import Counter

import pytest

from mad_data.sample import interviews
from mad_data.sample.interviews import (
    BILINGUAL_DRIVERS,
    CONDITIONS,
    TRANSLATION_PREFIX,
    render_interview,
    write_interviews,
)
from mad_data.sample.roster import roster

SEED = 20240624
REAL_TRANSCRIPTS = pathlib.Path(__file__).resolve().parents[1] / "../shared/data/interview-transcripts"

OWN_LINE = re.compile(r"^\*\*Speaker ([12]):\*\*$")
INLINE = re.compile(r"^Speaker ([12]): (.+)$")
HAN = re.compile(r"[\u3400-\u4dbf\u4e00-\u9fff]")
ANY_CJK = re.compile(
    r"[\u2e80-\u2fff\u3000-\u303f\u3040-\u30ff\u3400-\u4dbf\u4e00-\u9fff"
    r"\uac00-\ud7af\uff00-\uffef]"
)
DATE_LINE = re.compile(
    r"^\*\*(\w+) (\d{1,2}), (2024), (\d{1,2}):(\d\d) (AM|PM) \| "
    r"1 hour (\d{1,2}) minutes? (\d{1,2}) seconds?\*\*$"
)


def parse(text: str) -> tuple[list[str], list[tuple[int, list[str], str]]]:
    """Split a transcript into header blocks and (speaker, lines, marker style) turns."""
    head, sep, body = text.partition("\n\n**Transcript:**\n\n")
    assert sep, "no **Transcript:** block"
    turns = []
    for block in body.rstrip("\n").split("\n\n"):
        first, *rest = block.split("\n")
        if m := OWN_LINE.match(first):
            turns.append((int(m.group(1)), rest, "own-line"))
        elif m := INLINE.match(first):
            turns.append((int(m.group(1)), [m.group(2), *rest], "inline"))
        else:
            raise AssertionError(f"block does not start with a speaker marker: {first!r}")
    return head.split("\n\n"), turns


def segment_marker(line: str) -> str | None:
    """The numbering or heading bracket a decision process line starts with, if any."""
    m = re.match(r"^(\d[.)）]|【)", line)
    return m.group(0) if m else None


def interviewer_of(turns) -> int:
    """The speaker asking the questions."""
    asks = Counter()
    for speaker, lines, _ in turns:
        asks[speaker] += sum(line.count("?") + line.count("？") for line in lines)
    (top, n_top), (_, n_other) = asks.most_common(2)
    assert n_top > 3 * n_other
    return top


@pytest.fixture(scope="module")
def drivers():
    return roster(SEED)


@pytest.fixture(scope="module")
def written(tmp_path_factory, drivers):
    folder = tmp_path_factory.mktemp("interviews")
    names = write_interviews(folder, drivers, seed=SEED)
    return folder, names


@pytest.fixture(scope="module")
def texts(written):
    folder, names = written
    return {name[:-4]: (folder / name).read_bytes().decode("utf-8") for name in names}


def test_conditions_table():
    assert [key for key, _, _ in CONDITIONS] == [
        "turning",
        "entering_main_road",
        "steady_straight",
        "straight_accelerating",
        "lane_change_overtake",
        "u_turn",
        "crossing_intersection",
    ]
    assert CONDITIONS[1][1:] == ("entering the main road", "驶入主路")
    assert CONDITIONS[5][1:] == ("making a U-turn", "掉头")
    assert all(HAN.search(zh) and not HAN.search(en) for _, en, zh in CONDITIONS)


def test_bilingual_roster():
    assert sorted(BILINGUAL_DRIVERS) == ["D02", "D05", "D08", "D11", "D14", "D17", "D20", "D23"]


def test_same_bytes_every_time(tmp_path, drivers, written):
    folder, names = written
    again = write_interviews(tmp_path, drivers, seed=SEED)
    assert again == names
    for name in names:
        assert (tmp_path / name).read_bytes() == (folder / name).read_bytes()
    d05 = drivers[4]
    assert render_interview(d05, SEED) == render_interview(d05, SEED)
    assert render_interview(d05, SEED) != render_interview(d05, SEED + 1)
    # the text of one driver does not depend on who else is in the list
    write_interviews(tmp_path / "one", [d05], seed=SEED)
    assert (tmp_path / "one" / "D05.txt").read_bytes() == (folder / "D05.txt").read_bytes()


def test_file_names_and_line_ends(written, texts):
    folder, names = written
    assert names == [f"D{n:02d}.txt" for n in range(1, 25)]
    assert sorted(p.name for p in folder.iterdir()) == names
    for text in texts.values():
        assert text.endswith("\n") and not text.endswith("\n\n")
        assert "\r" not in text and "\n\n\n" not in text


def test_header(texts):
    for driver_id, text in texts.items():
        head, _ = parse(text)
        assert len(head) == 3, driver_id
        title, date_line, keywords = head
        assert re.fullmatch(r"\*\*[A-Z][^*\n]+:\*\*", title)
        m = DATE_LINE.match(date_line)
        assert m, date_line
        month = interviews._MONTHS.index(m.group(1)) + 1
        day = dt.date(2024, month, int(m.group(2)))
        assert dt.date(2024, 6, 3) <= day <= dt.date(2024, 6, 18) and day.weekday() < 5
        assert 30 <= int(m.group(7)) <= 59 and int(m.group(8)) <= 59
        kw_marker, kw_line = keywords.split("\n")
        assert kw_marker == "**Keywords:**"
        assert 10 <= len(kw_line.split(", ")) <= 14
    # the date follows the driver index: two interviews a day
    assert DATE_LINE.match(parse(texts["D01"])[0][1]).group(2) == "3"
    assert DATE_LINE.match(parse(texts["D02"])[0][1]).group(2) == "3"
    assert DATE_LINE.match(parse(texts["D03"])[0][1]).group(2) == "4"
    assert DATE_LINE.match(parse(texts["D24"])[0][1]).group(2) == "18"


def test_interviewer_names_all_seven_conditions_in_order(texts):
    for driver_id, text in texts.items():
        _, turns = parse(text)
        who = interviewer_of(turns)
        asked = "\n".join(line for speaker, lines, _ in turns if speaker == who for line in lines)
        answered = "\n".join(line for speaker, lines, _ in turns if speaker != who for line in lines)
        positions = [asked.find(en) for _, en, _ in CONDITIONS]
        assert all(p >= 0 for p in positions), (driver_id, positions)
        assert positions == sorted(positions), driver_id
        if driver_id in BILINGUAL_DRIVERS:
            assert all(zh in asked for _, _, zh in CONDITIONS), driver_id
        # small talk first: microphone check and consent before the first condition
        first_condition = asked.find(CONDITIONS[0][1])
        assert re.search(r"hear me|microphone|recorder", asked[:first_condition])
        assert re.search(r"recorded|recording", asked[:first_condition])
        assert len(answered) > 1000


def test_bilingual_files_pair_every_chinese_line(texts):
    for driver_id, text in texts.items():
        _, turns = parse(text)
        if driver_id in BILINGUAL_DRIVERS:
            assert len(HAN.findall(text)) > 500
            assert text.count("\n" + TRANSLATION_PREFIX) >= 25
            for _, lines, _ in turns:
                assert len(lines) % 2 == 0
                for zh, en in zip(lines[::2], lines[1::2], strict=True):
                    assert HAN.search(zh) and not zh.startswith(TRANSLATION_PREFIX)
                    assert en.startswith(TRANSLATION_PREFIX) and not HAN.search(en)
                    # same segmentation markers on both sides
                    assert zh.count(" // ") == en.count(" // ")
                    assert segment_marker(zh) == segment_marker(en[len(TRANSLATION_PREFIX) :])
        else:
            assert ANY_CJK.search(text) is None, driver_id
            assert TRANSLATION_PREFIX.strip() not in text, driver_id


def test_marker_styles_and_interviewer_numbers_vary(texts):
    styles, interviewers = Counter(), Counter()
    for driver_id, text in texts.items():
        _, turns = parse(text)
        per_file = {style for _, _, style in turns}
        assert len(per_file) == 1, driver_id  # one marker style per file
        styles[per_file.pop()] += 1
        interviewers[interviewer_of(turns)] += 1
        assert {speaker for speaker, _, _ in turns} == {1, 2}
    assert set(styles) == {"own-line", "inline"} and min(styles.values()) >= 5
    assert set(interviewers) == {1, 2} and min(interviewers.values()) >= 5


def test_separators_vary(texts):
    english = "\n".join(t for d, t in texts.items() if d not in BILINGUAL_DRIVERS)
    chinese = "\n".join(t for d, t in texts.items() if d in BILINGUAL_DRIVERS)
    for pattern in (r" // ", r"(?m)^(Speaker [12]: )?1\. ", r"(?m)^(Speaker [12]: )?1\) "):
        assert re.search(pattern, english), pattern
    for pattern in (
        r"(?m)^(Speaker [12]: )?1）",
        r"(?m)^(Speaker [12]: )?【[^】]+】",
        r"(?m)^English Translation: 【[^】]+】[A-Z]",
    ):
        assert re.search(pattern, chinese), pattern


def test_sizes(written):
    folder, names = written
    sizes = {name: (folder / name).stat().st_size for name in names}
    assert 40_000 <= sum(sizes.values()) <= 150_000
    for name, size in sizes.items():
        limit = 11_000 if name[:3] in BILINGUAL_DRIVERS else 6_000
        assert 2_500 <= size <= limit, (name, size)


def test_decision_processes_follow_the_driving_style(drivers, texts):
    actions = set(interviews.ACTIONS)
    for driver in drivers:
        plan = interviews._build(driver, SEED)
        text = texts[driver.driver_id]
        per_condition = Counter(u.condition for u in plan.units)
        assert set(per_condition) == {key for key, _, _ in CONDITIONS}
        assert all(1 <= n <= 4 for n in per_condition.values()), driver.driver_id
        assert {u.action for u in plan.units} <= actions
        for unit in plan.units:
            assert unit.en in text
            assert (unit.zh in text) == (driver.driver_id in BILINGUAL_DRIVERS)
        styles = Counter(u.style for u in plan.units)
        if driver.drives == "risky":
            assert styles["cautious"] == 0 and styles["risky"] > styles["neutral"]
        elif driver.drives == "cautious":
            assert styles["risky"] == 0 and styles["cautious"] > styles["neutral"]
    # across the cohort, every framework action shows up in some answer
    seen = {u.action for d in drivers for u in interviews._build(d, SEED).units}
    assert seen == actions


def test_risky_and_cautious_cues_in_the_words(texts):
    risky_cue = re.compile(
        r"impatient|make it|small gap|gap was tight|put my foot down|slow car|"
        r"plenty of throttle|didn't lift off|cut across|nipped|go for it|"
        r"risk it|before it changed|hate stopping|get going|squeez|slipped",
        re.I,
    )
    cautious_cue = re.compile(
        r"mirrors? twice|pedestrians come first|gave way|give way|"
        r"three seconds|safer|slowed down early|proper (one|gap)|gentl|"
        r"worth the risk|I'd rather|generous distance|frighten|let it pass|"
        r"let them|let it go|react|watched them|full stop|no prize",
        re.I,
    )

    def cues(driver_id):
        text = texts[driver_id]
        return len(risky_cue.findall(text)), len(cautious_cue.findall(text))

    for driver_id in ("D03", "D11", "D17"):
        risky, cautious = cues(driver_id)
        assert risky >= 5 and risky > 2 * cautious, (driver_id, risky, cautious)
    for driver_id in ("D08", "D20"):
        risky, cautious = cues(driver_id)
        assert cautious >= 5 and cautious > 2 * risky, (driver_id, risky, cautious)


def test_claims_colour_only_the_self_description(drivers, texts):
    d05 = next(d for d in drivers if d.driver_id == "D05")
    assert (d05.claims, d05.drives) == ("risky", "none")
    said = [en for en, _ in interviews._SELF_ANSWERS["risky"]]
    assert any(s in texts["D05"] for s in said)
    d14_said = [en for en, _ in interviews._SELF_ANSWERS["cautious"]]
    assert any(s in texts["D14"] for s in d14_said)


def test_duplicate_driver_ids_are_refused(tmp_path, drivers):
    with pytest.raises(ValueError, match="D01"):
        write_interviews(tmp_path, [drivers[0], drivers[0]])
    assert list(tmp_path.iterdir()) == []


@pytest.mark.skipif(not REAL_TRANSCRIPTS.is_dir(), reason="real transcripts not available")
def test_markers_are_the_ones_real_transcripts_use():
    """Both marker forms this module writes occur in the real transcription-tool output."""
    found = Counter()
    for path in sorted(REAL_TRANSCRIPTS.glob("*.txt")):
        for line in path.read_text(encoding="utf-8").splitlines():
            if OWN_LINE.match(line):
                found["own-line"] += 1
            elif INLINE.match(line):
                found["inline"] += 1
        assert "**Keywords:**" in path.read_text(encoding="utf-8")
    assert found["own-line"] > 50 and found["inline"] > 50
