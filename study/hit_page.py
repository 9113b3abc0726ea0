"""The HIT page and the crowd batch's files.

The page (`likert_page.html`, the paper's design: a sentence's transcript, then one video per
page rated on Table II) is self-contained: its styles and script are inline, and it fetches
nothing but its videos. A video's questions open only after it has played to its end; every
question is answered before the next page; the time on each video and its plays are recorded; the
form posts to MTurk's externalSubmit at the host MTurk names (`turkSubmitTo`), or to the pilot
server. Texts from the study or the corpus reach the page only as base64 JSON and are set as text,
never parsed as HTML, so a sentence with `<`, `"` or `&` shows as written.

    batch/
      batch.json        the plan: for each slot its trials (with methods), orders, flips, answers
      input.csv         one row per HIT: slot, page (the layout's ${slot} and ${page})
      layout.html       the page for the requester site, with ${page} where the data goes
      questions/        one HTMLQuestion XML per slot, for the API (under MTurk's 64 KB)
      videos/           the stimuli under their opaque names, to upload to --base-url
"""

from __future__ import annotations

import html
import json
import shutil
import uuid
from importlib import resources
from pathlib import Path

from core.errors import UserError
from core.paths import atomic_folder, write_text_atomically
from study.batch_plan import encode_page_data, input_csv, page_data, plan_batch, published_slots
from study.questionnaire import table_ii

HTML_QUESTION_LIMIT = 65535  # bytes of an HTMLQuestion, MTurk's limit
SCHEMA = "http://mechanicalturk.amazonaws.com/AWSMechanicalTurkDataSchemas/2011-11-11/HTMLQuestion.xsd"


def page_html(encoded: str) -> str:
    """The page with its data: a slot's base64 JSON, or the layout's `${page}`."""
    template = resources.files("study").joinpath("likert_page.html").read_text()
    anchors = json.dumps({item.field: [item.low, item.high] for item in table_ii()}).replace("</", "<\\/")
    return template.replace("{{ANCHORS}}", anchors).replace("{{PAGE_DATA}}", html.escape(encoded))


def html_question(page: str) -> str:
    """The page as an HTMLQuestion for `create_hit`; refused when over MTurk's limit."""
    if "]]>" in page:
        raise UserError("the page holds ']]>', which cannot go inside the question's CDATA section")
    xml = (f'<HTMLQuestion xmlns="{SCHEMA}"><HTMLContent><![CDATA[{page}]]></HTMLContent>'
           "<FrameHeight>0</FrameHeight></HTMLQuestion>")
    size = len(xml.encode("utf-8"))
    if size > HTML_QUESTION_LIMIT:
        raise UserError(f"a HIT's question is {size:,} bytes, over MTurk's {HTML_QUESTION_LIMIT:,}: "
                        "fewer sentences per participant make it smaller")
    return xml


def build_batch(study, stimuli: str | Path, participants: int, base_url: str, out: str | Path) -> dict:
    """Write the batch's files into `out` (made; must be empty or new); returns the plan."""
    from study.stimulus_set import read_manifest

    stimuli = Path(stimuli)
    manifest = read_manifest(stimuli)
    if not manifest.get("stimuli"):
        raise UserError(f"{stimuli}: no stimulus set here; build one with `gesture-study stimuli build`")
    plan = plan_batch(study, manifest, participants, base_url)
    plan["batch_id"] = new_batch_id()
    write_batch(plan, {opaque: stimuli / name for opaque, name in plan["videos"].items()}, out)
    return plan


def new_batch_id() -> str:
    """A batch's own id: its HITs' request tokens carry it."""
    return uuid.uuid4().hex[:20]


def write_batch(plan: dict, videos: dict[str, Path], out: str | Path, private: dict[str, str] | None = None) -> None:
    """The batch folder of `plan`: its published slots' questions, the input CSV, the layout, the
    videos (opaque name -> source file) and `private` files (mode 0600: the pseudonym key, past
    workers), built in a hidden sibling and renamed into place (`out` must be empty or new)."""
    with atomic_folder(out, record="batch.json") as tmp:
        (tmp / "questions").mkdir()
        (tmp / "videos").mkdir()
        for opaque, source in videos.items():
            shutil.copyfile(source, tmp / "videos" / opaque)
        for slot in published_slots(plan):
            page = page_html(encode_page_data(page_data(slot, plan)))
            (tmp / "questions" / f"slot{slot['slot']:04d}.xml").write_text(html_question(page))
        for name, text in (private or {}).items():
            write_text_atomically(tmp / name, text, private=True)
        (tmp / "layout.html").write_text(page_html("${page}"))
        (tmp / "input.csv").write_text(input_csv(plan))
        (tmp / "batch.json").write_text(json.dumps(plan, indent=1, ensure_ascii=False))  # the record, last
