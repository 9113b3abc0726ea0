"""Prolific: participants sent to the study server (`gesture-study serve`), one place per slot.

Prolific shows no page itself: its study's URL is the server's `/start` with Prolific's
placeholders (`?PROLIFIC_PID={{%PROLIFIC_PID%}}&STUDY_ID={{%STUDY_ID%}}&SESSION_ID={{%SESSION_ID%}}`),
which Prolific fills in for each participant. The server gives them the next open slot under a
lease and, once their answers are recorded, redirects them to Prolific's completion URL with the
study's completion code, or with the failed-check code when the study file names one and they
failed an attention check (`Design.failed_checks`), so the experimenter reviews them on Prolific;
one who declines consent or fails the sound check (`study.briefing`) goes to Prolific with the
no-consent or screened-out code (the study file's, else made from the batch's id).

The answers stay in the server's database; `responses ingest --db` reads them, or the results
file the admin page exports (`study.platforms.export`, which simulated participants write too).

Publishing (`batch publish`) creates a draft study through Prolific's REST API with the token in
`PROLIFIC_TOKEN` (never written anywhere); only `--live` publishes it. The created study's id is
recorded in `published.json`; a rerun finds it there, or, if the run died before recording it,
among the account's studies by its internal name, so a study is never made twice. Past
participants of a top-up are kept out by Prolific's custom block list of participant ids. Every
request is checked against the fields Prolific documents by the fake API in the tests
(`tests/fake_prolific.py`; docs/hosting.md says which fields and where they come from).
"""

from __future__ import annotations

import hashlib
import json
import os
import re
from pathlib import Path
from urllib.parse import urlsplit

from core.errors import UserError
from study.batch_folder import PUBLISHED, batch_key, read_published, save_published
from study.platforms.base import Arrival, Platform, check_devices, plain_id
from study.platforms.export import read_export, write_export

API = "https://api.prolific.com/api/v1/"
TOKEN_VARIABLE = "PROLIFIC_TOKEN"
COMPLETE_URL = "https://app.prolific.com/submissions/complete?cc={code}"
PLACEHOLDERS = "PROLIFIC_PID={{%PROLIFIC_PID%}}&STUDY_ID={{%STUDY_ID%}}&SESSION_ID={{%SESSION_ID%}}"
BLOCKLIST_FILTER = "custom_blocklist"  # the custom block list's filter id, as the account's filter list names it
NO_TOKEN = (f"no Prolific API token: set {TOKEN_VARIABLE} (made on Prolific under API tokens); it is read from the "
            "environment only, never written")


class Prolific(Platform):
    name = "prolific"
    description = "Prolific: participants sent to the study server, one place per slot (gesture-study serve)"
    settings = {"title": (str, "Rate the gestures of an animated speaker"),
                "description": (str, "Watch short videos with sound and answer questions about each."),
                "reward": (str, "2.00"), "estimated_minutes": (int, 15), "maximum_minutes": (int, 0),
                "server_url": (str, ""), "completion_code": (str, ""), "failed_check_code": (str, ""),
                "no_consent_code": (str, ""), "screened_out_code": (str, ""), "devices": (str, "desktop")}
    submit = {"action": "/submit", "fields": {}}  # the study server's own form (it adds the lease's token)
    end_origins = ("https://app.prolific.com",)

    def check_settings(self, settings, where):
        if not re.fullmatch(r"\d+(\.\d\d)?", settings["reward"]) or float(settings["reward"]) <= 0:
            raise UserError(f"{where('platform', 'reward')}: reward = {settings['reward']!r}; the reward in the "
                            'account\'s currency as text, e.g. "2.50"')
        codes = ("completion_code", "failed_check_code", "no_consent_code", "screened_out_code")
        for k, key in enumerate(codes):
            if settings[key] and not re.fullmatch(r"[A-Za-z0-9]{4,40}", settings[key]):
                raise UserError(f"{where('platform', key)}: {key} = {settings[key]!r}; 4 to 40 letters and digits")
            same = next((other for other in codes[:k] if settings[key] and settings[other] == settings[key]), None)
            if same:
                raise UserError(f"{where('platform', key)}: the same as {same}; give it its own")
        url = settings["server_url"]
        parts = urlsplit(url)
        local = parts.hostname in ("127.0.0.1", "localhost", "::1")
        if url and (parts.scheme not in ("https", "http") or (parts.scheme == "http" and not local) or
                    not parts.hostname or parts.query or parts.fragment):
            raise UserError(f"{where('platform', 'server_url')}: server_url = {url!r}; the study server's public "
                            "address, https://HOST[/PATH] (its TLS proxy, docs/hosting.md)")
        check_devices(settings, where)
        for key in ("estimated_minutes", "maximum_minutes"):
            if not 0 <= settings[key] <= 24 * 60 or (key == "estimated_minutes" and settings[key] < 1):
                raise UserError(f"{where('platform', key)}: {key} = {settings[key]}; minutes, "
                                f"{1 if key == 'estimated_minutes' else 0} to 1440")

    # the batch's files ------------------------------------------------------------------------------
    def batch_files(self, plan, pages):
        return {"prolific_study.json": json.dumps(study_request(plan), indent=1, ensure_ascii=False) + "\n"}

    # the study server -------------------------------------------------------------------------------
    def arrival(self, plan, query):
        ids = {key: query.get(key, "") for key in ("PROLIFIC_PID", "STUDY_ID", "SESSION_ID")}
        if not all(plain_id(v) for v in ids.values()):
            raise ValueError("This page opens through the study's link on Prolific: please start the study there.")
        published = published_study(plan)
        if published and ids["STUDY_ID"] != published:  # a link made up, or another study's
            raise ValueError("This link is not this study's link on Prolific: please start the study there.")
        return Arrival(participant=ids["PROLIFIC_PID"], assignment=ids["SESSION_ID"], details={"task": ids["STUDY_ID"]})

    def serving_notes(self, plan):
        if not published_study(plan):
            return ["the batch is not published on Prolific yet (batch publish): until it is, arrivals' STUDY_ID "
                    "is not compared with the study's"]
        return []

    def lease_seconds(self, plan):
        minutes = plan.platform_settings["maximum_minutes"]  # Prolific times a participant out after it
        return 60.0 * minutes if minutes else None

    def finish(self, plan, lease, failed_check):
        failed = plan.platform_settings["failed_check_code"]
        code = failed if failed and failed_check else completion_code(plan)
        return {"redirect": COMPLETE_URL.format(code=code)}

    def leave(self, plan, lease, reason):
        return {"redirect": COMPLETE_URL.format(code=leaving_code(plan, reason))}

    # results ----------------------------------------------------------------------------------------
    def read_results(self, paths):
        return read_export(paths, self.name)

    def write_results(self, plan, submissions, path, fields, append=False):
        key = batch_key(Path(plan.folder)) if plan.folder else None  # signs each row, as the server's export
        return write_export(submissions, path, fields, append, key=key)

    # publishing -------------------------------------------------------------------------------------
    def confirm(self, plan, count):
        reward = plan.platform_settings["reward"]
        return (f"Publish the Prolific study live: {count} places at {reward} each ({count * float(reward):.2f} before "
                "Prolific's fees)? Type yes: ")

    def publish(self, batch, plan, live, client, log, keep_out):
        if not plan.platform_settings["server_url"]:
            raise UserError("[platform] server_url is empty: Prolific sends participants to the study server's public "
                            "address; give it in the study file and build the batch again")
        record = read_published(batch)
        owned = client is None
        client = prolific_client() if owned else client
        try:
            if not record.get("study"):
                body = study_request(plan, keep_out, _blocklist_filter(client) if keep_out else BLOCKLIST_FILTER)
                found = _existing(client, body["internal_name"])
                study = found or _call(client, "POST", "studies/", json=body)
                record = {"where": "draft", "study": study["id"], "keep_out": len(keep_out)}
                save_published(batch, record)
                log(f"{'found' if found else 'created'} the draft study {study['id']} on Prolific "
                    f"({body['total_available_places']} places)")
            if live and record["where"] != "live":
                _call(client, "POST", f"studies/{record['study']}/transition/", json={"action": "PUBLISH"})
                record["where"] = "live"
                save_published(batch, record)
                log(f"published study {record['study']} on Prolific: participants can start it now")
        finally:
            if owned:
                client.close()
        if record["where"] == "draft":
            log(f"the study is a draft: check it on Prolific, then publish there or with --live; its id is in "
                f"{batch / PUBLISHED}")
        return record


def published_study(plan) -> str:
    """The id of the batch's study on Prolific, as `batch publish` recorded it ("" before), read at
    each arrival, so a study published while the server runs is checked from then on."""
    try:
        return str(read_published(plan.folder).get("study") or "")
    except UserError:  # a record that cannot be read: `batch publish` says so; arrivals are not checked
        return ""


def completion_code(plan) -> str:
    """The study's completion code: the study file's, else one made from the batch's id (the same
    on every build of the batch)."""
    given = plan.platform_settings["completion_code"]
    return given or "GS" + hashlib.sha256(f"completed {plan.batch_id}".encode()).hexdigest()[:10].upper()


def leaving_code(plan, reason: str) -> str:
    """The code of a participant who left without answers ("no_consent", "screened_out"): the
    study file's, else one made from the batch's id."""
    given = plan.platform_settings.get(f"{reason}_code", "")
    return given or "GS" + hashlib.sha256(f"{reason} {plan.batch_id}".encode()).hexdigest()[:10].upper()


def study_url(plan) -> str:
    """The study's URL on Prolific: the server's `/start` with Prolific's placeholders."""
    base = plan.platform_settings["server_url"].rstrip("/") or "https://SERVER_URL"
    return f"{base}/start?{PLACEHOLDERS}"


def study_request(plan, keep_out: list[str] = (), blocklist: str = BLOCKLIST_FILTER) -> dict:
    """The body of Prolific's "create a draft study" request for the batch; `keep_out`: participant
    ids kept out by the filter `blocklist` (the account's custom block list)."""
    settings = plan.platform_settings
    codes = [{"code": completion_code(plan), "code_type": "COMPLETED",
              "actions": [{"action": "AUTOMATICALLY_APPROVE"}]}]
    if settings["failed_check_code"]:
        codes.append({"code": settings["failed_check_code"], "code_type": "FAILED_ATTENTION_CHECK",
                      "actions": [{"action": "MANUALLY_REVIEW"}]})
    # who leaves without answers (the briefing, `study.briefing`) is asked to return the study;
    # failing the sound check is an audio setup the study cannot use, Prolific's incompatible device
    brief = plan.briefing
    if brief.get("consent"):
        codes.append({"code": leaving_code(plan, "no_consent"), "code_type": "NO_CONSENT",
                      "actions": [{"action": "REQUEST_RETURN"}]})
    if brief.get("clips"):
        codes.append({"code": leaving_code(plan, "screened_out"), "code_type": "INCOMPATIBLE_DEVICE",
                      "actions": [{"action": "REQUEST_RETURN"}]})
    body = {"name": settings["title"], "internal_name": f"gesture-study {plan.study} {plan.batch_id}"[:255],
            "description": settings["description"], "external_study_url": study_url(plan),
            "prolific_id_option": "url_parameters", "completion_codes": codes,
            "total_available_places": len(plan.published_slots()),
            "estimated_completion_time": settings["estimated_minutes"],
            "reward": round(float(settings["reward"]) * 100),
            "device_compatibility": [d.strip() for d in settings["devices"].split(",")],
            "peripheral_requirements": ["audio"]}
    if settings["maximum_minutes"]:
        body["maximum_allowed_time"] = settings["maximum_minutes"]
    if keep_out:
        body["filters"] = [{"filter_id": blocklist, "selected_values": sorted(set(keep_out))}]
    return body


def prolific_client(token: str | None = None):
    """An HTTP client for Prolific's API with the token (`PROLIFIC_TOKEN` unless given)."""
    import httpx

    token = token or os.environ.get(TOKEN_VARIABLE, "")
    if not token.strip():
        raise UserError(NO_TOKEN)
    return httpx.Client(base_url=API, headers={"Authorization": f"Token {token.strip()}"}, timeout=60)


def _call(client, method: str, path: str, **kwargs) -> dict:
    import httpx

    try:
        response = client.request(method, path, **kwargs)
    except httpx.HTTPError as err:
        raise UserError(f"cannot reach Prolific's API ({err}); check the network and run publish again") from None
    if response.status_code in (401, 403):
        raise UserError(f"Prolific refused the token ({response.status_code}); make a new one and set "
                        f"{TOKEN_VARIABLE}") from None
    if response.status_code >= 400:
        raise UserError(f"Prolific refused {method} {path} ({response.status_code}): {response.text[:300]}") from None
    return response.json()


def _existing(client, internal_name: str) -> dict | None:
    """The account's study with this internal name (made by a run that died before recording it)."""
    found = _call(client, "GET", "studies/")
    return next((s for s in found.get("results", []) if s.get("internal_name") == internal_name), None)


def _blocklist_filter(client) -> str:
    """The id of the account's filter that keeps listed participant ids out (Prolific's "Custom
    Blocklist" screener), read from its list of filters rather than assumed."""
    found = _call(client, "GET", "filters/")
    for item in found.get("results", []):
        if item.get("data_type") == "ParticipantID" and "block" in f"{item.get('filter_id')} {item.get('title')}".lower():
            return item["filter_id"]
    raise UserError("Prolific lists no participant block list among this account's filters, so past participants "
                    "cannot be kept out from here: create the study on Prolific's own page with the ids of the "
                    "top-up's .keep_out file under Custom Blocklist")


PROLIFIC = Prolific()
