"""Decision processes → Situation / Reasoning / Action memory units, scored and selected.

Three steps, each a pure function of its inputs:

1. **Structure** (:func:`structure`): a unit read from an interview becomes a memory unit.
   *Situation*: the driving condition and the circumstances the text names before the driver
   acts; *Reasoning*: the rest of the decision process, in the driver's words; *Action*: one of
   the framework's atomic actions, by the bilingual cue lexicon below, with a confidence — or
   ``unmapped`` with the reason.
2. **Score** (same call): a style-cue score in [-1, 1], cautious cues against risky ones.
3. **Select** (:func:`select_demonstrations`): from the units of drivers labelled risky, the
   most risky-sounding, confident ones; from cautious drivers', the most cautious-sounding; per
   condition in turn, k per style (:class:`DemosSection`). A curation file pins, drops or
   rewrites units; it wins over the automatic choice and is recorded in provenance.

The lexicon
-----------
Each cue is a regular expression with an action (or a style) and a weight. All matches are
collected; where two overlap, negated and specific cues win over generic ones (``didn't touch
the brake`` is one maintain-speed cue, not a brake cue). A cue's weight is then scaled down when
its clause is conditional (``if``, ``如果``: ``conditional_weight``), states a motive that was not
acted on (``didn't want to``, ``不想``: ``motive_weight``), or has another road user as its
subject (``the car ahead kept braking``, ``前车减速``: ``other_subject_weight``). An action's
score is the sum of its cues' weights over the English text and, when there is one, the Chinese
original. The action is the highest score; ``confidence = top / total × min(1, top)``
(the share of the evidence, damped when the best evidence is a single weak cue). Below
``min_action_score`` the unit is ``unmapped``, and the reason says whether it only observes
(mirrors, looking), only positions the car (edging right before a U-turn) or names no action.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from mad_data.core.errors import InputError
from mad_data.demos.options import DemosSection, demos_options  # noqa: F401 (re-exported)
from mad_data.interviews.conditions import BY_KEY, KEYS
from mad_data.interviews.model import InterviewUnit
from mad_data.core.records import Action, MemoryUnit, Provenance

STYLES = ("cautious", "risky")
ACTIONS = tuple(a.value for a in Action)
UNMAPPED = "unmapped"

# ---------------------------------------------------------------------------------------------
# Options
# ---------------------------------------------------------------------------------------------


# ---------------------------------------------------------------------------------------------
# The lexicon
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Cue:
    label: str  # an action, "observe" or "position" (action lexicon); "risky"/"cautious" (style)
    pattern: str
    weight: float
    language: Literal["en", "zh"]
    priority: int = 1  # 0: negated/specific phrases, matched first; 1: phrases; 2: single words


def _en(label, pattern, weight, priority=1):
    return Cue(label, pattern, weight, "en", priority)


def _zh(label, pattern, weight, priority=1):
    return Cue(label, pattern, weight, "zh", priority)


_NOT = (r"(?:don't|do not|didn't|did not|doesn't|does not|won't|will not|never|not|no need to|without|neither|nor)"
        r"(?! (?:\w+ )?(?:want|wanted|going|like|need|needed|see|think|mind)\b)")
_OWN_LANE = r"(?:original |my |own |the original )?lane"

ACTION_CUES: tuple[Cue, ...] = (
    # --- negations: what the driver did not do says what they did -----------------------------
    _en("maintain_speed", rf"\b{_NOT} (?:\w+ ){{0,2}}(?:slow(?:ing)?|slowed)(?: down)?\b", 1.0, 0),
    _en("maintain_speed", rf"\b{_NOT} (?:\w+ ){{0,2}}(?:touch(?:ing)?|lift(?:ing)?|eas(?:e|ing)) (?:\w+ ){{0,2}}"
                          r"(?:off )?(?:the )?(?:brake|accelerator|throttle|gas)\b", 1.0, 0),
    _en("maintain_speed", rf"\b{_NOT} (?:\w+ ){{0,2}}(?:brak(?:e|ed|ing)|accelerat\w*|press(?:ing)? the brake)\b", 0.8, 0),
    _en("maintain_speed", rf"\b(?:avoid|refrain from|{_NOT}) (?:\w+ ){{0,3}}(?:overtak\w*|change lanes)\b", 0.6, 0),
    _en("normal_behavior", rf"\b{_NOT} (?:\w+ ){{0,2}}(?:stop(?:ping)?|yield(?:ing)?|give way|giving way|"
                           rf"wait(?:ing)?)\b", 0.8, 0),
    # --- stop ------------------------------------------------------------------------------------
    _en("stop", r"\b(?:come|came|coming|comes|bring|brought|bringing) (?:\w+ ){0,3}(?:to )?(?:a )?(?:\w+ )?stop\b", 1.0, 0),
    _en("stop", r"(?<!bus )\bstop(?:s|ped|ping)?\b(?! line| sign)", 1.0, 2),
    _en("stop", r"\bhalt(?:s|ed|ing)?\b", 1.0, 2),
    _en("stop", r"\bpaus(?:e|es|ed|ing)\b", 0.8, 2),
    _en("stop", r"\bwait(?:s|ed|ing)?\b", 0.7, 2),
    _en("stop", r"\b(?:yield(?:s|ed|ing)?|give(?:s)? way|gave way|giving way)\b", 0.7, 1),
    _en("stop", r"\blet(?:s|ting)? (?:\w+ ){0,5}(?:go|pass|cross|through|by)(?: \w+){0,2} first\b", 0.8, 0),
    _en("stop", r"\blet(?:s|ting)? (?:it|them|him|her) (?:go|pass|cross|by)\b", 0.6, 1),
    _en("stop", r"\b(?:turn|go|move) last\b", 0.6, 1),
    _en("stop", r"\b(?:priority is given to|give priority to|prioriti[sz]e) (?:\w+ ){0,3}(?:vehicles|cars|traffic|"
                r"pedestrians)\b", 0.6, 1),
    # --- speed_down ------------------------------------------------------------------------------
    _en("speed_down", r"\bslow(?:s|ed|ing)? (?:\w+ )?down\b", 1.0, 1),
    _en("speed_down", r"\bdecelerat\w*", 1.0, 2),
    _en("speed_down", r"\b(?:reduc|lower|cut|drop)\w* (?:\w+ ){0,2}speed\b", 1.0, 1),
    _en("speed_down", r"\bspeed (?:is |was |also )*(?:reduced|decreases|decreased|drops|dropped)\b|\blet (?:the |"
                      r"my )?speed drop\b", 1.0, 1),
    _en("speed_down", r"\b(?:apply|applies|applied|applying|press|presses|pressed|pressing|tap|taps|tapped|tapping|"
                      r"hit|engage|engaged|step on|touch(?:ed)?) (?:\w+ ){0,3}(?:brakes?|brake pedal)\b", 0.9, 1),
    _en("speed_down", r"\bbrak(?:e|es|ed|ing)\b", 0.6, 2),
    _en("speed_down", r"\b(?:eas(?:e|es|ed|ing)|let(?:s|ting)?|lift(?:s|ed|ing)?|tak(?:e|es|ing)|took) (?:\w+ ){0,2}off "
                      r"(?:the )?(?:accelerator|throttle|gas)\b", 0.9, 0),
    _en("speed_down", r"\b(?:releas(?:e|es|ed|ing)|stop(?:ped)? pressing) (?:\w+ ){0,1}(?:the )?(?:accelerator|"
                      r"throttle|gas)\b", 0.9, 0),
    _en("speed_down", r"\b(?:throttle|accelerator) off\b", 0.8, 1),
    _en("speed_down", r"\bcoast(?:s|ed|ing)?\b", 0.7, 2),
    _en("speed_down", r"\b(?:very |more |extra )?slowly\b", 0.7, 2),
    _en("speed_down", r"\bslower\b", 0.6, 2),
    _en("speed_down", r"\bat (?:a )?(?:slow|low|crawling|walking) (?:pace|speed)\b", 0.8, 1),
    _en("speed_down", r"\b(?:drop(?:ped)?|fell|fall) back\b", 0.8, 1),
    _en("speed_down", r"\b(?:inch(?:ed|es|ing)?|creep(?:s|ing)?|crept) (?:\w+ )?(?:forward|along)\b", 0.6, 1),
    _en("speed_down", r"\b(?:cover(?:s|ed|ing)?|ready on|rest(?:s|ed|ing)? on|hover(?:s|ed|"
                      r"ing)? over) (?:\w+ ){0,2}brake\b", 0.5, 1),
    _en("speed_down", r"\bfoot (?:\w+ ){0,4}on the brake\b", 0.5, 1),
    # --- speed_up --------------------------------------------------------------------------------
    _en("speed_up", r"\bspeed(?:s|ed|ing)? up\b|\bsped up\b", 1.0, 1),
    _en("speed_up", r"\baccelerat(?:e|es|ed|ing)\b", 1.0, 2),
    _en("speed_up", r"\bacceleration\b", 0.6, 2),
    _en("speed_up", r"\b(?:press|presses|pressed|pressing|step|steps|stepped|stepping|push|pushed|pushing|floor|floored|"
                    r"give|gives|gave|giving|apply|applies|applied|applying|hit) (?:\w+ ){0,3}(?:accelerator|gas|throttle)\b", 0.9, 1),
    _en("speed_up", r"\b(?:put|puts|putting) my foot down\b|\bfoot down\b", 1.0, 0),
    _en("speed_up", r"\b(?:pick(?:s|ed|ing)?|build(?:s|ing)?|built) up (?:\w+ )?speed\b|\bget(?:ting)? up to (?:\w+ ){0,2}speed\b"
                    r"|\bup to speed\b|\bspeed back\b", 0.9, 1),
    _en("speed_up", r"\bfaster\b", 0.5, 2),
    _en("speed_up", r"\b(?:rush(?:ed|es|ing)?|rac(?:e|ed|ing)|dash(?:ed|es)?)\b(?! lines?)", 0.5, 2),
    _en("speed_up", r"\b(?:beat|make|made|get through before) (?:the )?(?:light|yellow|green|amber)\b", 0.6, 1),
    # --- maintain_speed --------------------------------------------------------------------------
    _en("maintain_speed", r"\b(?:maintain(?:s|ed|ing)?|keep(?:s|ing)?|kept|hold(?:s|ing)?|held|stay(?:s|ed|ing)?) (?:\w+ ){0,4}"
                          r"(?:speed|pace|throttle(?: position)?)\b", 1.0, 1),
    _en("maintain_speed", r"\b(?:steady|constant|same|even|moderate|modest|uniform|cruising) (?:\w+ )?(?:speed|"
                          r"pace)\b", 0.8, 1),
    _en("maintain_speed", r"\b(?:at|to|within|below|under|near|stick(?:s|ing)? to|keep(?:s|ing)? to|adher(?:e|es|ing) to|"
                          r"follow(?:s|ing)?|exceed(?:s|ed|ing)?) (?:\w+ ){0,3}(?:speed )?limits?\b", 0.7, 1),
    _en("maintain_speed", r"\bcruis\w*", 0.8, 2),
    _en("maintain_speed", r"\b\d{2,3}(?:/\d{2,3})? ?(?:km/h|kph|mph|km/hr)\b", 0.3, 2),
    # --- normal_behavior -------------------------------------------------------------------------
    _en("normal_behavior", r"\b(?:drive|drives|drove|driving|go|goes|went|going|carr(?:y|ied|ying) on|pass(?:ed)?)"
                           r" (?:\w+ )?(?:normally|as usual)\b", 1.0, 0),
    _en("normal_behavior", r"\b(?:normally|as usual|like any other day)\b", 0.6, 2),
    _en("normal_behavior", r"\bnothing (?:special|to react to|really happened|to decide)\b", 0.6, 1),
    _en("normal_behavior", r"\bproceed(?:s|ed|ing)?\b", 0.6, 2),
    _en("normal_behavior", r"\bfollow(?:s|ed|ing)? (?:\w+ ){0,2}(?:lane|flow|traffic|route|car|vehicle)s?\b", 0.7, 1),
    _en("normal_behavior", r"\b(?:pass|passes|passed|passing|go|goes|went|going|get|got|drive|drove) (?:straight )?"
                           r"(?:through|across)\b", 0.5, 1),
    _en("normal_behavior", r"\bcontinu(?:e|es|ed|ing)\b", 0.5, 2),
    _en("normal_behavior", r"\b(?:turn(?:s|ed)?|go|goes|enter(?:s|ed)?) directly\b|\bdirectly (?:turn|go|enter|pass|"
                           r"proceed)\w*", 0.5, 1),
    # --- lane_changing_left / right --------------------------------------------------------------
    _en("lane_changing_left", r"\b(?:overtak\w*|pass(?:es|ed|ing)?) (?:\w+ ){0,4}(?:on|from|via|by|to) the left\b", 1.0, 0),
    _en("lane_changing_right", r"\b(?:overtak\w*|pass(?:es|ed|ing)?) (?:\w+ ){0,4}(?:on|from|via|by|to) the right\b", 1.0, 0),
    _en("lane_changing_left", r"\b(?:chang|mov|merg|switch|pull|cut|shift|go|went|swerv|slot|nip)\w* (?:\w+ ){0,3}(?:in)?to "
                              r"(?:the |my )?(?:far |very )?left\b", 1.0, 0),
    _en("lane_changing_right", r"\b(?:chang|mov|merg|switch|pull|cut|shift|go|went|swerv|slot|nip)\w* (?:\w+ ){0,3}(?:in)?to "
                               r"(?:the |my )?(?:far |very )?right\b", 1.0, 0),
    _en("lane_changing_left", r"\b(?:into|to|onto|for) (?:the |my )?(?:left|leftmost|inner|innermost|overtaking|fast) lanes?\b"
                              r"|\b(?:lane|side) on (?:my|the) left\b", 0.8, 0),
    _en("lane_changing_right", r"\b(?:into|to|onto|for) (?:the |my )?(?:right|rightmost|outer|outermost|slow) lanes?\b"
                               r"|\b(?:lane|side) on (?:my|the) right\b", 0.8, 0),
    _en("lane_changing_left", r"(?<!\bin the )(?<!\bon the )\b(?:left|leftmost|inner|innermost|overtaking|"
                              r"fast) lanes?\b", 0.4, 1),
    _en("lane_changing_right", r"(?<!\bin the )(?<!\bon the )\b(?:right|rightmost|outer|outermost|slow) lanes?\b", 0.4, 1),
    _en("lane_changing_right", rf"\b(?:return(?:s|ed|ing)?|go(?:es|ing)? back|went back|mov(?:e|es|ed|ing) back|merg(?:e|es|ed|ing) back|"
                               rf"pull(?:s|ed|ing)? (?:back )?in)(?: to| into)? (?:\w+ ){{0,2}}{_OWN_LANE}\b", 0.5, 1),
    _en("lane_changing_left", r"\bovertak\w*", 0.6, 2),
    _en("lane_changing_left", r"\b(?:chang(?:e|es|ed|ing) lanes?|lane[- ]chang\w*|(?:merging|merged|merges) lanes?|"
                              r"cut(?:s|ting)? in)\b", 0.6, 1),
    _en("lane_changing_left", r"\bmerg(?:e|es|ed|ing)\b", 0.4, 2),
    _en("lane_changing_left", r"\b(?:enter\w*|merg\w*|join\w*|mov\w*) (?:\w+ ){0,2}(?:onto |into )?the main road\b", 0.5, 1),
    _en("lane_changing_left", r"\bsignal(?:s|led|ed|ling|ing)?\b|\bindicator\b", 0.3, 2),
    # --- neither: observing, positioning ---------------------------------------------------------
    _en("observe", r"\b(?:look|check|observ|glanc|scan|watch|monitor|focus|judg|assess|estimat|confirm|notic)\w*", 0.3, 2),
    _en("observe", r"\b(?:mirrors?|attention|peripheral vision)\b", 0.3, 2),
    _en("position", r"\b(?:steer\w*|edg\w*|lean\w*|keep\w*|drive\w*|driving|stick\w*|stay\w*) (?:\w+ ){0,2}(?:to|towards|"
                    r"on|closer to|close to) the (?:right|left)(?: side)?\b", 0.4, 1),
    _en("position", r"\bsteer(?:s|ed|ing)? (?:\w+ )?(?:right|left)\b", 0.3, 2),
    _en("normal_behavior", r"\b(?:complet|finish)\w* (?:the |a |my )?(?:u-)?turn\b|"
                           r"\b(?:u-)?turn\w* (?:\w+ )?in one go\b", 0.5, 1),

    # --- Chinese ---------------------------------------------------------------------------------
    _zh("maintain_speed", r"(?:不会?|没有?|不用)(?:怎么)?(?:减速|降速|慢下来)", 1.0, 0),
    _zh("maintain_speed", r"(?:一点都?|基本)?(?:没有?|不)(?:松|收)(?:了)?油门?", 1.0, 0),
    _zh("maintain_speed", r"(?:不会?|没有?|也没)(?:踩|点|给)?(?:刹车|给油|油门)", 0.8, 0),
    _zh("maintain_speed", r"(?:尽量(?:都)?不|不会?|没有?)(?:变道)?超车", 0.6, 0),
    _zh("normal_behavior", r"(?:不会?|没有?)(?:避让|让行|让车|让|停车|停下|停)", 0.8, 0),
    _zh("stop", r"刹停|停(?:车|下|住|稳|了|一下)(?![场位线])|停(?![车止留])", 1.0, 1),
    _zh("stop", r"等(?:待|着|一下|它|他|对方|车|红灯)|等到", 0.7, 1),
    _zh("stop", r"让(?:它|他|她|他们|行人|人|车|对方|对向车|其他车|直行)?(?:先)(?:走|过|行)|最后再转", 0.8, 0),
    _zh("stop", r"让行|避让|让道|礼让|让一下|让他一下|优先让", 0.7, 1),
    _zh("speed_down", r"减速|降速|降下来|慢下来|降到很慢", 1.0, 1),
    _zh("speed_down", r"踩(?:一脚|一下|着)?(?:脚)?刹车|点刹|轻踩刹车|刹车", 0.8, 1),
    _zh("speed_down", r"带(?:着)?(?:一点|一半的|点)?刹车|脚(?:放|带|踏|一直在|在)(?:在)?刹车|刹车上放着脚", 0.5, 0),
    _zh("speed_down", r"收油|松(?:了|开)?油门|送开油门|不踩油门", 0.9, 0),
    _zh("speed_down", r"滑行|溜车|往前蹭|往前挪|慢慢(?:开|走|往|地)", 0.6, 1),
    _zh("speed_down", r"慢(?:一点|点|行)?", 0.3, 2),
    _zh("speed_up", r"猛踩油门|一脚油门|踩深油门|油门(?:会)?(?:踩)?很重|猛加速", 1.0, 0),
    _zh("speed_up", r"加速|提速|加快", 1.0, 1),
    _zh("speed_up", r"给(?:一大脚)?油(?:门)?|加油门?|踩油门|补油", 0.9, 1),
    _zh("speed_up", r"快速(?:通过|进入|进弯|驶入|过)|冲(?:了)?过去|抢(?:在|先)", 0.6, 1),
    _zh("maintain_speed", r"保持(?:原来的|一个|当时的)?(?:不快的|适中的)?(?:车速|速度)|维持(?:原来的|当时的)?(?:车速|速度)|速度维持|"
                          r"匀速|稳速|油门保持|恒定", 1.0, 1),
    _zh("maintain_speed", r"(?:按|跟着|卡|顶着?|贴着|按照)(?:最高)?限速|限速(?:多少)?开多少|超速|低于限速|比限速", 0.7, 1),
    _zh("maintain_speed", r"\d{2,3}(?:/\d{2,3})?(?:码|迈|公里|km/h)", 0.3, 2),
    _zh("normal_behavior", r"正常(?:开|行驶|通过|走|速度|驶入)?|照常|跟(?:着)?(?:车流|前车)|跟着前车", 0.7, 1),
    _zh("normal_behavior", r"直接(?:通过|过去|走|进入|右转|左转|转|掉头|打过|开)|就走|继续|过去了", 0.5, 1),
    _zh("normal_behavior", r"通过", 0.3, 2),
    _zh("normal_behavior", r"一把(?:完成)?(?:掉头|掉过去|调过去|调)|一次性(?:完成)?掉头|掉头(?:成功|通过)", 0.5, 1),
    _zh("lane_changing_left", r"(?:左侧|左边|左)超车|往左(?:边)?(?:变道|超车|并)|向左(?:变道|并道|并)|"
                              r"(?:并|变|切|换|进)(?:到|入)?(?:了)?(?:最)?左(?:边|侧)?(?:的)?(?:车)?道?", 1.0, 0),
    _zh("lane_changing_right", r"(?:右侧|右边|右)超车|往右(?:边)?(?:变道|超车|并)|向右(?:变道|并道|并)|"
                               r"(?:并|变|切|换)(?:到|入)(?:了)?右(?:边|侧)?(?:的)?(?:车)?道?", 1.0, 0),
    _zh("lane_changing_left", r"左(?:边|侧)(?:的)?车道|(?:最)?内(?:侧)?道", 0.5, 1),
    _zh("lane_changing_right", r"右(?:边|侧)(?:的)?车道|回(?:到)?(?:原)?(?:车)?道", 0.5, 1),
    _zh("lane_changing_left", r"超车|变道|并线|并道|汇入|借道|进入主路|进主路|驶入主路", 0.6, 2),
    _zh("lane_changing_left", r"打(?:转向)?灯|转向灯", 0.3, 2),
    _zh("observe", r"看|观察|注意|判断|确认|关注|后视镜|反光镜|余光|扫视", 0.3, 2),
    _zh("position", r"往右(?:打|靠|贴)|向右(?:打|靠)|靠右|贴右|往右侧|往左(?:打|靠)|靠左|贴(?:着)?(?:栏杆|护栏)", 0.4, 1),
)

STYLE_CUES: tuple[Cue, ...] = (
    _en("risky", r"\b(?:didn't|did not|don't|do not|wasn't|was not|not|never) (?:want(?:ed)?|going|like|mean) to "
                 r"(?:wait|stop|slow|sit|brake|queue|hang|hold)\w*|\bno reason to (?:go slower|slow|wait)\b", 1.0, 0),
    _en("risky", rf"\b{_NOT} (?:\w+ ){{0,2}}(?:yield|give way|wait|stop|slow|brake|lift|hesitat|touch the brake)\w*", 1.0, 0),
    _en("cautious", rf"\b(?:avoid|refrain from|{_NOT}) (?:\w+ ){{0,3}}(?:overtak\w*|speeding|rush\w*|hurry\w*|"
                    rf"tailgat\w*)\b", 0.8, 0),
    _en("cautious", r"\b(?:yield\w*|give way|gave way|giving way)\b|\blet(?:s|ting)? (?:\w+ ){0,5}(?:go|pass|cross|through|by)"
                    r"(?: \w+){0,2} first\b", 1.0, 1),
    _en("cautious", r"\bslow(?:s|ed|ing)? (?:\w+ )?down\b|\bdecelerat\w*|\bslowly\b|\breduc\w* (?:\w+ )?speed\b", 0.8, 1),
    _en("cautious", r"\bcareful\w*|\bcautious\w*|\bcaution\b|\bpatien\w*|\bvigilant\b|\bwary\b", 1.0, 1),
    _en("cautious", r"\bsafe(?:ly|ty|r|st)?\b", 0.6, 2),
    _en("cautious", r"\b(?:safe|generous|greater|larger|longer|big|significant) (?:following )?distance\b|\bkeep\w* "
                    r"(?:a |my |the )?(?:\w+ )?distance\b|\b(?:three|3)[- ]second\b", 0.8, 1),
    _en("cautious", r"\bwait\w*|\bstop\w*|\bpaus\w*", 0.5, 2),
    _en("cautious", r"\bpriority (?:is given )?to\b|\bgive priority\b|\bgo last\b|\bturn last\b", 0.8, 1),
    _en("cautious", r"\bin advance\b|\bearly\b|\bwell before\b|\bahead of time\b|\bbeforehand\b", 0.5, 1),
    _en("cautious", r"\b(?:twice|multiple times|repeatedly|several times|again)\b", 0.4, 2),
    _en("cautious", r"\b(?:prepar\w*|ready) to (?:brake|stop|yield)\b|\bcover\w* the brake\b|"
                    r"\bfoot (?:\w+ ){0,4}on the brake\b", 0.6, 1),
    _en("cautious", r"\b(?:below|under) the (?:speed )?limit\b|\bdon't exceed\b|\bnot exceed\b", 0.8, 0),
    _en("cautious", r"\b(?:rather|prefer to|would sooner) (?:\w+ ){0,3}(?:wait|stop|slow|lose|arrive late|let)\w*", 0.8, 1),
    _en("cautious", r"\bnot worth the risk\b|\bwasn't worth\b|\bno prize\b|\bsafer choice\b", 0.8, 0),
    _en("cautious", r"\b(?:smooth|gentl|gradual|steadi)\w*", 0.4, 2),
    _en("risky", r"\bput my foot down\b|\bfoot down\b|\bplenty of throttle\b|\b(?:press\w*|step\w*) (?:\w+ ){0,2}"
                 r"(?:accelerator|gas|throttle) (?:hard|firmly|deep\w*)\b|\baggressive\w*|\bhard on the\b", 1.0, 0),
    _en("risky", r"\baccelerat(?:e|es|ed|ing)\b|\bspeed(?:s|ed|ing)? up\b|\bsped up\b", 0.7, 1),
    _en("risky", r"\bfast(?:er)?\b|\bquick(?:ly)?\b|\brapid(?:ly)?\b|\bswift(?:ly)?\b", 0.5, 2),
    _en("risky", r"\bovertak\w*", 0.7, 2),
    _en("risky", r"\b(?:cut|cuts|cutting|squeez\w*|nip\w*|slip\w*|swerv\w*) (?:\w+ ){0,2}(?:in|into|across|through|"
                 r"over)\b", 0.8, 1),
    _en("risky", r"\b(?:tight|small|short|narrow) gap\b|\brisk(?:ed|ing)? it\b", 0.8, 1),
    _en("risky", r"\bexceed\w*|\bover the (?:speed )?limit\b|\babove the (?:speed )?limit\b|\bspeeding\b|"
                 r"\bright at the limit\b", 1.0, 1),
    _en("risky", r"\b(?:close|closely|short|shorter|small|smaller) (?:following )?(?:distance|gap)\b|\bfollow\w* (?:\w+ )?"
                 r"(?:close|closely)\b|\btailgat\w*|\bcloser\b", 0.8, 1),
    _en("risky", r"\bimpatien\w*|\bhurry\b|\brush\w*|\bhate (?:stopping|waiting)\b|\bget(?:ting)? going\b", 1.0, 1),
    _en("risky", r"\bnever get anywhere\b|\bwait(?:ing)? forever\b|\bfor ages\b|\bwhole (?:cycle|line of them)\b", 0.8, 1),
    _en("risky", r"\bhesitation is not\b|\bwithout hesitat\w*|\bno hesitation\b|\bdidn't hesitate\b", 0.8, 0),
    _en("risky", r"\b(?:beat|run|running|chase|chasing|racing|race|make|made) (?:\w+ )?(?:the |a )?(?:light|yellow|"
                 r"green|amber)\b", 1.0, 1),
    _en("risky", r"\bfirst away\b|\bget(?:ting)? away before\b|\bahead of (?:it|them|the others)\b", 0.8, 1),
    _en("risky", r"\bhonk\w*|\bhorn\b", 0.5, 2),
    _zh("risky", r"不(?:会)?(?:让车|让行|避让|让)|没(?:有)?(?:避让|让)|不减速|没有?减速|不(?:踩)?刹车|没松油门|不停|不能犹豫|不犹豫", 1.0, 0),
    _zh("cautious", r"尽量(?:都)?不超车|不(?:会)?超车|没必要超|不(?:会)?超过", 0.8, 0),
    _zh("cautious", r"让行|避让|让(?:它|他|她|他们|行人|人|车|对方|其他车)?先(?:走|过)|礼让|让道|让一下", 1.0, 1),
    _zh("cautious", r"减速|降速|慢下来|慢慢|慢(?:一点|点)?", 0.8, 1),
    _zh("cautious", r"小心|谨慎|仔细|耐心|警惕|担心", 1.0, 1),
    _zh("cautious", r"安全", 0.6, 2),
    _zh("cautious", r"保持(?:.{0,4})(?:距离|车距)|车距(?:比较)?(?:大|远)|离得?(?:很)?远", 0.8, 1),
    _zh("cautious", r"等(?:待|着|一下|它|他|到)|停", 0.5, 2),
    _zh("cautious", r"提前|很早|早早", 0.5, 2),
    _zh("cautious", r"两次|多次|反复|来回", 0.4, 2),
    _zh("cautious", r"低于限速|比限速低|不会超过", 0.8, 0),
    _zh("cautious", r"平稳|稳|缓|轻轻|柔和", 0.4, 2),
    _zh("risky", r"猛踩|一脚油门|踩深|油门(?:会)?(?:踩)?很重|猛加速|激进|给一大脚油", 1.0, 0),
    _zh("risky", r"加速|提速", 0.7, 1),
    _zh("risky", r"快|迅速|赶紧", 0.5, 2),
    _zh("risky", r"超车", 0.7, 2),
    _zh("risky", r"加塞|插(?:进|队)|抢|钻|切(?:到|进|入)?", 0.8, 1),
    _zh("risky", r"超速|超一点|超10%|超过限速", 1.0, 1),
    _zh("risky", r"跟车(?:距离)?(?:通常)?(?:比较)?近|车距(?:也)?(?:比较)?(?:近|短|小)|贴着前车|跟得(?:很)?紧", 0.8, 1),
    _zh("risky", r"着急|急|不耐烦", 0.8, 2),
    _zh("risky", r"冒险|试一下|赌", 0.6, 2),
    _zh("risky", r"赶(?:黄灯|绿灯|灯)|闯", 1.0, 1),
    _zh("risky", r"喇叭", 0.5, 2),
)

_CLAUSE = {"en": re.compile(r"[,;:.!?\n()]|\bbut\b|\bwhile\b"), "zh": re.compile(r"[，,；;：:。！？!?\n（）()]|但是?|而且")}
_CONDITIONAL = {"en": re.compile(r"\b(?:if|unless|in case|even if|whether|should (?:someone|a|the))\b"),
                "zh": re.compile(r"如果|要是|假如|万一|即使|哪怕|要不然|否则")}
_MOTIVE = {"en": re.compile(r"\b(?:don't|do not|didn't|did not|wasn't|was not|not|never)\s+(?:\w+\s+)?(?:want|wanted|going|like|"
                            r"liked|feel like|need|needed|prefer|see why)\b|\bhate\b|\brather than\b|\binstead of\b|\bwould have\b"
                            r"|\bwant(?:ed|s)?\b|\bin order to\b|\bso that\b|\b(?:room|time|ready|prepared) to\b"
                            r"|\bcould have\b|\bmight have\b|\bworse\b|\bintend\w*|\bplan(?:ned|ning)? to\b|\btempted\b"),
           "zh": re.compile(r"不想|不愿|没必要|不喜欢|可不想|受不了|反而|要不然|不然|想让|想要|打算|本来想|原本想|准备好?|以便|为了")}
#: anywhere in the clause: the sentence talks about what would have happened, not what was done
_COUNTERFACTUAL = {"en": re.compile(r"\b(?:would|could|might) (?:have|be|mean)\b|\bwould've\b|\b(?:is|was|felt|feels) (?:even )?worse\b"
                                    r"|\bnever get anywhere\b|\bforever\b|\bfor ages\b"),
                   "zh": re.compile(r"的话要等|就没法|反而更|更危险|要等好久|就白走")}
_CONCLUSION = {"en": re.compile(r"\b(?:so|therefore|thus|then|hence|which is why)\b"), "zh": re.compile(r"所以|因此|于是|然后|就")}
_OTHER = {"en": re.compile(r"\b(?:the|a|an|that|this|another|other|some|any|each|every|two|three|many|no)\s+(?:\w+\s+){0,3}?"
                           r"(?:car|cars|vehicle|vehicles|taxi|bus|buses|truck|van|driver|drivers|motorcycle|motorbike|scooter|scooters|"
                           r"cyclist|cyclists|bike|bikes|pedestrian|pedestrians|person|people|rider|queue|traffic|light)\b"
                           r"|\b(?:he|she|they|someone|somebody|everyone|anyone|no one|nobody|others|people|pedestrians|cyclists|vehicles|cars|buses|trucks|taxis|bikes)\b"),
          "zh": re.compile(r"前车|后车|对向车|对面的?车|那辆车|这辆车|出租车|公交车|大车|货车|他们|(?<!其)他|她|它|行人|非机动车|电动车|"
                           r"摩托车|外卖|骑手|别人|其他车|对方|有人|车辆|其(?=有|在|会|要)")}
_HEDGE = {"en": re.compile(r"\b(?:might|may|could|possibly|perhaps|maybe|sometimes|occasionally|at times)\b"),
          "zh": re.compile(r"可能|也许|偶尔|有时")}
_STEERING = {"en": re.compile(r"\b(?:steering|wheel|steer\w*)\b"), "zh": re.compile(r"方向盘|回方向|打方向")}
_SELF = {"en": re.compile(r"\b(?:i|i'm|i'd|i'll|i've|we)\b"), "zh": re.compile(r"我(?!的)|自己")}


@dataclass(frozen=True)
class Hit:
    label: str
    start: int
    end: int
    text: str
    weight: float  # after clause modifiers
    language: str
    note: str = ""  # which modifier applied


def _compiled(cues: tuple[Cue, ...]):
    return [(cue, re.compile(cue.pattern, re.IGNORECASE if cue.language == "en" else 0)) for cue in cues]


_ACTION_TABLE = _compiled(ACTION_CUES)
_STYLE_TABLE = _compiled(STYLE_CUES)


def _clause_start(text: str, position: int, language: str) -> int:
    start = 0
    for match in _CLAUSE[language].finditer(text, 0, position):
        start = match.end()
    return start


def _other_subject(clause: str, language: str) -> bool:
    """Whether the nearest subject before the cue is another road user (``the car ahead kept
    braking``), not the driver; a road user after a preposition (``check for cars``) is an object."""
    others = list(_OTHER[language].finditer(clause))
    if not others:
        return False
    last = others[-1]
    selves = [m.start() for m in _SELF[language].finditer(clause)]
    if selves and selves[-1] > last.start():
        return False
    before = clause[:last.start()]
    after = clause[last.end():]
    if language == "en":
        noun = last.group(0).split()[-1]
        words = clause[:last.end() - len(noun)].split()
        skipped = False
        while words:
            if words[-1] in _DETERMINERS or words[-1].endswith("ing"):
                words.pop()
                skipped = True
            elif words[-1] in ("and", "or") and len(words) >= 2:
                words = words[:-2]
            else:
                break
        if words and (words[-1] in _PREPOSITIONS or (words[-1] == "to" and skipped)):
            return False
        return len(after.split()) <= 6
    if before.endswith(("让", "给", "对", "看", "等", "跟", "和", "与", "比", "离", "被")):
        return False
    return len(after) <= 3


_PREPOSITIONS = {"for", "at", "with", "about", "behind", "from", "than", "on", "in", "into", "around", "toward",
                 "towards", "past", "beside", "near", "by", "let", "letting", "lets"}
_DETERMINERS = {"the", "a", "an", "other", "any", "some", "all", "two", "three", "many", "that", "this", "another", "each",
                "every", "no", "those", "these", "large", "small", "big", "slow", "fast", "parked"}
_SPEED_LABELS = {"speed_down", "speed_up", "maintain_speed", "lane_changing_right", "lane_changing_left"}


_SENTENCE_END = {"en": re.compile(r"[.!?;\n]"), "zh": re.compile(r"[。！？；;!?\n]")}


def _counterfactual(text: str, position: int, language: str) -> re.Match | None:
    """A counterfactual phrase in the sentence around ``position`` (``I'd never get anywhere``)."""
    start = 0
    for match in _SENTENCE_END[language].finditer(text, 0, position):
        start = match.end()
    end = _SENTENCE_END[language].search(text, position)
    return _COUNTERFACTUAL[language].search(text, start, end.start() if end else len(text))


def _modifier(text: str, start: int, language: str, options: DemosSection, label: str = "") -> tuple[float, str]:
    clause = text[_clause_start(text, start, language):start]
    counterfactual = _counterfactual(text, start, language)
    if label in STYLES:  # a motive or a condition shows a style as much as an act does
        if _other_subject(clause, language):
            return options.other_subject_weight, "other road user"
        if counterfactual and not counterfactual.start() <= start < counterfactual.end():
            return options.motive_weight, "counterfactual"
        return 1.0, ""
    if _MOTIVE[language].search(clause) or counterfactual:
        return options.motive_weight, "motive"
    if _other_subject(clause, language):
        return options.other_subject_weight, "other road user"
    if label in _SPEED_LABELS and _STEERING[language].search(clause):
        return options.other_subject_weight, "about the steering"
    factor, notes = 1.0, []
    if _CONDITIONAL[language].search(clause):
        factor, notes = factor * options.conditional_weight, notes + ["conditional"]
    if _HEDGE[language].search(clause):
        factor, notes = factor * options.hedge_weight, notes + ["hedged"]
    if _CONCLUSION[language].search(clause):
        factor, notes = factor * options.conclusion_weight, notes + ["conclusion"]
    return factor, ", ".join(notes)


def find_cues(text: str | None, language: str, table, options: DemosSection | None = None) -> list[Hit]:
    """The cues of ``table`` in ``text``, overlaps resolved (priority, then longer, then earlier),
    each weighted by its clause."""
    if not text:
        return []
    options = options or DemosSection()
    lowered = text.lower() if language == "en" else text
    if len(lowered) != len(text):  # a character whose lower case is longer: keep offsets exact
        lowered = text
    found = []
    for cue, pattern in table:
        if cue.language != language:
            continue
        for match in pattern.finditer(lowered):
            if match.end() > match.start():
                found.append((cue.priority, -(match.end() - match.start()), match.start(), match.end(), cue))
    found.sort(key=lambda item: item[:3])
    taken: list[tuple[int, int]] = []
    hits = []
    for _, _, start, end, cue in found:
        if any(start < e and s < end for s, e in taken):
            continue
        taken.append((start, end))
        factor, note = _modifier(lowered, start, language, options, cue.label)
        hits.append(Hit(cue.label, start, end, text[start:end], cue.weight * factor, language, note))
    hits.sort(key=lambda h: h.start)
    return hits


@dataclass(frozen=True)
class ActionMapping:
    action: str  # an Action value or "unmapped"
    confidence: float
    scores: dict[str, float]
    cues: tuple[str, ...]  # "speed_down: slow down", ...
    reason: str | None = None  # why unmapped


_MANNER = {"en": re.compile(r"^(?:(?:very |more |extra )?slowly|slower|gently|gradually)$"), "zh": re.compile(r"^慢")}


def _drop_manner_adverbs(hits: list[Hit]) -> list[Hit]:
    """"Built up speed slowly", "慢慢加速": the adverb says how the driver sped up, it is not a
    second action."""
    ups = [h for h in hits if h.label == "speed_up"]
    kept = []
    for hit in hits:
        if hit.label == "speed_down" and _MANNER[hit.language].match(hit.text.lower()):
            reach = 25 if hit.language == "en" else 4
            if any(u.language == hit.language and (0 <= u.start - hit.end <= reach or 0 <= hit.start - u.end <= reach)
                   for u in ups):
                continue
        kept.append(hit)
    return kept


#: the action a condition's question usually asks about (see DemosSection.condition_prior)
CONDITION_PRIORS = {"steady_straight": "maintain_speed", "straight_accelerating": "speed_up",
                    "lane_change_overtake": "lane_changing_left"}


def map_action(text_en: str | None, text_zh: str | None = None, options: DemosSection | None = None,
               condition: str | None = None) -> ActionMapping:
    """The atomic action a decision process names, by the bilingual lexicon."""
    options = options or DemosSection()
    hits = find_cues(text_en, "en", _ACTION_TABLE, options) + find_cues(text_zh, "zh", _ACTION_TABLE, options)
    hits = _drop_manner_adverbs(hits)
    scores: dict[str, float] = {}
    first: dict[str, tuple[int, int]] = {}
    for hit in hits:
        scores[hit.label] = scores.get(hit.label, 0.0) + hit.weight
        first.setdefault(hit.label, (0 if hit.language == "en" else 1, hit.start))
    cues = tuple(f"{h.label}: {h.text}" + (f" ({h.note})" if h.note else "") for h in hits)
    prior = CONDITION_PRIORS.get(condition or "")
    if prior and options.condition_prior and any(a in ACTIONS for a in scores):
        scores[prior] = scores.get(prior, 0.0) + options.condition_prior
        first.setdefault(prior, (2, 0))
        cues += (f"{prior}: condition prior {options.condition_prior}",)
    actions = {a: round(s, 6) for a, s in scores.items() if a in ACTIONS}
    if not actions or max(actions.values()) < options.min_action_score:
        strongest = max(actions.items(), key=lambda item: item[1]) if actions else None
        if scores.get("position", 0) > 0 and (not strongest or strongest[1] < options.min_action_score):
            reason = "only positions or steers the car (no atomic action)"
        elif scores.get("observe", 0) > 0:
            reason = "only observes (looking, mirrors); no atomic action"
        else:
            reason = "names no driving action"
        if strongest:
            reason += f"; strongest cue {strongest[0]} {strongest[1]:.2f} < min_action_score {options.min_action_score}"
        return ActionMapping(UNMAPPED, 0.0, actions, cues, reason)
    ranked = sorted(actions.items(), key=lambda item: (-item[1], first[item[0]], ACTIONS.index(item[0])))
    top, score = ranked[0]
    total = sum(actions.values())
    confidence = round(score / total * min(1.0, score), 3)
    return ActionMapping(top, confidence, actions, cues)


@dataclass(frozen=True)
class StyleScore:
    score: float  # (risky - cautious) / (risky + cautious), 0 without cues
    risky: float
    cautious: float
    cues: tuple[str, ...]


def style_score(text_en: str | None, text_zh: str | None = None, options: DemosSection | None = None) -> StyleScore:
    """Cautious against risky cues: -1 all cautious, +1 all risky, 0 none or balanced."""
    options = options or DemosSection()
    hits = find_cues(text_en, "en", _STYLE_TABLE, options) + find_cues(text_zh, "zh", _STYLE_TABLE, options)
    risky = round(sum(h.weight for h in hits if h.label == "risky"), 6)
    cautious = round(sum(h.weight for h in hits if h.label == "cautious"), 6)
    total = risky + cautious
    score = round((risky - cautious) / total, 3) if total else 0.0
    return StyleScore(score, risky, cautious, tuple(f"{h.label}: {h.text}" + (f" ({h.note})" if h.note else "")
                                                    for h in hits))


# ---------------------------------------------------------------------------------------------
# Structuring
# ---------------------------------------------------------------------------------------------

_SENTENCE = {"en": re.compile(r"(?<=[.!?;])\s+|\n+"), "zh": re.compile(r"(?<=[。！？；;!?])|\n+")}
_CIRCUMSTANCE = re.compile(r"^(?:when|if|upon|before|after|at|on|in|while|during|for|approaching|as|once|turning|"
                           r"making|entering|changing|crossing|here|at that point)\b[^,:;]*[,:]", re.IGNORECASE)
_CIRCUMSTANCE_ZH = re.compile(r"^[^，。；：,:;]{1,30}(?:的时候|时|前|后|之前|之后|路口|：|:)[，,：:]?")


def _flat(text: str, language: str) -> str:
    if language == "zh":
        text = re.sub(r"\s*\n\s*", "", text)
    return " ".join(text.split())


def _sentences(text: str, language: str) -> list[str]:
    return [s.strip() for s in _SENTENCE[language].split(text) if s and s.strip()]


def condition_label(condition: str | None, language: str = "en") -> str:
    if condition is None:
        return "While driving" if language == "en" else "行驶中"
    found = BY_KEY[condition]
    return found.label if language == "en" else found.names_zh[0]


def situation_and_reasoning(text: str, condition: str | None, language: str, action: str,
                            options: DemosSection | None = None) -> tuple[str, str]:
    """Situation: the condition, then the circumstances named before the driver acts — the
    sentences before the first one with an action cue (at most ``situation_sentences``), or a
    leading "When …," clause; Reasoning: the rest of the text (all of it in the second case)."""
    options = options or DemosSection()
    flat = _flat(text, language)
    label = condition_label(condition, language)
    colon = ": " if language == "en" else "："
    sentences = _sentences(flat, language)
    lead: list[str] = []
    if action != UNMAPPED and options.situation_sentences and len(sentences) > 1:
        table = [(c, p) for c, p in _ACTION_TABLE if c.label in ACTIONS]
        for sentence in sentences[:-1]:
            if len(lead) >= options.situation_sentences:
                break
            hits = find_cues(sentence, language, table, options)
            if any(h.weight >= 0.5 for h in hits):
                break
            lead.append(sentence)
    if lead:
        rest = sentences[len(lead):]
        joiner = " " if language == "en" else ""
        return f"{label}{colon}{joiner.join(lead)}", joiner.join(rest)
    pattern = _CIRCUMSTANCE if language == "en" else _CIRCUMSTANCE_ZH
    match = pattern.match(flat)
    if match and match.end() < len(flat):
        circumstance = flat[:match.end()].rstrip(",:，：").strip()
        return f"{label}{colon}{circumstance}", flat
    return label + ("." if language == "en" else "。"), flat


class ScoredUnit(BaseModel):
    """One row of ``processed/demonstrations/units.parquet``: a unit read from an interview,
    structured and scored."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    unit: InterviewUnit
    driver_label: Literal["cautious", "risky", "unlabelled"] = "unlabelled"
    situation: str
    reasoning: str
    action: str = Field(description="an atomic action or 'unmapped'")
    action_confidence: float
    unmapped_reason: str | None = None
    action_cues: tuple[str, ...] = ()
    style_score: float
    risky_cues: float
    cautious_cues: float
    style_cues: tuple[str, ...] = ()
    curation: str | None = None  # what the curation file did to it


def structure(unit: InterviewUnit, options: DemosSection | None = None, driver_label: str = "unlabelled") -> ScoredUnit:
    """Situation / Reasoning / Action, confidence and style-cue score of one unit."""
    options = options or DemosSection()
    english = unit.text_en
    chinese = unit.text_zh
    mapping = map_action(english, chinese, options, unit.condition)
    cues = style_score(english, chinese, options)
    language = options.language if (english if options.language == "en" else chinese) else unit.language
    text = (english if language == "en" else chinese) or unit.text
    situation, reasoning = situation_and_reasoning(text, unit.condition, language, mapping.action, options)
    return ScoredUnit(
        unit=unit, driver_label=driver_label, situation=situation, reasoning=reasoning or situation,
        action=mapping.action, action_confidence=mapping.confidence, unmapped_reason=mapping.reason,
        action_cues=mapping.cues, style_score=cues.score, risky_cues=cues.risky, cautious_cues=cues.cautious,
        style_cues=cues.cues,
    )


# ---------------------------------------------------------------------------------------------
# Records: what the framework loads
# ---------------------------------------------------------------------------------------------


class PromptUnit(MemoryUnit):
    """A memory unit that renders itself as the framework's prompt files write one."""

    def to_prompt_json(self) -> str:
        """``{"Situation": "...", "Reasoning": "...", "Action": "..."}`` — the key order, separators and
        raw UTF-8 of the framework's prompt files (``json.dumps`` defaults otherwise)."""
        return prompt_json(self)


def prompt_json(unit: MemoryUnit) -> str:
    return json.dumps({"Situation": unit.situation, "Reasoning": unit.reasoning, "Action": unit.action.value},
                      ensure_ascii=False)


class DemoProvenance(Provenance):
    """Where a demonstration came from: file, sheet and cell or line, character span, driver,
    condition, and what curation did."""

    unit_id: str
    span_start: int = Field(ge=0, description="character offset of the unit's first character")
    span_end: int = Field(ge=0)
    driver_id: str
    condition: str | None
    zh_cell: str | None = None
    zh_line: int | None = None
    zh_span_start: int | None = None
    zh_span_end: int | None = None
    curation: str | None = Field(default=None, description="pinned / rewritten by the curation file, with its line")


class Demonstration(PromptUnit):
    """One line of ``processed/demonstrations/<style>.jsonl``."""

    style: Literal["cautious", "risky"]
    rank: int = Field(ge=1, description="order in the prompt")
    driver_id: str
    condition: str | None
    condition_label: str
    action_confidence: float
    style_score: float
    chosen_by: Literal["automatic", "pinned"]
    selection: str = Field(description="the [demos] choice that produced it")
    text: str = Field(description="the decision process as the interview states it")
    text_zh: str | None = None
    provenance: DemoProvenance

    def to_jsonl(self) -> str:
        return json.dumps(self.model_dump(mode="json", by_alias=True), ensure_ascii=False)


# ---------------------------------------------------------------------------------------------
# Curation
# ---------------------------------------------------------------------------------------------


class CurationEntry(BaseModel):
    """One line of a curation file."""

    model_config = ConfigDict(extra="forbid", frozen=True, populate_by_name=True)

    unit: str = Field(description="unit_id as in units.parquet")
    op: Literal["pin", "drop", "rewrite"]
    style: Literal["cautious", "risky"] | None = Field(default=None, description="pin: the style it demonstrates")
    situation: str | None = Field(default=None, alias="Situation", min_length=1)
    reasoning: str | None = Field(default=None, alias="Reasoning", min_length=1)
    action: Action | None = Field(default=None, alias="Action")
    note: str | None = None


@dataclass
class Curation:
    source: str
    pins: list[tuple[CurationEntry, int]] = field(default_factory=list)
    drops: dict[str, tuple[CurationEntry, int]] = field(default_factory=dict)
    rewrites: dict[str, list[tuple[CurationEntry, int]]] = field(default_factory=dict)


def read_curation(path: str | Path, known_units: set[str] | None = None, source: str | None = None) -> Curation:
    """Read a curation file: one JSON object per line (blank lines and ``#`` lines skipped)."""
    path = Path(path)
    source = source or path.name
    if not path.is_file():
        raise InputError(path, "curation file not found (demos.curation)")
    try:
        lines = path.read_bytes().decode("utf-8-sig").split("\n")
    except UnicodeDecodeError:
        raise InputError(path, "not UTF-8 text") from None
    curation = Curation(source)
    pinned: dict[str, int] = {}
    for number, line in enumerate(lines, 1):
        stripped = line.strip()
        if not stripped or stripped.startswith("#"):
            continue
        try:
            data = json.loads(stripped)
        except json.JSONDecodeError as exc:
            raise InputError(path, f"not valid JSON: {exc.msg} (column {exc.colno})", line=number) from None
        try:
            entry = CurationEntry.model_validate(data)
        except ValidationError as exc:
            first = exc.errors()[0]
            raise InputError(path, first["msg"], line=number,
                             field=".".join(str(p) for p in first["loc"]) or None) from None
        if known_units is not None and entry.unit not in known_units:
            raise InputError(path, f"no unit {entry.unit!r} (see units.parquet for the ids)", line=number, field="unit")
        if entry.op == "rewrite":
            if entry.situation is None and entry.reasoning is None and entry.action is None:
                raise InputError(path, "a rewrite needs Situation, Reasoning or Action", line=number)
            curation.rewrites.setdefault(entry.unit, []).append((entry, number))
        elif entry.op == "drop":
            if entry.unit in pinned:
                raise InputError(path, f"unit {entry.unit!r} is pinned on line {pinned[entry.unit]}", line=number)
            curation.drops[entry.unit] = (entry, number)
        else:
            if entry.unit in curation.drops:
                raise InputError(path, f"unit {entry.unit!r} is dropped on line {curation.drops[entry.unit][1]}",
                                 line=number)
            if entry.unit in pinned:
                raise InputError(path, f"unit {entry.unit!r} is pinned already on line {pinned[entry.unit]}", line=number)
            pinned[entry.unit] = number
            curation.pins.append((entry, number))
    return curation


def apply_rewrites(scored: ScoredUnit, curation: Curation | None) -> ScoredUnit:
    if curation is None or scored.unit.unit_id not in curation.rewrites:
        return scored
    update: dict = {}
    notes = []
    for entry, number in curation.rewrites[scored.unit.unit_id]:
        changed = []
        if entry.situation is not None:
            update["situation"] = entry.situation
            changed.append("Situation")
        if entry.reasoning is not None:
            update["reasoning"] = entry.reasoning
            changed.append("Reasoning")
        if entry.action is not None:
            update.update(action=entry.action.value, action_confidence=1.0, unmapped_reason=None)
            changed.append("Action")
        notes.append(f"rewritten {', '.join(changed)} ({curation.source}:{number})")
    update["curation"] = "; ".join(filter(None, [scored.curation, *notes]))
    return scored.model_copy(update=update)


# ---------------------------------------------------------------------------------------------
# Selection
# ---------------------------------------------------------------------------------------------


def _eligible(scored: ScoredUnit, style: str, options: DemosSection) -> str | None:
    """Why a unit of a ``style`` driver cannot be chosen automatically, or None."""
    unit = scored.unit
    if unit.sheet is not None and unit.sheet not in options.sheets:
        return f"sheet {unit.sheet!r} is not in demos.sheets"
    if unit.condition is None:
        return "no driving condition"
    if options.conditions and unit.condition not in options.conditions:
        return "condition not in demos.conditions"
    if (unit.text_en if options.language == "en" else unit.text_zh) is None:
        return f"no {options.language} text"
    if scored.action == UNMAPPED:
        return f"unmapped: {scored.unmapped_reason}"
    if scored.action_confidence < options.min_confidence:
        return f"confidence {scored.action_confidence:.3f} < demos.min_confidence {options.min_confidence}"
    toward = scored.style_score if style == "risky" else -scored.style_score
    if (options.style_cue == "toward" and toward <= 0) or (options.style_cue == "not_against" and toward < 0):
        return f"style-cue score {scored.style_score:+.3f} does not point to {style} (demos.style_cue = {options.style_cue})"
    return None


def _rank_key(scored: ScoredUnit, style: str):
    direction = scored.style_score if style == "risky" else -scored.style_score
    return (-direction, -scored.action_confidence, scored.unit.unit_id)


def selection_summary(options: DemosSection, style: str) -> str:
    parts = [f"k={options.k(style)}", f"per_condition={options.per_condition}",
             f"min_confidence={options.min_confidence}", f"style_cue={options.style_cue}",
             f"language={options.language}", f"sheets={','.join(options.sheets)}"]
    if options.conditions:
        parts.append(f"conditions={','.join(options.conditions)}")
    if options.max_per_condition:
        parts.append(f"max_per_condition={options.max_per_condition}")
    if options.max_per_driver:
        parts.append(f"max_per_driver={options.max_per_driver}")
    if options.curation:
        parts.append(f"curation={options.curation}")
    return "; ".join(parts)


@dataclass
class Selection:
    demonstrations: dict[str, list[Demonstration]]
    scored: list[ScoredUnit]  # every unit, rewrites applied
    notes: dict[str, str]  # unit_id -> why (not) chosen
    warnings: list[str]


def _demonstration(scored: ScoredUnit, style: str, rank: int, chosen_by: str, options: DemosSection,
                   curation: str | None) -> Demonstration:
    unit = scored.unit
    language = options.language if (unit.text_en if options.language == "en" else unit.text_zh) else unit.language
    provenance = DemoProvenance(
        source=unit.source, line=unit.line, offset=unit.span_start, sheet=unit.sheet, cell=unit.cell,
        unit_id=unit.unit_id, span_start=unit.span_start, span_end=unit.span_end, driver_id=unit.driver_id,
        condition=unit.condition, zh_cell=unit.zh_cell, zh_line=unit.zh_line, zh_span_start=unit.zh_span_start,
        zh_span_end=unit.zh_span_end, curation=curation,
    )
    return Demonstration(
        Situation=scored.situation, Reasoning=scored.reasoning, Action=scored.action, style=style, rank=rank,
        driver_id=unit.driver_id, condition=unit.condition, condition_label=condition_label(unit.condition, language),
        action_confidence=scored.action_confidence, style_score=scored.style_score, chosen_by=chosen_by,
        selection=selection_summary(options, style), text=unit.text_en or unit.text, text_zh=unit.text_zh,
        provenance=provenance,
    )


def _choose(style: str, scored: list[ScoredUnit], by_id: dict[str, ScoredUnit], options: DemosSection,
            curation: Curation | None, notes: dict[str, str], warnings: list[str]) -> list[Demonstration]:
    """The demonstrations of one style: the pins first, then the automatic choice."""
    dropped = set(curation.drops) if curation else set()
    k = options.k(style)
    picked: list[Demonstration] = []
    taken: set[str] = set()
    for entry, number in (curation.pins if curation else []):
        target = by_id[entry.unit]
        pin_style = entry.style or (target.driver_label if target.driver_label in STYLES else None)
        if pin_style is None:
            raise InputError(curation.source, f"driver {target.unit.driver_id} has no style label; give \"style\"",
                             line=number, field="style")
        if pin_style != style:
            continue
        if target.action == UNMAPPED:
            raise InputError(curation.source, f"unit is unmapped ({target.unmapped_reason}); rewrite its Action "
                                              "to pin it", line=number)
        note = "; ".join(filter(None, [target.curation, f"pinned ({curation.source}:{number})"]))
        picked.append(_demonstration(target, style, len(picked) + 1, "pinned", options, note))
        taken.add(entry.unit)
        notes[entry.unit] = f"{style}: pinned"
    if len(picked) > k:
        warnings.append(f"demonstrations: {len(picked)} {style} units pinned, more than demos.k_{style} = {k}; "
                        "all pins kept")
    candidates = []
    for s in scored:
        if s.driver_label != style or s.unit.unit_id in taken:
            continue
        if s.unit.unit_id in dropped:
            notes[s.unit.unit_id] = f"dropped ({curation.source}:{curation.drops[s.unit.unit_id][1]})"
            continue
        why = _eligible(s, style, options)
        if why:
            notes.setdefault(s.unit.unit_id, why)
            continue
        candidates.append(s)
    candidates.sort(key=lambda s: _rank_key(s, style))
    per_condition: dict[str, int] = {}
    per_driver: dict[str, int] = {}
    for d in picked:
        per_condition[d.condition] = per_condition.get(d.condition, 0) + 1
        per_driver[d.driver_id] = per_driver.get(d.driver_id, 0) + 1

    def allowed(s: ScoredUnit) -> bool:
        return ((options.max_per_condition is None
                 or per_condition.get(s.unit.condition, 0) < options.max_per_condition)
                and (options.max_per_driver is None or per_driver.get(s.unit.driver_id, 0) < options.max_per_driver))

    def take(s: ScoredUnit) -> None:
        picked.append(_demonstration(s, style, len(picked) + 1, "automatic", options, s.curation))
        taken.add(s.unit.unit_id)
        per_condition[s.unit.condition] = per_condition.get(s.unit.condition, 0) + 1
        per_driver[s.unit.driver_id] = per_driver.get(s.unit.driver_id, 0) + 1
        notes[s.unit.unit_id] = f"{style}: chosen, rank {len(picked)}"

    if options.per_condition == "best":
        for s in candidates:
            if len(picked) >= k:
                break
            if allowed(s):
                take(s)
    else:
        order = [c for c in KEYS if not options.conditions or c in options.conditions]
        queues = {c: [s for s in candidates if s.unit.condition == c] for c in order}
        while len(picked) < k and any(queues.values()):
            for condition in order:
                if len(picked) >= k:
                    break
                queue = queues[condition]
                index = next((i for i, s in enumerate(queue) if allowed(s)), None)
                if index is None:
                    queue.clear()
                else:
                    take(queue.pop(index))
    for s in candidates:
        notes.setdefault(s.unit.unit_id, f"{style}: candidate, not chosen")
    if len(picked) < k:
        warnings.append(f"demonstrations: only {len(picked)} {style} unit(s) qualify, demos.k_{style} = {k}")
    return picked


def select_demonstrations(units: list[InterviewUnit], labels: dict[str, str], options: DemosSection | None = None,
                          curation: Curation | None = None) -> Selection:
    """Structure and score every unit, then choose k demonstrations per style.

    ``labels`` maps driver id → ``risky`` / ``cautious`` / ``unlabelled``. Deterministic: the
    ranking is by style-cue score (towards the style), then confidence, then unit id."""
    options = options or DemosSection()
    warnings: list[str] = []
    unknown = [c for c in options.conditions if c not in KEYS]
    if unknown:
        raise InputError(None, f"unknown condition(s) {unknown}; expected some of {list(KEYS)}", field="demos.conditions")
    scored = [apply_rewrites(structure(u, options, labels.get(u.driver_id, "unlabelled")), curation) for u in units]
    by_id = {s.unit.unit_id: s for s in scored}
    if len(by_id) != len(scored):
        raise InputError(None, "two interview units share an id; are two files named alike?")
    notes: dict[str, str] = {}
    chosen = {style: _choose(style, scored, by_id, options, curation, notes, warnings) for style in STYLES}
    return Selection(chosen, scored, notes, warnings)


UNIT_COLUMNS = (
    "unit_id", "driver_id", "group", "driver_label", "condition", "source", "sheet", "cell", "line", "span_start",
    "span_end", "zh_cell", "zh_line", "zh_span_start", "zh_span_end", "language", "alignment", "index", "marker",
    "heading", "speaker", "question", "text", "text_en", "text_zh", "situation", "reasoning", "action",
    "action_confidence", "unmapped_reason", "action_cues", "style_score", "risky_cues", "cautious_cues", "style_cues",
    "curation", "selection",
)


def units_rows(selection: Selection) -> list[dict]:
    """The rows of units.parquet, in unit order (source, then sheet/cell or line order as read)."""
    rows = []
    for s in selection.scored:
        u = s.unit
        rows.append({
            "unit_id": u.unit_id, "driver_id": u.driver_id, "group": u.group, "driver_label": s.driver_label,
            "condition": u.condition, "source": u.source, "sheet": u.sheet, "cell": u.cell, "line": u.line,
            "span_start": u.span_start, "span_end": u.span_end, "zh_cell": u.zh_cell, "zh_line": u.zh_line,
            "zh_span_start": u.zh_span_start, "zh_span_end": u.zh_span_end, "language": u.language,
            "alignment": u.alignment, "index": u.index, "marker": u.marker, "heading": u.heading, "speaker": u.speaker,
            "question": u.question, "text": u.text, "text_en": u.text_en, "text_zh": u.text_zh,
            "situation": s.situation, "reasoning": s.reasoning, "action": s.action,
            "action_confidence": s.action_confidence, "unmapped_reason": s.unmapped_reason,
            "action_cues": " | ".join(s.action_cues), "style_score": s.style_score, "risky_cues": s.risky_cues,
            "cautious_cues": s.cautious_cues, "style_cues": " | ".join(s.style_cues), "curation": s.curation,
            "selection": selection.notes.get(u.unit_id, ""),
        })
    return rows
