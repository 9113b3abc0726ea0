"""Publishing a batch on its platform (`Platform.publish`): the sandbox or draft unless live, only
the tasks its record (`published.json`) does not hold yet, and a top-up's past participants
(`.keep_out`) kept out."""

from __future__ import annotations

from pathlib import Path

from study.batch_folder import KEEP_OUT_FILE
from study.ingest import read_people
from study.plan import load_plan
from study.platforms import get_platform


def publish(batch: str | Path, live: bool = False, client=None, log=print) -> dict:
    """Publish the batch's tasks not yet published; returns the platform's record of them."""
    batch = Path(batch)
    plan = load_plan(batch)
    people = read_people(batch / KEEP_OUT_FILE)  # fixed when the top-up was made
    return get_platform(plan.platform).publish(batch, plan, live, client, log, people)
