"""A batch's pages as platforms and the study server ask for them: a slot's page data (the
design's, the platform's submit target, the briefing), encoded, as a whole page, or the layout a
platform's template fills in; and a page's video addresses pointed at a serving server."""

from __future__ import annotations

from study.briefing import page_data as briefing
from study.designs.base import encode_page_data, page_html
from study.submissions import BATCH_FIELD


class Pages:
    """A batch's pages as a platform asks for them: a slot's page, its data alone (base64), or the
    page with a placeholder where the data goes (a platform's layout template)."""

    def __init__(self, plan, design, platform):
        self.plan, self.design, self.submit = plan, design, platform.submit

    def data(self, slot) -> dict:
        # the form's fixed fields: the batch's id, so results reaching another batch are refused
        submit = {**self.submit, "values": {BATCH_FIELD: self.plan.batch_id}}
        data = {**self.design.page_data(self.plan, slot), "submit": submit}
        if self.plan.briefing:  # a plan made before the briefing has none
            data["briefing"] = briefing(self.plan, self.design, slot)
        return data

    def encoded(self, slot) -> str:
        return encode_page_data(self.data(slot))

    def html(self, slot) -> str:
        return page_html(self.design, self.encoded(slot))

    def layout(self, placeholder: str) -> str:
        return page_html(self.design, placeholder)


def local_videos(data, base: str):
    """Page data with every video address under the batch's base URL pointed at the serving
    server's own `/videos/` (a pilot, the study server)."""
    if isinstance(data, dict):
        return {k: local_videos(v, base) for k, v in data.items()}
    if isinstance(data, list):
        return [local_videos(v, base) for v in data]
    if isinstance(data, str) and data.startswith(base):
        return "/videos/" + data[len(base):]
    return data
