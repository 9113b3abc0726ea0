"""What a participant sent back, in the toolkit's own terms: the `Submission` every platform's
results reader produces and ingestion reads, the `Field` a design's page submits, and the checks
of a submitted form.

A platform reads its own results format (MTurk's batch-results CSV, ...) into Submissions; the
platform's names for things (WorkerId, PROLIFIC_PID, HITId) stop at its reader. A design says which
fields its page submits (`Design.fields`); `check_answers` holds a form to them (the pilot and the
study server refuse a form that does not fit, ingestion scores what fits).
"""

from __future__ import annotations

import functools
import hashlib
import re
from dataclasses import dataclass, field


BATCH_FIELD = "batch"  # every page submits the id of its batch (`submit.js`): results of another batch are refused


@dataclass
class Submission:
    """One participant's submitted page, as every platform's reader gives it."""

    participant: str  # the platform's id of the person (WorkerId, ...); only pseudonyms leave ingestion
    assignment: str  # the platform's id of this submission
    answers: dict[str, str] = field(default_factory=dict)  # the form's fields as sent, `slot` among them
    seconds: float | None = None  # from accepting the task to submitting it
    task: str = ""  # the platform's id of the task answered (an MTurk HIT)
    started: str = ""  # when it was accepted and submitted: ISO 8601 when the toolkit made the record
    submitted: str = ""  # (the pilot), the platform's own text when read from its file
    source: tuple[str, int] = ("", 0)  # the file and row it was read from
    problem: tuple[str, str] | None = None  # (column, reason) when the reader could not use the record

    @property
    def slot(self) -> str:
        """The plan's slot the page says it was (the form's `slot` field), as sent."""
        return self.answers.get("slot", "")


@dataclass(frozen=True)
class Field:
    """A form field a page submits: "choice" (a whole number in `allowed`), "int" (a whole number),
    "number" (seconds, e.g. 12.5) or "text" (not empty, at most `max_length` characters: what the
    page's box takes); `required`: every page sends it."""

    kind: str
    allowed: range | None = None
    required: bool = True  # False: a field pages made before it was added do not send
    max_length: int = 2000


def whole_number(text: str) -> bool:
    """A whole number written as a page writes it: digits only, no sign, space, leading zero or
    exponent, not huge. The pilot and ingestion hold answers to this alike: "3" is 3, and "03" or
    " 3", which no page sends, are refused by both."""
    return text.isascii() and text.isdigit() and len(text) < 10 and (text == "0" or not text.startswith("0"))


@functools.lru_cache(maxsize=64)
def _choices(allowed: range) -> frozenset[str]:
    """The answers of a choice as a page writes them ("1", "2", ...)."""
    return frozenset(str(value) for value in allowed)


def check_answers(fields: dict[str, Field], form: dict[str, str], also: tuple[str, ...] | None = ()) -> None:
    """Every field present and of its kind, no field unknown (but those in `also`, the platform's
    own; `also=None`: any other field is let be, as a results file holds more columns); a
    ValueError names the field at fault.

    >>> check_answers({"q1": Field("choice", range(1, 6))}, {"q1": "7"})
    Traceback (most recent call last):
    ...
    ValueError: q1: '7' is not one of the choices
    """
    missing = [name for name, spec in fields.items() if name not in form and spec.required]
    if missing:
        raise ValueError(f"{', '.join(missing[:5])}{' ...' if len(missing) > 5 else ''}: missing (no answer sent, "
                         "or no such column)")
    for name, spec in fields.items():
        value = form.get(name)
        if value is None or (value == "" and not spec.required):  # an optional field not sent
            continue
        if spec.kind == "choice":
            if value not in _choices(spec.allowed):
                raise ValueError(f"{name}: {value!r} is not one of the choices")
            continue
        if spec.kind == "int" and not whole_number(value):
            raise ValueError(f"{name}: {value!r} is not a whole number")
        if spec.kind == "number" and not re.fullmatch(r"(0|[1-9]\d{0,6})(\.\d{1,3})?", value):  # seconds, e.g. 12.5
            raise ValueError(f"{name}: {value!r} is not a number of seconds")
        if spec.kind == "text" and not value.strip():
            raise ValueError(f"{name}: empty")
        if spec.kind == "text" and len(value) > spec.max_length:
            raise ValueError(f"{name}: {len(value)} characters, more than the page's {spec.max_length}")
    unknown = [] if also is None else [name for name in form if name not in fields and name not in also]
    if unknown:
        raise ValueError(f"unknown fields: {', '.join(unknown[:5])}")


def check_submission(plan, design, slot, answers: dict[str, str], also: tuple[str, ...] | None = ()) -> None:
    """A submission held to its page: the design's fields (`check_answers`: a column missing from a
    results file is every row's problem, a value no page sends is refused) and, when the page said
    which batch it belongs to, this batch. `also`: other fields allowed (the platform's own; None:
    any, as `check_answers`)."""
    check_answers(design.fields(plan, slot), answers, also=None if also is None else also + (BATCH_FIELD,))
    batch = answers.get(BATCH_FIELD, "")  # empty: a page made before pages said it
    if batch and batch != plan.batch_id:
        raise ValueError(f"{BATCH_FIELD}: the page of batch {batch!r}, not of this batch ({plan.batch_id}); "
                         "ingest it with its own batch folder")


def page_fields(plan, design, slot) -> list[str]:
    """The fields a slot's page submits, in order: the design's and the batch's id (the columns of
    a results file)."""
    return [*design.fields(plan, slot), BATCH_FIELD]


def answers_digest(answers: dict[str, str], legacy: bool = False) -> str:
    """A hash of a submission's answers, whatever the order of the file's columns; an empty
    answer counts as none (an optional field a page did not send: the server's export writes it
    empty, its database leaves it out). `legacy`: as ingests before that counted empty answers."""
    kept = answers.items() if legacy else ((k, v) for k, v in answers.items() if v != "")
    return hashlib.sha256("\x1e".join(sorted(f"{k}\x1f{v}" for k, v in kept)).encode()).hexdigest()


def seconds_of(text: str) -> float | None:
    """A results file's work time: None when empty; a ValueError when not a non-negative, finite
    number of seconds."""
    text = (text or "").strip()
    if not text:
        return None
    try:
        value = float(text)
    except ValueError:
        value = -1.0
    if not 0 <= value < float("inf"):
        raise ValueError(f"{text!r} is not a number of seconds")
    return value
