"""Synthetic post-drive interview transcripts for the sample study.

After the drive, each sample driver "watches" the replayed video with an interviewer, who stops
at each of the seven driving conditions (:data:`CONDITIONS`, always in that order) and asks what
the driver saw, thought and did. The driver answers with one to four decision processes per
condition, each a situation, the reasoning and an action that maps onto one of the framework's
atomic actions. Every phrase was written for this module; nothing is taken from the real study.

Output is deterministic: everything random comes from ``random.Random(f"{seed}:{driver_id}")``.

File format (one UTF-8 file ``<driver_id>.txt`` per driver, ``\\n`` line ends, final newline)
--------------------------------------------------------------------------------------------

Header, blocks separated by one blank line::

    **<title>:**                                  e.g. **Interview Transcript:**
    **<Month> <d>, 2024, <h>:<mm> AM|PM | 1 hour <m> minutes <s> second(s)**
    **Keywords:**
    <keyword>, <keyword>, ...                     (English, on the next line)
    **Transcript:**

The date comes from the driver index (two drivers per weekday from Mon 3 June 2024, D01/D02 on
the first day); the duration lies in [1 h 30 min, 2 h).

Turns follow, separated by exactly one blank line; a turn never contains a blank line. One file
uses one marker style throughout:

* ``own-line``: a line ``**Speaker N:**`` alone, the turn's text on the following line(s);
* ``inline``: ``Speaker N: <first line of text>``, further lines of the turn follow unmarked.

A turn runs from its marker to the next marker (or end of file). ``N`` is 1 or 2. The interviewer
is the speaker asking the questions; per file it is Speaker 1 or Speaker 2, the driver is the
other. Order of turns: small talk (microphone check, consent, what will happen, how the driver
describes their own driving), then for each condition in order: one interviewer question turn,
one driver answer turn, optionally a follow-up question and a one-unit driver answer; finally a
closing exchange.

Every condition question names its condition with the English name from :data:`CONDITIONS`
verbatim (lower case), and in bilingual files the Chinese line names it with the Chinese name.
The question turn is the first interviewer turn after the previous condition's answers that
contains a condition name; follow-up questions never name another condition.

Decision processes inside one driver answer turn are separated in one of these ways:

* ``slashes``: all units on one line, joined by `` // ``;
* ``dot`` / ``paren`` / ``fullwidth``: one unit per line, prefixed ``1. ``, ``1) `` or ``1）``
  (no space after the full-width parenthesis);
* ``heading``: one unit per line, each starting with a short ``【heading】`` (no space after);
* ``lines``: one unit per line, no marker.

A one-unit answer is a single plain line (or, in the ``heading`` style, one ``【heading】`` line).
Follow-up answers are always a single plain unit. English-only files use only ``slashes``,
``dot``, ``paren`` and ``lines`` and contain no CJK characters at all (no full-width punctuation
either). Answer turns hold nothing but the decision processes and their separators.

Bilingual files: drivers in :data:`BILINGUAL_DRIVERS` (D02, D05, ..., D23) are interviewed in
Mandarin. In their files *every* turn, the interviewer's included, is written in Chinese and each
Chinese line is immediately followed by one line ``English Translation: <English of that line>``
(:data:`TRANSLATION_PREFIX`). Separators, numbering and 【heading】 brackets are identical in the
Chinese line and its translation, so units align one to one. Strip the prefix lines to get the
Chinese text; keep only them (prefix removed) to get the English text.

How the wording follows the roster: ``driver.drives`` picks the decision processes (risky drivers
speed up for lights, take small gaps, overtake slow cars, don't wait; cautious drivers slow
early, wait for pedestrians, keep their distance, give way, check mirrors twice; ``"none"`` draws
a mostly neutral mix). ``driver.claims`` only colours how the driver describes themself in the
small talk, so a driver who claims a style their driving lacks says so but drives neutrally.
"""

from __future__ import annotations

import datetime as _dt
import pathlib
import random
from dataclasses import dataclass

from mad_data.sample.roster import SampleDriver

__all__ = [
    "BILINGUAL_DRIVERS",
    "CONDITIONS",
    "TRANSLATION_PREFIX",
    "render_interview",
    "write_interviews",
]

#: (key, English name, Chinese name) of the seven interview conditions, in interview order
CONDITIONS: tuple[tuple[str, str, str], ...] = (
    ("turning", "turning", "转弯"),
    ("entering_main_road", "entering the main road", "驶入主路"),
    ("steady_straight", "driving straight at a steady speed", "直行匀速"),
    ("straight_accelerating", "accelerating on a straight road", "直行加速"),
    ("lane_change_overtake", "changing lanes to overtake", "变道超车"),
    ("u_turn", "making a U-turn", "掉头"),
    ("crossing_intersection", "crossing an intersection", "通过路口"),
)

#: drivers interviewed in Mandarin: every third driver starting at D02
BILINGUAL_DRIVERS = frozenset(f"D{n:02d}" for n in range(2, 25, 3))

TRANSLATION_PREFIX = "English Translation: "

ACTIONS = (
    "stop",
    "lane_changing_left",
    "lane_changing_right",
    "normal_behavior",
    "maintain_speed",
    "speed_up",
    "speed_down",
)

Bi = tuple[str, str]  # (English, Chinese)


@dataclass(frozen=True)
class _Scenario:
    style: str  # "risky", "cautious" or "neutral"
    action: str
    heading: Bi
    situations: tuple[Bi, ...]
    reasons: tuple[Bi, ...]
    acts: tuple[Bi, ...] = ()  # scenario-specific action sentences; default: the action bank


@dataclass(frozen=True)
class _Unit:
    """One decision process as written into a transcript (kept for tests and parsers)."""

    condition: str
    style: str
    action: str
    heading: Bi
    en: str
    zh: str


def _s(style: str, action: str, heading: Bi, situations, reasons, acts=()) -> _Scenario:
    return _Scenario(style, action, heading, tuple(situations), tuple(reasons), tuple(acts))


# ---------------------------------------------------------------------------------------------
# Phrase banks
# ---------------------------------------------------------------------------------------------

_ACTION_SENTENCES: dict[str, tuple[Bi, ...]] = {
    "stop": (
        ("I braked and stopped behind the line.", "我踩了刹车，停在停止线后面。"),
        ("I brought the car to a complete stop and waited.", "我把车完全停住，等了一会儿。"),
        ("So I stopped and waited.", "所以我停下来等着。"),
    ),
    "lane_changing_left": (
        ("I moved into the left lane.", "我就并到了左边的车道。"),
        ("I signalled and changed into the lane on my left.", "我打了转向灯，换到左边的车道。"),
        ("So I pulled out to the left.", "所以我往左边变了道。"),
    ),
    "lane_changing_right": (
        ("I moved over into the right lane.", "我就变到了右边的车道。"),
        ("I put the indicator on and shifted one lane to the right.", "我打灯往右并了一条道。"),
        ("So I changed over to the right.", "所以我变到了右边。"),
    ),
    "normal_behavior": (
        ("I just drove through normally.", "我就正常开过去了。"),
        ("I carried on as usual, nothing special.", "我就照常开，没做什么特别的。"),
        ("I simply followed my lane like any other day.", "我就跟平时一样顺着车道开。"),
    ),
    "maintain_speed": (
        ("I kept my speed where it was.", "我保持原来的速度。"),
        ("I held the same speed and didn't touch the brake.", "我保持车速，没有踩刹车。"),
        ("I stayed at the speed I was already doing.", "我就维持当时的车速。"),
    ),
    "speed_up": (
        ("I pressed the accelerator and sped up.", "我踩油门加速了。"),
        ("I accelerated steadily up to speed.", "我平稳地把速度提了上来。"),
        ("So I accelerated.", "所以我加速了。"),
    ),
    "speed_down": (
        ("I eased off the throttle and slowed down.", "我松了油门，把速度降了下来。"),
        ("I covered the brake and let the speed drop.", "我把脚放在刹车上，慢慢减速。"),
        ("So I slowed down a bit.", "所以我稍微减了点速。"),
    ),
}

#: extra action sentences that carry a style's tone, used beside the neutral ones above
_STYLED_ACTION_SENTENCES: dict[tuple[str, str], tuple[Bi, ...]] = {
    ("risky", "speed_up"): (
        ("I put my foot down and picked up speed.", "我踩深油门，把速度提了上来。"),
        ("I gave it plenty of throttle.", "我给了一大脚油门。"),
    ),
    ("risky", "maintain_speed"): (
        ("I didn't lift off the accelerator at all.", "我一点都没松油门。"),
    ),
    ("risky", "lane_changing_left"): (
        ("I flicked the indicator on and cut across to the left.", "我打了一下灯就切到了左边。"),
    ),
    ("risky", "lane_changing_right"): (
        ("I nipped across into the right lane.", "我一下子钻到了右边的车道。"),
    ),
    ("cautious", "speed_down"): (
        ("I slowed down early, well before I needed to.", "我很早就开始减速了。"),
    ),
    ("cautious", "stop"): (
        ("I came to a gentle stop and waited.", "我慢慢停下来等着。"),
    ),
    ("cautious", "lane_changing_left"): (
        ("After checking my mirrors twice, I moved into the left lane.",
         "看了两次后视镜以后，我才并到左边车道。"),
    ),
    ("cautious", "lane_changing_right"): (
        ("After checking my mirrors twice, I moved over to the right.",
         "看了两次后视镜以后，我才变到右边。"),
    ),
}

_SCENARIOS: dict[str, tuple[_Scenario, ...]] = {
    "turning": (
        _s("risky", "speed_up", ("Late green arrow", "左转箭头快结束"),
           [("I was turning left and the green arrow had been on for a while.",
             "我在左转，左转绿灯已经亮了挺久了。"),
            ("The left-turn arrow was about to run out and two cars were still ahead of me.",
             "左转箭头快没了，我前面还有两辆车。")],
           [("I didn't want to sit through another whole cycle, so I stayed close to the car "
             "in front.", "我不想再等一轮红灯，所以紧跟着前车。"),
            ("I reckoned there was just enough time if I didn't hesitate.",
             "我觉得只要不犹豫，时间刚好够。")],
           [("I put my foot down and followed it round before the arrow went out.",
             "我踩了油门，在箭头灭之前跟着它转了过去。")]),
        _s("risky", "maintain_speed", ("Pedestrians still far off", "行人还离得远"),
           [("Turning right, I saw people getting ready to step onto the crossing.",
             "右转的时候，我看到有行人准备上斑马线。"),
            ("A couple of pedestrians were walking towards the corner, still a few metres away.",
             "有两个行人往路口走，还隔着几米。")],
           [("They were far enough away that I could get round before they reached my side.",
             "他们离得还远，我觉得在他们走过来之前我能先转过去。"),
            ("If I stopped every time someone looked like crossing, I'd never get anywhere.",
             "要是每次有人想过马路我都停，那就没法开了。")]),
        _s("risky", "speed_up", ("Small gap in oncoming traffic", "对向车流的小空档"),
           [("I was waiting to turn left across oncoming cars when a small gap opened up.",
             "我等着左转，对向车流里出现了一个小空档。")],
           [("The gap was tight, but the next car was coming slowly and I trusted myself.",
             "空档不大，但对面来车速度慢，我相信自己能过。"),
            ("If I'd waited for a big gap, the people behind would have started honking.",
             "要等大空档的话，后面的车就要按喇叭了。")]),
        _s("cautious", "stop", ("Pedestrians on the crossing", "斑马线上有行人"),
           [("I was turning right and a woman with a pram had started across the side road.",
             "我右转的时候，一位推婴儿车的女士开始过这条小路。"),
            ("As I came round the corner, a few students were crossing where I wanted to go.",
             "我刚转过来，几个学生正好在我要走的地方过马路。")],
           [("Pedestrians come first, and I'd rather lose a few seconds than frighten anyone.",
             "行人优先，我宁可多等几秒也不想吓到人。"),
            ("You can never be sure they've seen you, so I didn't want to creep towards them.",
             "你不能确定他们看到了你，所以我不想往前蹭。")],
           [("I braked and stopped until they were all across.", "我踩刹车停住，等他们都走过去。"),
            ("So I stopped and let them go first.", "所以我停下来，让他们先走。")]),
        _s("cautious", "speed_down", ("Blind corner", "看不清的拐角"),
           [("A van was parked right on the corner, so I couldn't see round it.",
             "拐角停着一辆面包车，我看不到后面。"),
            ("There were bushes at the corner and the view into the side street was poor.",
             "路口有灌木挡着，看不清小路里面的情况。")],
           [("A bike or a scooter could have come out from behind it at any moment.",
             "后面随时可能冒出自行车或者电动车。"),
            ("I checked my mirrors twice and wanted enough room to stop if anything appeared.",
             "我看了两次后视镜，想留足刹车的余地。")]),
        _s("cautious", "stop", ("Giving way to scooters", "让电动车先过"),
           [("Electric scooters kept coming along the bike lane on my right as I wanted to "
             "turn.", "我要右转的时候，右边非机动车道上一直有电动车过来。"),
            ("Before turning right I saw a delivery rider coming up fast on the inside.",
             "右转前我看到一个外卖骑手从右侧很快地过来。")],
           [("They ride fast and don't always look, so I gave way.",
             "他们骑得快，也不一定看路，所以我让他们先走。"),
            ("Turning across them is exactly how right-turn accidents happen.",
             "右转碰到非机动车最容易出事。")]),
        _s("neutral", "normal_behavior", ("Ordinary right turn", "普通右转"),
           [("It was a plain right turn with nobody crossing and hardly any cars.",
             "这是一个普通的右转，没有行人，车也很少。"),
            ("The junction was quiet and the light was green for me.",
             "路口很空，我这边是绿灯。")],
           [("There was nothing to react to, so I just followed the lane round.",
             "没有什么需要特别注意的，就顺着车道转过去。"),
            ("I signalled early so the car behind knew what I was doing.",
             "我提前打了灯，让后车知道我要转。")]),
        _s("neutral", "speed_down", ("Slowing for the bend", "过弯前减速"),
           [("The turn was fairly sharp and I came into it from a straight stretch.",
             "这个弯比较急，我是从直路开过来的。"),
            ("The road narrowed right after the corner.", "拐过去以后路就变窄了。")],
           [("You can't take a corner like that at straight-road speed.",
             "这种弯不能用直路的速度过。"),
            ("I wanted the car to stay steady through the turn.", "我想过弯的时候车稳一点。")]),
    ),
    "entering_main_road": (
        _s("risky", "speed_up", ("Squeezing into a gap", "抢一个空档"),
           [("I was coming off the side road and the main road was busy.",
             "我从辅路出来，主路上车很多。"),
            ("The merge lane was short and cars on the main road weren't letting anyone in.",
             "汇入车道很短，主路上的车都不让。")],
           [("I saw a gap of maybe two car lengths and decided to take it.",
             "我看到大概两个车身的空档，就决定插进去。"),
            ("If you wait for someone to be polite, you wait forever.",
             "等别人让你，就得一直等下去。")],
           [("I put my foot down and slipped into the gap.", "我踩了一脚油门，钻进了那个空档。")]),
        _s("risky", "lane_changing_left", ("Straight to the fast lane", "直接并到快车道"),
           [("After joining, the right lane was full of buses and slow cars.",
             "并进来以后，右边车道全是公交车和慢车。"),
            ("The lane I merged into was crawling behind a truck.",
             "我并进去的车道跟在一辆货车后面，走得很慢。")],
           [("I didn't want to be stuck behind them for the next kilometre.",
             "我不想接下来一公里都跟在它们后面。"),
            ("The left lane was moving and I saw no reason to wait.",
             "左边车道在走，我觉得没必要等。")]),
        _s("risky", "maintain_speed", ("No stopping at the merge", "汇入口不停车"),
           [("At the end of the slip road a car was coming up in the lane I wanted.",
             "匝道快到头了，我要进的车道后面来了一辆车。")],
           [("I judged I was ahead of it and didn't want to stop at the end.",
             "我判断自己在它前面，不想在汇入口停下来。"),
            ("Stopping at the end of a merge is worse, you then have to start from zero.",
             "在汇入口停下来反而更危险，还得从零起步。")]),
        _s("cautious", "stop", ("Waiting for a real gap", "等一个足够的空档"),
           [("I reached the end of the side road and traffic on the main road was steady.",
             "我开到辅路口，主路上车流不断。"),
            ("Cars on the main road were going quite fast.", "主路上的车开得挺快的。")],
           [("I didn't trust the small gaps, so I waited for a proper one.",
             "小空档我不放心，就等一个大一点的。"),
            ("I looked over my shoulder and checked the mirror twice before deciding.",
             "我回头看了一下，又看了两次后视镜，才做决定。")],
           [("I stopped at the end of the side road and waited.", "我在辅路口停下来等着。"),
            ("So I stayed stopped until the gap was big enough.", "所以我一直停着，等到空档够大。")]),
        _s("cautious", "speed_down", ("Letting the car go by", "让主路的车先过"),
           [("As I was merging, a car in the main lane was closing in on me.",
             "我正在汇入的时候，主路上有一辆车越来越近。"),
            ("A taxi on the main road was speeding up just as I came alongside.",
             "我开到旁边的时候，主路上一辆出租车正在加速。")],
           [("It was easier to let it pass and slot in behind.",
             "让它先过去，我再跟在后面进去更稳妥。"),
            ("I didn't want it to have to brake because of me.", "我不想因为我让它急刹车。")]),
        _s("cautious", "lane_changing_left", ("Merging gently", "慢慢并入"),
           [("The merge lane was long and there was an even gap in the main lane.",
             "汇入车道挺长，主路上有一段均匀的空档。")],
           [("I signalled for a good while first so everyone could see me coming.",
             "我先打了很久的灯，让别人都看到我。"),
            ("I kept a generous distance from the car ahead of the gap.",
             "我和空档前面那辆车留了足够的距离。")],
           [("Then I moved slowly across into the lane on my left.",
             "然后我慢慢并到了左边的车道。")]),
        _s("neutral", "lane_changing_left", ("Normal merge", "正常汇入"),
           [("The slip road joined the main road from the right.", "匝道从右边接上主路。"),
            ("There was a reasonable gap in the nearest lane.", "最近的车道有一个合适的空档。")],
           [("It was an ordinary gap, nothing tricky about it.", "空档很正常，没什么难的。"),
            ("I matched the speed of the traffic first.", "我先跟上了主路的车速。")]),
        _s("neutral", "speed_up", ("Getting up to speed", "提速跟上车流"),
           [("I pulled out onto the main road from a standstill at the junction.",
             "我在路口从停着的状态开进主路。")],
           [("Traffic on the main road was faster, so I had to get up to its speed.",
             "主路车速快，我得跟上。"),
            ("Driving slowly on a main road just annoys everyone behind you.",
             "在主路上开太慢，后面的人都会不高兴。")]),
    ),
    "steady_straight": (
        _s("risky", "maintain_speed", ("Right at the limit", "贴着限速开"),
           [("On the long straight the road was clear.", "那段长直路上很空。"),
            ("It was an open stretch with a sixty limit.", "那段路很开阔，限速六十。")],
           [("I like to sit right at the limit; there was no reason to go slower.",
             "我喜欢贴着限速开，没有理由开慢。"),
            ("The road was empty, so I just held it there.", "路上没车，我就一直这么开。")]),
        _s("risky", "lane_changing_left", ("Around the slow car", "绕过慢车"),
           [("A car ahead was going noticeably slower than everyone else.",
             "前面有辆车开得明显比别人慢。")],
           [("I didn't want to brake for it.", "我不想为了它踩刹车。"),
            ("Sitting behind a slow car makes me impatient.", "跟在慢车后面我会着急。")]),
        _s("risky", "maintain_speed", ("Following close", "跟车比较近"),
           [("I was following a car in the middle lane.", "我在中间车道跟着一辆车。")],
           [("I keep a shorter gap than most people; leave too much and someone cuts in.",
             "我跟车比一般人近，留太大别人会插进来。"),
            ("The car in front was steady, so a small gap felt fine.",
             "前车开得很稳，所以车距小一点我觉得没问题。")]),
        _s("cautious", "speed_down", ("Keeping my distance", "保持车距"),
           [("I was following a van along the straight.", "直路上我跟在一辆面包车后面。"),
            ("The car ahead kept braking lightly for no clear reason.",
             "前车时不时轻踩刹车，不知道为什么。")],
           [("I like a gap of at least three seconds, so I dropped back.",
             "我喜欢留至少三秒的车距，所以往后拉开了一点。"),
            ("If it stopped suddenly, I wanted time to react.", "万一它急停，我要有反应的时间。")]),
        _s("cautious", "maintain_speed", ("Parked cars along the kerb", "路边停着车"),
           [("It was a straight road with a row of parked cars on the right.",
             "直路右边停着一排车。")],
           [("A door could open or someone could step out, so I didn't want to go any faster.",
             "随时可能有人开车门或者走出来，所以我不想再开快。")],
           [("I kept to a modest speed all the way along.", "我一路保持一个不快的速度。")]),
        _s("cautious", "lane_changing_right", ("Letting the fast car by", "让快车先过"),
           [("A car came up quickly behind me in the left lane.",
             "左边车道后面有辆车很快地追上来。")],
           [("I'd rather let it by than have it sitting on my bumper.",
             "我宁愿让它过去，也不想它一直贴着我。"),
            ("I checked the right mirror twice to be sure the lane was empty.",
             "我看了两次右后视镜，确认那条车道没车。")]),
        _s("neutral", "maintain_speed", ("Cruising with the traffic", "跟着车流走"),
           [("Traffic on the straight was flowing evenly.", "直路上车流很平稳。")],
           [("Everyone was doing about the same speed, so I stayed with them.",
             "大家速度都差不多，我就跟着。"),
            ("There was no reason to change anything.", "没有什么理由要改变。")]),
        _s("neutral", "normal_behavior", ("Nothing special", "没什么特别的"),
           [("This part was just a straight road between two junctions.",
             "这段就是两个路口之间的一段直路。")],
           [("Nothing really happened there, I was just driving.",
             "那里其实没发生什么，就是正常开车。")]),
    ),
    "straight_accelerating": (
        _s("risky", "speed_up", ("Racing the yellow", "赶黄灯"),
           [("The light ahead had just turned yellow and I was about thirty metres from the "
             "line.", "前面刚变黄灯，我离停止线大概三十米。"),
            ("The countdown showed three seconds of green left.", "倒计时显示绿灯只剩三秒。")],
           [("I was sure I could make it, and braking hard there felt worse.",
             "我肯定能过去，在那儿急刹反而更危险。"),
            ("I hate stopping at a light I could have made.", "明明能过的灯还要停，我受不了。")],
           [("I put my foot down to get through before it changed.",
             "我一脚油门，赶在变灯前冲了过去。")]),
        _s("risky", "speed_up", ("First away from the light", "抢先起步"),
           [("When the light turned green I was at the front of the queue.",
             "绿灯亮的时候我排在第一个。")],
           [("I like getting away before the others so I don't get boxed in.",
             "我喜欢比别人先走，免得被别的车夹住。"),
            ("The lane next to me was merging, and I wanted to be ahead of it.",
             "旁边车道要并过来，我想抢在它前面。")]),
        _s("risky", "speed_up", ("Empty road ahead", "前面没车"),
           [("After the junction the road ahead was completely empty.",
             "过了路口，前面的路一辆车都没有。")],
           [("With nobody in front, I just wanted to get going.", "前面没人，我就想快点开起来。"),
            ("I'd been held up at the last two lights and was a bit impatient.",
             "前两个灯都被堵了，我有点着急。")]),
        _s("cautious", "speed_up", ("Gentle pull-away", "慢慢起步"),
           [("The light turned green but a few people were still finishing their crossing.",
             "绿灯亮了，但还有几个行人没走完。")],
           [("I waited until they were clear; there's no prize for being first.",
             "我等他们走完，先走又没有什么奖励。")],
           [("Then I pulled away gently and built up speed slowly.",
             "然后我轻轻起步，慢慢把速度提上来。")]),
        _s("cautious", "speed_down", ("Not chasing the yellow", "不抢黄灯"),
           [("I was picking up speed after the junction when the next light turned yellow.",
             "我刚从路口加速，下一个灯就变黄了。")],
           [("It wasn't worth the risk; one more minute doesn't matter.",
             "不值得冒险，多等一分钟没关系。"),
            ("I'd rather stop early than brake hard at the line.", "我宁可早点停，也不想在线前急刹。")],
           [("I eased off the throttle and rolled up to the line.", "我松了油门，慢慢滑到停止线。")]),
        _s("cautious", "maintain_speed", ("No need to keep up", "不急着跟上"),
           [("The car ahead was accelerating hard away from the light.",
             "前车从红绿灯起步以后猛加速。")],
           [("I didn't feel any need to keep up with it.", "我觉得没必要跟上它。")],
           [("I stayed at a moderate speed and let it go.", "我保持一个适中的速度，让它先走。")]),
        _s("neutral", "speed_up", ("Normal pull-away", "正常起步加速"),
           [("The light turned green and the queue started moving.", "绿灯亮了，前面的车开始走。")],
           [("I needed to get up to the normal road speed.", "我得把速度提到正常的水平。")]),
        _s("neutral", "speed_up", ("Picking up after the bend", "出弯后加速"),
           [("After the bend the road straightened out again.", "过了弯以后路又变直了。")],
           [("It was the natural place to get the speed back.", "这里本来就该把速度提回来。")]),
    ),
    "lane_change_overtake": (
        _s("risky", "lane_changing_left", ("Past the bus", "超公交车"),
           [("A bus pulled out in front of me and was going slowly.",
             "一辆公交车在我前面开出来，开得很慢。")],
           [("Buses stop every few hundred metres; I wasn't going to sit behind one.",
             "公交车隔几百米就停一次，我可不想跟在后面。"),
            ("I was impatient and the left lane looked free.", "我有点急，左边车道看起来是空的。")]),
        _s("risky", "lane_changing_right", ("Overtaking on the right", "从右边超"),
           [("The left lane was held up by a slow car and the right lane was moving faster.",
             "左边车道被一辆慢车堵着，右边车道走得更快。")],
           [("It's not by the book, but the space was there.", "这样不太规范，但那里有空位。"),
            ("I didn't want to wait for the slow car to move over.", "我不想等那辆慢车让开。")]),
        _s("risky", "lane_changing_left", ("A tight gap", "空档很小"),
           [("I wanted to get past a truck and the gap in the next lane was small.",
             "我想超一辆货车，旁边车道的空档很小。")],
           [("The car behind in that lane wasn't that close, so I decided to risk it.",
             "旁边车道后面的车不算太近，我就决定试一下。"),
            ("Waiting for a bigger gap would have cost me the whole stretch.",
             "等更大的空档的话，这一段路就白走了。")]),
        _s("cautious", "maintain_speed", ("Staying behind", "跟在慢车后面"),
           [("The car in front was slow, but the next lane was busy.",
             "前面的车很慢，但旁边车道车很多。")],
           [("Overtaking there would have meant squeezing in, so I stayed behind it.",
             "在那里超车得硬挤，所以我就跟在后面。")]),
        _s("cautious", "lane_changing_left", ("Careful overtake", "小心超车"),
           [("A delivery tricycle was crawling along in my lane.",
             "一辆送货三轮车在我车道上慢慢走。")],
           [("I checked the mirror twice and looked over my shoulder before moving.",
             "我看了两次后视镜，又回头看了盲区才走。"),
            ("I waited until the gap behind was really big.", "我一直等到后面的空档足够大。")]),
        _s("cautious", "lane_changing_right", ("Moving back after passing", "超完回到右边"),
           [("Once I was past the truck, I could see all of it in my mirror.",
             "超过货车以后，我在后视镜里能完整看到它。")],
           [("I don't like staying in the overtaking lane longer than I need to.",
             "我不喜欢在超车道上待太久。"),
            ("Seeing the whole truck in the mirror means there's room to pull in safely.",
             "后视镜里能看到整辆车，说明有足够的距离回去。")]),
        _s("neutral", "lane_changing_left", ("Routine overtake", "常规超车"),
           [("A car ahead had stopped by the kerb with its hazard lights on.",
             "前面有辆车打着双闪停在路边。")],
           [("I had to go round it, and the next lane happened to be clear.",
             "我得绕过去，旁边车道正好没车。")]),
        _s("neutral", "lane_changing_right", ("Lane for the next turn", "为下个路口回右边"),
           [("After overtaking, I needed the right lane for the next turn anyway.",
             "超过去以后，我下个路口要右转，本来也要回右边。")],
           [("It was the natural moment to move back.", "这个时候回去正合适。")]),
    ),
    "u_turn": (
        _s("risky", "speed_up", ("Quick U-turn", "快速掉头"),
           [("Oncoming cars were still some way back when I reached the U-turn opening.",
             "我到掉头口的时候，对面的车还有一段距离。")],
           [("If I went right away, I'd be round before they arrived.",
             "马上掉头的话，他们到之前我就能转过去。"),
            ("I didn't want to wait for the whole line of them to pass.",
             "我不想等那一长串车全过去。")]),
        _s("risky", "maintain_speed", ("Rolling round", "不停车直接掉头"),
           [("The U-turn spot was clear and no one was waiting there.", "掉头的地方没人在等。")],
           [("I didn't see why I should come to a full stop.", "我觉得没必要完全停下来。")],
           [("I kept rolling at the same speed and swung round.", "我保持原来的速度直接转了过去。")]),
        _s("risky", "speed_up", ("Hesitant car ahead", "前车犹豫不决"),
           [("The car in front of me in the U-turn lane kept hesitating.",
             "掉头车道上的前车一直犹豫。")],
           [("I was getting impatient and wanted to go the moment it did.",
             "我有点不耐烦，想它一走我就跟着走。")]),
        _s("cautious", "stop", ("Waiting for a clear road", "等对面没车"),
           [("At the U-turn opening there was a steady stream of oncoming cars.",
             "掉头口对面车一直不断。")],
           [("A U-turn takes a while and crosses every lane, so I wanted the road completely "
             "clear.", "掉头时间长，要横穿所有车道，所以我要等对面完全没车。")],
           [("I stopped at the opening and waited for a proper gap.",
             "我在掉头口停下来，等一个足够的空档。")]),
        _s("cautious", "speed_down", ("Slow and wide", "慢慢转"),
           [("The road was rather narrow for a U-turn.", "这条路掉头有点窄。")],
           [("I went very slowly so I wouldn't need to reverse, and kept an eye on the kerb.",
             "我开得很慢，免得要倒车，同时看着路牙。")]),
        _s("cautious", "stop", ("Pedestrian on the far side", "对面有行人"),
           [("Someone was crossing on the far side of the U-turn.", "掉头的另一边有人在过马路。")],
           [("I couldn't be sure they would wait for me.", "我不能确定他们会等我。")],
           [("I stopped halfway round and let them finish crossing.",
             "我转到一半停下来，让他们先走完。")]),
        _s("neutral", "normal_behavior", ("Ordinary U-turn", "正常掉头"),
           [("The U-turn lane had its own green arrow.", "掉头车道有自己的绿色箭头。")],
           [("It was protected, so there wasn't much to think about.",
             "有专门的信号灯保护，所以没什么好想的。")]),
        _s("neutral", "speed_down", ("Slowing into the U-turn", "掉头前减速"),
           [("I was approaching the U-turn opening in the left lane.", "我在左侧车道开向掉头口。")],
           [("You have to be slow to get round in one go.", "要一次转过去就得开慢点。")]),
    ),
    "crossing_intersection": (
        _s("risky", "speed_up", ("Making the light", "赶绿灯"),
           [("The green was flashing as I came up to the junction.",
             "快到路口的时候绿灯在闪。")],
           [("I know the red at that light is long, and I didn't want to sit through it.",
             "我知道这个红灯很长，不想在那儿等。"),
            ("Stopping there would have left me waiting for ages.", "停下来的话要等好久。")],
           [("I put my foot down and got across just as it changed.",
             "我踩了油门，刚好在变灯的时候过去了。")]),
        _s("risky", "maintain_speed", ("No slowing on green", "绿灯不减速"),
           [("I had a green light and the crossroad looked empty.", "我这边绿灯，路口看上去没车。")],
           [("Green is green; if nothing is coming, I don't slow down.",
             "绿灯就是绿灯，没车我就不减速。")]),
        _s("risky", "lane_changing_left", ("Late lane change", "路口前最后变道"),
           [("Just before the junction my lane had a queue of cars waiting to turn.",
             "路口前我这条车道排着一串要转弯的车。")],
           [("I didn't want to wait in that queue, and the lane beside it went straight on.",
             "我不想排那个队，旁边车道是直行的。")],
           [("I switched to the left at the last moment and went straight through.",
             "我在最后关头往左变道，直接过了路口。")]),
        _s("cautious", "speed_down", ("Covering the brake", "脚放在刹车上"),
           [("Even though I had a green light, cars were waiting to turn across me.",
             "虽然我是绿灯，但有车等着从我前面转过去。")],
           [("Someone might turn without looking, so I watched them closely.",
             "可能有人不看就转，所以我一直盯着他们。")]),
        _s("cautious", "stop", ("Stopping on yellow", "黄灯停车"),
           [("The light turned yellow while I was still some distance from the line.",
             "我离停止线还有一段距离的时候变了黄灯。")],
           [("I might have made it, but stopping was the safer choice.",
             "其实可能过得去，但停下来更安全。")]),
        _s("cautious", "stop", ("Waiting out the last car", "等最后一辆车过去"),
           [("My light went green, but a car from the side was still coming through.",
             "我这边变绿了，但侧面还有车在过。")],
           [("I always wait a moment after green, because people run the end of the red.",
             "绿灯亮了我总会等一下，因为总有人闯红灯的尾巴。")],
           [("I stayed stopped until it had gone past.", "我一直停着，等它过去。")]),
        _s("neutral", "maintain_speed", ("Straight through on green", "绿灯直行"),
           [("I had the green and was in the middle of a line of cars.",
             "我这边绿灯，在一串车中间。")],
           [("I just followed the flow through the junction.", "就是跟着车流过路口。")]),
        _s("neutral", "stop", ("Red light", "红灯"),
           [("The light was red when I got there.", "我到的时候是红灯。")],
           [("There was nothing to decide really.", "其实没什么好想的。")]),
        _s("neutral", "normal_behavior", ("Junction without lights", "没有红绿灯的路口"),
           [("It was a small junction without traffic lights.", "这是一个没有红绿灯的小路口。")],
           [("I looked left and right and nothing was coming.", "我左右看了看，没有车过来。")]),
    ),
}

_LEAD_INS: tuple[Bi, ...] = (("I remember ", "我记得"), ("At that point, ", "当时，"),
                             ("Here, ", "这里，"))

_QUESTIONS: tuple[Bi, ...] = (
    ("The video has reached the part where you were {en}. What was going through your mind?",
     "视频放到{zh}这一段了。你当时心里在想什么？"),
    ("Let me pause here. This is you {en}. Can you walk me through your decision?",
     "我先暂停一下。这里是{zh}。你能说说你当时是怎么决定的吗？"),
    ("Next, let's look at {en}. What did you see, and what did you do?",
     "接下来我们看{zh}。你当时看到了什么，又是怎么做的？"),
    ("Here you were {en}. Why did you drive the way you did?",
     "这里是{zh}的时候。你为什么这样开？"),
    ("Now we come to {en}. What decisions did you make there?",
     "现在到{zh}了。你在这里做了哪些决定？"),
)

_ACKS: tuple[Bi, ...] = (("Okay. ", "好的。"), ("I see. ", "明白了。"), ("Got it. ", "嗯，好。"))

_FOLLOW_UPS: tuple[Bi, ...] = (
    ("Was there anything else at that spot?", "那个地方还有别的情况吗？"),
    ("Do you remember anything else from there?", "那里你还记得别的什么吗？"),
    ("Can you give me one more example from the route?", "路上还有别的例子吗？"),
    ("Further along there was a similar place. What happened there?",
     "后面还有一个类似的地方，那里是什么情况？"),
)

_MIC_CHECKS: tuple[tuple[Bi, ...], ...] = (
    (("Hello, hello, testing. Can you hear me all right?", "喂，喂，测试一下。你能听清楚吗？"),
     ("Yes, loud and clear.", "能，很清楚。")),
    (("Let me check the microphone first. Could you say something for me?",
      "我先试一下麦克风，你说句话好吗？"),
     ("One, two, three. Is that okay?", "一、二、三。这样可以吗？"),
     ("Perfect, the level looks fine.", "好的，音量没问题。")),
    (("Is the red light on the recorder on? Yes, it is. Can you hear me clearly?",
      "录音笔的红灯亮了吗？亮了。你听得清楚吗？"),
     ("A bit quiet, but yes.", "声音有点小，不过能听到。"),
     ("I'll move it closer to you then.", "那我把它放近一点。")),
)

_CONSENTS: tuple[tuple[Bi, ...], ...] = (
    (("Before we begin: the recording is only for research, and you can skip any question. "
      "Is that all right with you?", "开始之前说明一下：录音只用于研究，任何问题你都可以不回答。可以吗？"),
     ("Sure, no problem.", "可以，没问题。")),
    (("This session will be recorded and transcribed. If you agree, we'll start.",
      "这次访谈会录音并转成文字。你同意的话我们就开始。"),
     ("I agree, go ahead.", "我同意，开始吧。")),
)

_PLANS: tuple[tuple[Bi, ...], ...] = (
    (("We'll replay the video of your drive, and I'll stop it at each kind of manoeuvre to ask "
      "what you were thinking.", "我们会回放你开车的视频，每到一种驾驶动作我就停下来，问你当时是怎么想的。"),
     ("Okay, I'll try to remember.", "好的，我尽量回忆。")),
    (("I'll play the recording from the start. Just tell me what you saw and why you did what "
      "you did.", "我从头开始放录像。你就说说看到了什么，为什么那样做。"),
     ("All right.", "好的。")),
)

_SELF_QUESTIONS: tuple[Bi, ...] = (
    ("First, how would you describe your own driving?", "先问一下，你觉得自己开车是什么风格？"),
    ("In a few words, what kind of driver are you?", "简单说说，你是什么样的司机？"),
)

_SELF_ANSWERS: dict[str, tuple[Bi, ...]] = {
    "risky": (
        ("Honestly, on the fast side. I don't like hanging around behind people.",
         "说实话，偏快。我不喜欢跟在别人后面磨蹭。"),
        ("A bit impatient, I suppose. I like to keep moving.", "可能有点急吧，我喜欢一直往前走。"),
    ),
    "cautious": (
        ("Careful, I'd say. I'd rather arrive late than not arrive at all.",
         "我觉得比较小心。宁可晚到，也要安全。"),
        ("Patient. I don't mind waiting at all.", "比较有耐心，我一点都不介意等。"),
    ),
    "none": (
        ("Pretty normal, I think. I go with the traffic.", "挺普通的吧，跟着车流走。"),
        ("Hard to say, it depends on the day.", "不好说，看情况。"),
    ),
}

_PROFESSIONAL_NOTE: Bi = (" Driving is my job, so I'm on roads like this every day.",
                          "我的工作就是开车，这种路我天天跑。")

_CLOSINGS: tuple[tuple[Bi, ...], ...] = (
    (("That's all seven situations. Thank you very much, I'll stop the recording now.",
      "七种情况都问完了。非常感谢，我现在停止录音。"),
     ("Thank you.", "谢谢。")),
    (("Great, that covers everything. Thanks for your time.", "好，全部都说完了。谢谢你抽出时间。"),
     ("No problem, it was interesting.", "不客气，挺有意思的。")),
)

_TITLES = ("**Interview Transcript:**", "**Transcribed Interview:**", "**Post-drive Interview:**")
_BILINGUAL_TITLES = ("**Interview Transcript (Chinese, with English translation):**",
                     "**Translated Interview:**")

_KEYWORDS = (
    "driving", "intersection", "pedestrian", "traffic light", "green light", "yellow light",
    "lane change", "overtaking", "main road", "side road", "U-turn", "mirror", "distance",
    "bus", "electric scooter", "speed", "brake", "accelerator", "gap", "driving habits",
    "turn signal", "blind spot", "queue", "truck",
)

_MONTHS = ("January", "February", "March", "April", "May", "June", "July", "August",
           "September", "October", "November", "December")

_SEPARATORS_EN = ("slashes", "dot", "paren", "lines")
_SEPARATORS_ZH = _SEPARATORS_EN + ("fullwidth", "heading")

#: driven style → (scenario pool, weight); the first pool is the style's own
_STYLE_POOLS = {
    "risky": (("risky", 0.75), ("neutral", 0.25)),
    "cautious": (("cautious", 0.75), ("neutral", 0.25)),
    "none": (("neutral", 0.55), ("risky", 0.225), ("cautious", 0.225)),
}


# ---------------------------------------------------------------------------------------------
# Building an interview
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Interview:
    header: tuple[str, ...]
    turns: tuple[tuple[str, tuple[Bi, ...]], ...]  # ("I" | "D", lines)
    units: tuple[_Unit, ...]
    marker: str  # "own-line" | "inline"
    interviewer: int
    bilingual: bool


def _index(driver_id: str) -> int:
    if len(driver_id) < 2 or not driver_id[1:].isdigit():
        raise ValueError(f"driver id {driver_id!r} is not of the form D<number>")
    return int(driver_id[1:])


def _session_start(index: int, rng: random.Random) -> _dt.datetime:
    """Two interviews per weekday from Monday 3 June 2024; morning for odd ids, afternoon even."""
    day = _dt.date(2024, 6, 3)
    for _ in range((index - 1) // 2):
        day += _dt.timedelta(days=1)
        while day.weekday() >= 5:
            day += _dt.timedelta(days=1)
    hour = 9 if index % 2 else 14
    return _dt.datetime(day.year, day.month, day.day, hour, rng.randrange(0, 50))


def _date_line(start: _dt.datetime, seconds: int) -> str:
    hour12 = start.hour % 12 or 12
    half = "AM" if start.hour < 12 else "PM"
    minutes, secs = divmod(seconds - 3600, 60)
    duration = (f"1 hour {minutes} minute{'s' if minutes != 1 else ''} "
                f"{secs} second{'s' if secs != 1 else ''}")
    when = f"{_MONTHS[start.month - 1]} {start.day}, {start.year}, {hour12}:{start.minute:02d} {half}"
    return f"**{when} | {duration}**"


def _lower_first(sentence: str) -> str:
    if sentence.startswith(("I ", "I'", "U-")):
        return sentence
    return sentence[:1].lower() + sentence[1:]


def _weighted(rng: random.Random, options):
    total = sum(w for _, w in options)
    x = rng.random() * total
    for value, weight in options:
        x -= weight
        if x < 0:
            return value
    return options[-1][0]


def _realise(condition: str, sc: _Scenario, rng: random.Random) -> _Unit:
    sit_en, sit_zh = rng.choice(sc.situations)
    why_en, why_zh = rng.choice(sc.reasons)
    acts = sc.acts or (_ACTION_SENTENCES[sc.action]
                       + _STYLED_ACTION_SENTENCES.get((sc.style, sc.action), ()))
    act_en, act_zh = rng.choice(acts)
    if rng.random() < 0.3:
        lead_en, lead_zh = rng.choice(_LEAD_INS)
        sit_en, sit_zh = lead_en + _lower_first(sit_en), lead_zh + sit_zh
    return _Unit(condition, sc.style, sc.action, sc.heading,
                 f"{sit_en} {why_en} {act_en}", f"{sit_zh}{why_zh}{act_zh}")


def _draw(condition: str, drives: str, count: int, rng: random.Random) -> list[_Unit]:
    pools = _STYLE_POOLS[drives]
    allowed = {style for style, _ in pools}
    unused = [sc for sc in _SCENARIOS[condition] if sc.style in allowed]
    units = []
    for n in range(count):
        # a labelled driver's first decision process at each condition shows their style
        style = pools[0][0] if n == 0 and drives != "none" else _weighted(rng, pools)
        choices = [sc for sc in unused if sc.style == style] or unused
        sc = rng.choice(choices)
        unused.remove(sc)
        units.append(_realise(condition, sc, rng))
    return units


def _answer_lines(units: list[_Unit], separator: str) -> tuple[Bi, ...]:
    if separator == "heading":
        return tuple((f"【{u.heading[0]}】{u.en}", f"【{u.heading[1]}】{u.zh}") for u in units)
    if len(units) == 1:
        return ((units[0].en, units[0].zh),)
    if separator == "slashes":
        return ((" // ".join(u.en for u in units), " // ".join(u.zh for u in units)),)
    if separator == "lines":
        return tuple((u.en, u.zh) for u in units)
    fmt = {"dot": "{}. ", "paren": "{}) ", "fullwidth": "{}）"}[separator]
    return tuple((fmt.format(i) + u.en, fmt.format(i) + u.zh) for i, u in enumerate(units, 1))


def _build(driver: SampleDriver, seed: int) -> _Interview:
    if driver.drives not in _STYLE_POOLS or driver.claims not in _SELF_ANSWERS:
        raise ValueError(f"{driver.driver_id}: unknown style drives={driver.drives!r} "
                         f"claims={driver.claims!r}")
    rng = random.Random(f"{seed}:{driver.driver_id}")
    index = _index(driver.driver_id)
    bilingual = driver.driver_id in BILINGUAL_DRIVERS
    marker = rng.choice(("own-line", "inline"))
    interviewer = rng.choice((1, 2))
    separators = _SEPARATORS_ZH if bilingual else _SEPARATORS_EN
    preferred = rng.choice(separators)

    start = _session_start(index, rng)
    seconds = rng.randrange(90 * 60, 120 * 60)
    keywords = sorted(rng.sample(range(len(_KEYWORDS)), rng.randint(10, 14)))
    header = (
        rng.choice(_BILINGUAL_TITLES if bilingual else _TITLES),
        _date_line(start, seconds),
        "**Keywords:**\n" + ", ".join(_KEYWORDS[k].capitalize() if n == 0 else _KEYWORDS[k]
                                       for n, k in enumerate(keywords)),
        "**Transcript:**",
    )

    turns: list[tuple[str, tuple[Bi, ...]]] = []

    def exchange(lines: tuple[Bi, ...]) -> None:
        for n, line in enumerate(lines):
            turns.append(("I" if n % 2 == 0 else "D", (line,)))

    exchange(rng.choice(_MIC_CHECKS))
    exchange(rng.choice(_CONSENTS))
    exchange(rng.choice(_PLANS))
    self_en, self_zh = rng.choice(_SELF_ANSWERS[driver.claims])
    if driver.group == "professional" and rng.random() < 0.7:
        self_en, self_zh = self_en + _PROFESSIONAL_NOTE[0], self_zh + _PROFESSIONAL_NOTE[1]
    exchange((rng.choice(_SELF_QUESTIONS), (self_en, self_zh)))

    all_units: list[_Unit] = []
    for n, (key, name_en, name_zh) in enumerate(CONDITIONS):
        main = _weighted(rng, ((1, 0.5), (2, 0.35), (3, 0.12), (4, 0.03)))
        follow = main < 4 and rng.random() < 0.18
        units = _draw(key, driver.drives, main + follow, rng)
        all_units.extend(units)
        q_en, q_zh = rng.choice(_QUESTIONS)
        q_en, q_zh = q_en.format(en=name_en), q_zh.format(zh=name_zh)
        if n and rng.random() < 0.4:
            ack_en, ack_zh = rng.choice(_ACKS)
            q_en, q_zh = ack_en + q_en, ack_zh + q_zh
        separator = preferred if rng.random() < 0.6 else rng.choice(separators)
        turns.append(("I", ((q_en, q_zh),)))
        turns.append(("D", _answer_lines(units[:main], separator)))
        if follow:
            turns.append(("I", (rng.choice(_FOLLOW_UPS),)))
            turns.append(("D", ((units[-1].en, units[-1].zh),)))
    exchange(rng.choice(_CLOSINGS))

    return _Interview(header, tuple(turns), tuple(all_units), marker, interviewer, bilingual)


def _format(interview: _Interview) -> str:
    blocks = list(interview.header)
    for role, lines in interview.turns:
        speaker = interview.interviewer if role == "I" else 3 - interview.interviewer
        text: list[str] = []
        for en, zh in lines:
            if interview.bilingual:
                text += [zh, TRANSLATION_PREFIX + en]
            else:
                text.append(en)
        if interview.marker == "own-line":
            blocks.append(f"**Speaker {speaker}:**\n" + "\n".join(text))
        else:
            blocks.append(f"Speaker {speaker}: " + "\n".join(text))
    return "\n\n".join(blocks) + "\n"


def render_interview(driver: SampleDriver, seed: int) -> str:
    """The whole transcript of ``driver``'s interview; identical for identical (driver, seed)."""
    return _format(_build(driver, seed))


def write_interviews(
    folder: pathlib.Path, drivers: list[SampleDriver], seed: int = 20240624
) -> list[str]:
    """Write ``folder/<driver_id>.txt`` for every driver; return the file names, sorted."""
    folder = pathlib.Path(folder)
    ids = [d.driver_id for d in drivers]
    if len(set(ids)) != len(ids):
        raise ValueError("duplicate driver ids: " + ", ".join(sorted({i for i in ids
                                                                     if ids.count(i) > 1})))
    texts = {f"{d.driver_id}.txt": render_interview(d, seed) for d in drivers}
    folder.mkdir(parents=True, exist_ok=True)
    for name in sorted(texts):
        (folder / name).write_text(texts[name], encoding="utf-8", newline="\n")
    return sorted(texts)
