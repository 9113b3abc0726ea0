"""A batch folder's layout, in one place: what each file is called, what it holds and who may read
it. The modules that write or read a batch ask here for the names; the platforms keep their
publishing record through `read_published` and `save_published`.

    BATCH/
      batch.json        the plan (`study.plan`): every slot, video and setting; written last, so a
                        folder holding it is a whole batch
      videos/           the stimuli under opaque names, and the sound check's clips
      <platform files>  `Platform.batch_files`: MTurk's input.csv, layout.html and questions/,
                        Prolific's prolific_study.json
      published.json    where the batch went on its platform (`Platform.publish`), rewritten
                        whole after each step, so a rerun goes on from it
      study.sqlite      the study server's database: leases, submissions, refusals, the tokens'
                        secret (owner only, 0600)
      .pseudonym_key    the secret keying the pseudonyms and the export's row checks (0600; a
                        top-up carries its parent's)
      .past_workers     the platform ids that took part, in this batch and before it (0600)
      .keep_out         a top-up's: the ids it keeps out, fixed when it was made (0600)
"""

from __future__ import annotations

import json
import secrets
from pathlib import Path

from core.errors import UserError
from core.paths import write_text_atomically

PLAN_FILE = "batch.json"
VIDEOS = "videos"
PUBLISHED = "published.json"
DATABASE_FILE = "study.sqlite"
KEY_FILE = ".pseudonym_key"
PARTICIPANTS_FILE = ".past_workers"
KEEP_OUT_FILE = ".keep_out"
PRIVATE = (DATABASE_FILE, KEY_FILE, PARTICIPANTS_FILE, KEEP_OUT_FILE)  # made readable by their owner only


def batch_key(batch: str | Path) -> bytes:
    """The batch folder's secret (`KEY_FILE`, made on first use, mode 0600; a top-up carries its
    parent's): it keys the pseudonyms and the study server's export's row checks."""
    path = Path(batch) / KEY_FILE
    if not path.exists():
        write_text_atomically(path, secrets.token_hex(32), private=True)
    return bytes.fromhex(path.read_text().strip())


def video_path(batch: str | Path, name: str) -> Path:
    """Where a batch keeps the video (or sound check clip) `name`."""
    return Path(batch) / VIDEOS / name


def read_published(batch: str | Path) -> dict:
    """The batch's publishing record (empty before it was published); a UserError when the file is
    there but cannot be read, since taking it for "not published" would publish the batch twice."""
    path = Path(batch) / PUBLISHED
    if not path.exists():
        return {}
    try:
        record = json.loads(path.read_text(encoding="utf-8"))
        if not isinstance(record, dict):
            raise ValueError("not a JSON object")
    except (OSError, ValueError) as err:
        raise UserError(f"{path}: cannot read the batch's publishing record ({err}); restore it from a backup, or "
                        "look up on the platform what was published before publishing again") from None
    return record


def save_published(batch: str | Path, record: dict) -> Path:
    """The publishing record written whole, under a temporary name first (an interrupted publish
    leaves the last whole record)."""
    return write_text_atomically(Path(batch) / PUBLISHED, json.dumps(record, indent=1))
