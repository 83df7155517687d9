"""A deterministic synthetic human-evaluation sample (``raw/humaneval/``).

Everything is drawn from one seed. Valid participants rank and score the clips from latent
riskiness values chosen so that the effects point the way the paper reports them: DC and FC are
ranked least risky in their groups, FN less risky than DN, DC > FC > MC in the cautious group,
DR least risky in the risky group with MR slightly above FR; riskiness scores go with lower
intelligence, intelligence with human-likeness, and riskiness weakly with human-likeness. A few
careless participants answer too fast, fail a trap question, or hold no licence; they answer at
random and the validity filters remove them. The numbers are the generator's, not the study's.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from mad_data.core.options.survey import CLIPS, GROUPS
from mad_data.core.writers import csv_rows_text

SEED = 20240624

#: Part I: item, kind, negative, expected, text (the sample's own wording, not the MDSI's)
KEY = (
    ("R1", "risky", 0, "", "I enjoy the thrill of driving fast."),
    ("R2", "risky", 0, "", "I overtake slower cars whenever I get the chance."),
    ("R3", "risky", 0, "", "I drive above the speed limit when the road is clear."),
    ("R4", "risky", 0, "", "I accelerate hard when the light turns green."),
    ("C1", "cautious", 0, "", "I plan my route and leave early so I need not hurry."),
    ("C2", "cautious", 0, "", "I keep a large gap to the car ahead."),
    ("C3", "cautious", 0, "", "I slow down well before a pedestrian crossing."),
    ("C4", "cautious", 0, "", "I wait for a long gap before entering a main road."),
    ("C5", "cautious", 0, "", "I stay calm when the driver ahead is slow."),
    ("C6", "cautious", 0, "", "I give way to pedestrians even when I have priority."),
    ("C7", "cautious", 1, "", "I rarely check my mirrors before changing lanes."),
    ("C8", "cautious", 1, "", "I get impatient waiting at red lights."),
    ("T1", "trap", 0, "4", "To show that you read this item, choose option 4."),
    ("T2", "trap", 0, "2", "To show that you read this item, choose option 2."),
)

#: latent perceived riskiness per group and clip (Thurstone: rank by value + N(0, 1))
RANK_MEANS = {
    "demonstrations": {"DC": -0.9, "DN": 0.35, "DR": 0.55},
    "feedback": {"FC": -1.0, "FN": -0.1, "FR": 0.6, "DN": 0.5},
    "cautious": {"DC": 0.8, "FC": 0.0, "MC": -0.8},
    "risky": {"DR": -0.7, "FR": 0.3, "MR": 0.45},
}
#: mean riskiness score (0–10) of each clip in questionnaire 2
RISK_MEANS = {"DC": 4.0, "DN": 6.0, "DR": 6.6, "FC": 3.5, "FN": 5.2, "FR": 7.0, "MC": 2.8, "MR": 7.4}

N_Q1, N_Q2 = 60, 30
CARELESS_Q1 = {
    3: ("fast",),
    11: ("trap",),
    19: ("fast", "trap"),
    27: ("fast",),
    35: ("trap",),
    44: ("licence",),
    52: ("fast",),
}
CARELESS_Q2 = {4: ("fast",), 13: ("trap",), 22: ("fast", "trap")}

README = """\
# Human-evaluation sample (synthetic)

**Everything in this folder is synthetic.** `mad-data sample` writes it deterministically from
seed {seed}; no real participant answered it. It has the layout `docs/humaneval.md` describes, so
that `mad-data report --humaneval raw/humaneval` has something to analyse and the tests have
known answers.

| file | what |
| --- | --- |
| `key.csv` | the indicator key of Part I: 4 risky and 8 cautious indicators (C7, C8 negatively worded), two trap questions (T1 requires 4, T2 requires 2); the item texts are the sample's own |
| `participants.csv` | {n_q1} participants of questionnaire 1 and {n_q2} of questionnaire 2: age, gender, licence, answering time, Part I answers (1–6) |
| `rankings.csv` | questionnaire 1: each participant ranks the clips of the four groups, 1 = most risky |
| `scores.csv` | questionnaire 2: each participant scores the eight clips 0–10 on intelligence, riskiness, human-likeness |

{careless} participants are careless on purpose (answering faster than the clips last, a failed
trap question, no licence) and answer at random; the default validity filters remove exactly
them: {removed}.

The valid answers are drawn from latent values chosen so that the effects point the way the
paper reports them (DC and FC ranked least risky in their groups; DC > FC > MC in riskiness in
the cautious group; riskiness scores going with lower intelligence, intelligence with
human-likeness). Their sizes are the generator's, not the study's.
"""


def _csv(rows: list[list]) -> str:
    return csv_rows_text(rows)  # text cells escaped as every CSV the toolkit writes


def _part_one(rng: np.random.Generator, careless: bool, flags: tuple[str, ...]) -> list[int]:
    """Answers to the key's items; a latent style u moves risky items up and cautious ones down."""
    u = rng.normal(0.0, 1.0)
    answers = []
    for _item, kind, negative, expected, _ in KEY:
        if kind == "trap":
            wrong = [o for o in range(1, 7) if o != int(expected)]
            answers.append(int(rng.choice(wrong)) if "trap" in flags else int(expected))
            continue
        if careless:
            answers.append(int(rng.integers(1, 7)))
            continue
        direction = 1.0 if kind == "risky" else -1.0
        if negative:
            direction = -direction
        centre = 3.5 + 0.32 * direction * u
        answers.append(int(np.clip(np.rint(centre + rng.normal(0.0, 0.8)), 1, 6)))
    return answers


def write_humaneval(folder: Path, seed: int = SEED) -> list[str]:
    """Write the sample into ``folder``; returns the files written (relative names)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng([seed, 7])
    key_rows = [["item", "kind", "negative", "expected", "text"], *[list(row) for row in KEY]]
    items = [row[0] for row in KEY]
    participants = [["participant_id", "questionnaire", "age", "gender", "licence", "answer_time_s", *items]]
    rankings = [["participant_id", "group", "clip", "rank"]]
    scores = [["participant_id", "clip", "intelligence", "riskiness", "human_likeness"]]
    removed = []
    for index in range(N_Q1 + N_Q2):
        q = 1 if index < N_Q1 else 2
        number = index if q == 1 else index - N_Q1
        flags = (CARELESS_Q1 if q == 1 else CARELESS_Q2).get(number, ())
        careless = bool(flags)
        pid = f"P{index + 1:03d}"
        if careless:
            removed.append(pid)
        age = int(rng.integers(19, 55))
        gender = "male" if rng.random() < 0.52 else "female"
        licence = "no" if "licence" in flags else "yes"
        minimum = 390.0 if q == 1 else 240.0
        time_s = float(rng.uniform(0.3, 0.8) * minimum) if "fast" in flags else float(minimum + rng.gamma(4.0, 90.0))
        participants.append([pid, q, age, gender, licence, f"{time_s:.1f}", *_part_one(rng, careless, flags)])
        if q == 1:
            for group, clips in GROUPS.items():
                order = list(rng.permutation(len(clips))) if careless else None
                if order is None:
                    latent = np.array([RANK_MEANS[group][c] for c in clips]) + rng.normal(0.0, 1.0, len(clips))
                    order = list(np.argsort(-latent, kind="stable"))  # highest latent risk: rank 1
                ranks = {clips[j]: position + 1 for position, j in enumerate(order)}
                for clip in clips:
                    rankings.append([pid, group, clip, ranks[clip]])
        else:
            offset = rng.normal(0.0, 0.8)
            straight = int(rng.integers(3, 8))
            for clip in CLIPS:
                if careless:
                    scores.append([pid, clip, straight, straight, straight])
                    continue
                risk = RISK_MEANS[clip] + offset + rng.normal(0.0, 1.1)
                intelligence = 6.0 - 0.45 * (risk - 5.0) + rng.normal(0.0, 1.1)
                human = 4.5 + 0.55 * (intelligence - 6.0) + 0.35 * (risk - 5.0) + rng.normal(0.0, 1.0)
                values = [int(np.clip(np.rint(v), 0, 10)) for v in (intelligence, risk, human)]
                scores.append([pid, clip, *values])
    texts = {
        "key.csv": _csv(key_rows),
        "participants.csv": _csv(participants),
        "rankings.csv": _csv(rankings),
        "scores.csv": _csv(scores),
        "README.md": README.format(seed=seed, n_q1=N_Q1, n_q2=N_Q2, careless=len(removed), removed=", ".join(removed)),
    }
    for name, text in texts.items():
        (folder / name).write_text(text, encoding="utf-8")
    return sorted(texts)
