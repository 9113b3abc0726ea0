"""Who is excluded from the analysis, and why: the paper's rules, defined precisely, with their
thresholds in the study file's [exclusions] table (copied into batch.json).

Per participant (all their assignments together), each rule that applies adds its reason:

- instructed response: the answer to "choose the second circle" was not 2;
- word question: a wrong answer to "which of these words did the videos say";
- inconsistent: a rating (one video) is inconsistent when two items of one index are
  `opposed_spread` or more apart after unflipping (1 and 5 by default: opposed answers to
  similar items, the paper's rule); a participant is excluded when more than `opposed_share` of
  their ratings are;
- vague: an impression of fewer than `min_impression_words` words, one that repeats an anchor of
  the questionnaire, or the same impression for more than `repeated_impressions` of the videos;
- more than one HIT: a worker seen in several assignments (`one_hit_per_worker`);
- too fast: time on some video below `min_watch_share` of its length.
"""

from __future__ import annotations

import json
import re
from collections import Counter

from study.questionnaire import table_ii

DEFAULTS = {"instructed_response": True, "word_questions": True, "opposed_spread": 4, "opposed_share": 0.2,
            "min_impression_words": 3, "repeated_impressions": 0.5, "one_hit_per_worker": True, "min_watch_share": 0.9}


def exclusion_reasons(plan: dict, assignments: list[dict], responses) -> dict[str, list[str]]:
    """participant -> the reasons they are excluded (empty: kept). `assignments`: rows of
    assignments.csv; `responses`: the tidy responses table (a DataFrame)."""
    rules = {**DEFAULTS, **plan.get("exclusions", {})}
    anchors = {phrase.lower() for item in table_ii() for phrase in (item.low, item.high)}
    reasons: dict[str, list[str]] = {}
    by_participant: dict[str, list[dict]] = {}
    for record in assignments:
        by_participant.setdefault(record["participant"], []).append(record)
    for participant, records in by_participant.items():
        found = []
        if rules["one_hit_per_worker"] and len(records) > 1:
            found.append(f"did {len(records)} HITs")
        impressions, fast = [], []
        for record in records:
            slot = plan["slots"][int(record["slot"])]
            answers = json.loads(record["answers"])
            if rules["instructed_response"] and answers.get("check_instructed") != str(slot["checks"]["instructed"]["answer"]):
                found.append("failed the instructed-response item")
            for k, question in enumerate(slot["checks"].get("words", [])):
                if rules["word_questions"] and answers.get(f"check_word_{k}") != str(question["answer"]):
                    found.append("wrong answer about what a video said")
            for trial in slot["trials"]:
                text = answers.get(f"v{trial['position']}_impression")
                if text is not None:
                    impressions.append(" ".join(text.lower().split()))
                seconds = answers.get(f"v{trial['position']}_seconds")
                if rules["min_watch_share"] and seconds not in (None, "") and \
                        float(seconds) < rules["min_watch_share"] * float(trial["duration"]):
                    fast.append(trial["position"])
        if fast:
            found.append(f"too fast on {len(fast)} video(s)")
        vague = [t for t in impressions if len(re.findall(r"\w+", t)) < rules["min_impression_words"] or t in anchors]
        repeated = max(Counter(impressions).values(), default=0)
        if vague:
            found.append(f"vague impressions ({len(vague)} of {len(impressions)})")
        elif impressions and len(impressions) > 1 and repeated / len(impressions) > rules["repeated_impressions"]:
            found.append(f"the same impression for {repeated} of {len(impressions)} videos")
        reasons[participant] = sorted(set(found), key=found.index)
    for participant, share in _inconsistent_shares(responses, rules["opposed_spread"]).items():
        if share > rules["opposed_share"]:
            reasons.setdefault(participant, []).append(f"inconsistent answers in {share:.0%} of ratings")
    return reasons


def _inconsistent_shares(responses, spread: int) -> dict[str, float]:
    """participant -> the share of their ratings (one video each) with two items of one index
    `spread` or more apart. `responses`: the tidy table (a DataFrame)."""
    scores = responses.groupby(["participant", "assignment", "position", "index"], sort=False)["score"]
    opposed = (scores.max() - scores.min()) >= spread
    per_rating = opposed.groupby(level=[0, 1, 2], sort=False).any()
    return per_rating.groupby(level=0, sort=False).mean().to_dict()
