"""The study server's web application (Starlette, an ASGI app; `study.server.run` serves it with
uvicorn): a participant arrives (`/start`), is given a slot under a lease (`Store.arrive`) and its
page, watches the batch's videos (`/videos/NAME`, with byte ranges and caching), and submits
(`/submit`), or leaves without answers when they decline consent or fail the sound check
(`/leave`: the slot goes back at once, the platform's "no consent" or screened-out end, and
they are not given a slot again); each page finished is saved with the lease (`/progress`), so a reload, Back and
Forward or a return continues at the first page not finished with the answers so far (a pilot's
participant without an id is remembered by a cookie, so a reload does not take a new slot); the admin routes show whoever has the admin token the progress and each slot's
state (`/admin`), who the exclusion rules would exclude so far (`/admin/exclusions`) and every
submission as a results file (`/admin/export.csv`), and `/admin/page` shows them in a browser
once given the token; none of them shares a route with participants.

Hardened as a public service, each rule tested (`tests/test_server_app.py`):
- a submission counts only with the token its page was served with (`Store.token`: signed, for
  one lease, used once), for the slot that lease holds, checked against the plan (every answer
  present and of its kind); anything else is refused with a plain-text reason and logged in the
  database (`refusals`), never half recorded;
- a form posted from anywhere but this server's own pages is refused: the browser's `Origin` must
  name this server (no Origin, or "null", as a sandboxed frame of another site sends, is refused);
- every response's text is escaped or plain text; a Content-Security-Policy allows only this
  server's own scripts (the page's one inline script carries a fresh nonce), media and forms, and
  no framing; no referrer leaves for another site (the page's address holds the participant's
  ids; `same-origin`, not `no-referrer`, as under `no-referrer` a browser names its form's origin
  "null");
- a body larger than `MAX_BODY` or slower than `BODY_SECONDS` to arrive is refused (413, 408)
  before any of it is parsed, headers over `MAX_HEADERS` too (431; `study.server.run` drops
  connections whose headers are slow); a form with a field twice is refused.
"""

from __future__ import annotations

import asyncio
import html
import math
import re
import secrets
import time
import uuid
from collections import Counter
from pathlib import Path
from urllib.parse import parse_qsl

from starlette.applications import Starlette
from starlette.requests import Request
from starlette.responses import (FileResponse, HTMLResponse, JSONResponse, PlainTextResponse, RedirectResponse,
                                 Response)
from starlette.routing import Route

from study.batch_folder import batch_key, video_path
from study.designs import encode_page_data, page_html
from study.exclusions import exclusion_rules, preview_exclusions
from study.pages import Pages, local_videos
from study.platforms import Arrival, plain_id
from study.platforms.export import export_text
from study.server.limits import NO_LIMITS, ArrivalLimits, SlidingLimit, minutes
from study.server.store import LEASE_SECONDS, LEFT_REASONS, AlreadyRecorded, HasLeft, SlotTaken
from study.submissions import BATCH_FIELD, check_submission, page_fields

MAX_BODY = 256 * 1024  # bytes: a whole session's answers are a few kilobytes
MAX_HEADERS = 32 * 1024  # bytes of request headers
BODY_SECONDS = 20.0  # a body must have arrived this long after its request began
TOKEN_FIELD = "token"  # the page's form sends the token it was served with
PILOT_COOKIE = "pilot_participant"  # a pilot's participant without an id, remembered by their browser
PHONE = re.compile(r"iPhone|iPod|Android.*Mobile|Mobile.*Firefox|Windows Phone|\bMobi\b")  # browsers' own words
TABLET = re.compile(r"iPad|Android(?!.*Mobile)|Tablet")


def device_of(user_agent: str) -> str:
    """"mobile", "tablet" or "desktop", as the browser names itself (what Prolific's own device
    filter also reads)."""
    return "mobile" if PHONE.search(user_agent) else "tablet" if TABLET.search(user_agent) else "desktop"
PLAIN = "text/plain; charset=utf-8"
ADMIN_PAGE = (Path(__file__).with_name("admin.html")).read_text(encoding="utf-8")
END_PAGE = """<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><meta name="viewport" content="width=device-width, initial-scale=1">
<title>{title}</title>
<style>body {{ font-family: sans-serif; max-width: 640px; margin: 3em auto; padding: 0 1em; color: #222;
line-height: 1.5; }}</style></head><body><h1>{title}</h1>{body}</body></html>"""


def message_page(title: str, *paragraphs: str, status: int = 200) -> HTMLResponse:
    """A page of plain sentences, every one escaped."""
    body = "".join(f"<p>{html.escape(p)}</p>" for p in paragraphs)
    return HTMLResponse(END_PAGE.format(title=html.escape(title), body=body), status_code=status)


def make_app(plan, design, platform, store, admin_token: str, base_url: str = "", local: bool = False,
             limits: ArrivalLimits | None = None) -> Starlette:
    """The application for one batch (`plan`), its design and platform, kept in `store`; `local`:
    a pilot (anyone opening `/start` is a participant, under `?participant=ID` or a new id, and
    ends on the thank-you page), else participants arrive and leave as their platform says
    (`Platform.arrival`, `Platform.finish`); `limits`: how often an address may take a new place
    and try an admin token (default: `ArrivalLimits()`, a pilot none)."""
    batch = Path(plan.folder)
    pages = Pages(plan, design, platform)
    own_origins = {base_url.rstrip("/")} if base_url else set()
    rules = exclusion_rules(plan)
    lease_seconds = (None if local else platform.lease_seconds(plan)) or LEASE_SECONDS
    framers = () if local else platform.frame_ancestors
    # the devices the study runs on (the platform's `devices`, where it has one; a pilot: any)
    devices = () if local else tuple(d.strip() for d in str(plan.platform_settings.get("devices", "")).split(",")
                                     if d.strip())
    ends = () if local else platform.end_origins
    limits = limits or (NO_LIMITS if local else ArrivalLimits())
    per_address = SlidingLimit(limits.per_address, limits.address_seconds)
    everyone = SlidingLimit(limits.per_minute, 60.0)
    wrong_tokens = SlidingLimit(limits.wrong_tokens, limits.token_seconds)

    def page_for(lease) -> HTMLResponse:
        data = pages.data(plan.slots[lease.slot])
        data["submit"] = {"action": "/submit", "fields": {},
                          "values": {BATCH_FIELD: plan.batch_id, TOKEN_FIELD: store.token(lease)}}
        data["progress"] = "/progress"  # where the page saves each finished page's answers
        data["leave"] = "/leave"  # where a participant who declines or fails the sound check goes
        page, answers = store.progress_of(lease)
        if page:  # a reload or a return: on from the first page not finished, with the answers so far
            data["resume"] = {"page": page, "answers": {k: v for k, v in answers.items() if k != TOKEN_FIELD}}
        return nonced(page_html(design, encode_page_data(local_videos(data, plan.base_url + "/"))), connect=True)

    def nonced(page: str, connect: bool = False) -> HTMLResponse:
        """A page whose inline scripts run under a fresh nonce, and only they (`connect`: it may
        fetch from this server)."""
        nonce = secrets.token_urlsafe(16)
        response = HTMLResponse(page.replace("<script>", f'<script nonce="{nonce}">'))
        response.headers["Content-Security-Policy"] = _policy(nonce, framers, ends, connect)
        return response

    async def start(request: Request) -> Response:
        if request.method == "HEAD":  # a link checker or a preloader: nobody takes a place
            return HTMLResponse("")
        twice = sorted(name for name, n in Counter(k for k, _ in request.query_params.multi_items()).items() if n > 1)
        if twice:
            return message_page("Please start from the study's link", f"The link names {twice[0][:40]} twice; open "
                                "the study from its own link.", status=400)
        remembered = None
        if local:  # a pilot: whoever opens the page, under the id they give, the one this browser had, or a new one
            participant = request.query_params.get("participant", "")
            if not plain_id(participant) and "new" not in request.query_params:
                participant = request.cookies.get(PILOT_COOKIE, "")
            participant = participant if plain_id(participant) else f"PILOT-{uuid.uuid4().hex[:12]}"
            remembered = participant
            arrival = Arrival(participant, f"PILOT-{uuid.uuid4().hex[:16]}")  # ids leave only as pseudonyms
        else:
            try:
                arrival = platform.arrival(plan, request.query_params)
            except ValueError as err:
                return message_page("Please start from the study's link", str(err), status=400)
        if arrival.preview:
            return message_page("Preview", "This task shows short videos with sound and asks about each. "
                                "Accept it to begin: your own page opens then.")
        device = device_of(request.headers.get("user-agent", ""))
        if devices and device not in devices:  # said before any slot is taken
            return message_page("This study needs a larger screen", f"This study runs on a {' or a '.join(devices)} "
                                f"only, and this browser is on a {device}: its pages need a larger screen.",
                                "Please return the study (on Prolific: \"Return\") and take part from a computer if "
                                "you can; nothing here counts against you.", status=403)
        if "text/html" not in request.headers.get("accept", ""):  # a browser opening the page, not a script
            return message_page("Please open this page in a web browser", "This study's page opens in a web "
                                "browser, from the study's link.", status=400)
        address = request.client.host if request.client else ""
        waits = max(per_address.wait(address), everyone.wait(""))
        if waits:  # said before a place is taken; who holds one already comes back to it in `arrive`
            held = await asyncio.to_thread(store.holds_place, arrival.participant)
            if not held:
                later = f"{minutes(waits)} minute{'s' if minutes(waits) > 1 else ''}"
                response = message_page("Please try again later", f"Too many places in this study were started "
                                        f"{'from your network' if per_address.wait(address) else 'at once'} just now. "
                                        f"Please try again in {later}, or return the task on the platform you came "
                                        "from; nothing here counts against you.", status=429)
                response.headers["Retry-After"] = str(math.ceil(waits))
                return response
        per_address.add(address)
        everyone.add("")
        lease, how = await asyncio.to_thread(store.arrive, arrival.participant, arrival.assignment,
                                             seconds=lease_seconds, details=arrival.details, latest=not local)
        if how != "new":  # no new place taken: not counted
            per_address.take_back(address)
            everyone.take_back("")
        if how == "foreign":
            return message_page("Please start from the study's link", "This link's session belongs to another "
                                "participant. Please open the study from its own link on the platform you came "
                                "from.", status=409)
        if how == "full":
            return message_page("The study is full", "Every place in this study is taken: thank you for your time.")
        if how == "done":
            answers = await asyncio.to_thread(store.answers_of, lease)
            return finished(lease, answers, "Already done")
        if how == "left":  # declined or screened out before: sent on as then, never a slot again
            return departed(lease, lease.left_reason)
        response = await asyncio.to_thread(page_for, lease)
        if remembered:  # a reload without the id comes back to this participant, not to a new slot
            response.set_cookie(PILOT_COOKIE, remembered, httponly=True, samesite="lax", path="/")
        return response

    def finished(lease, answers: dict, title: str = "Thank you") -> Response:
        """The end: the platform's (a redirect, a form sent on to it) or the thank-you page."""
        failed = design.failed_checks(plan, plan.slots[lease.slot], answers, rules)
        end = None if local else platform.finish(plan, lease, bool(failed))
        if end and "redirect" in end:
            return RedirectResponse(end["redirect"], status_code=303)
        if end and "post" in end:
            fields = "".join(f'<input type="hidden" name="{html.escape(k)}" value="{html.escape(v)}">'
                             for k, v in end["fields"].items())
            body = (f"<p>Your answers are recorded. Sending them on to {html.escape(platform.name)} ...</p>"
                    f'<form id="end" method="post" action="{html.escape(end["post"])}">{fields}'
                    '<button type="submit">Finish the task</button></form>'
                    '<script>document.getElementById("end").submit();</script>')
            return nonced(END_PAGE.format(title="Thank you", body=body))
        return message_page(title, f"Your answers are recorded as {lease.assignment}.",
                            "That is the whole task: you can close this tab now.")

    def departed(lease, reason: str) -> Response:
        """Where a participant who left without answers goes: the platform's end for `reason`, or a
        page saying what to do."""
        end = None if local else platform.leave(plan, lease, reason)
        if end and "redirect" in end:
            return RedirectResponse(end["redirect"], status_code=303)
        said = ("You chose not to take part, so the study ends here. Thank you for your time."
                if reason == "no_consent" else
                "The sound check did not pass, so this study, which needs sound, ends here. Thank you for your time.")
        if local:
            return message_page("The study ends here", said, "(A pilot: nothing was recorded but that this "
                                "participant left; /start?new=1 starts as a new participant.)")
        return message_page("The study ends here", said, f"Please return the task on {platform.name} (\"Return\"); "
                            "nothing here counts against you.")

    async def leave(request: Request) -> Response:
        """A participant leaving without answers (the page's consent declined, its sound check
        failed): recorded with the lease, the slot given back, the participant sent on."""
        lease, form = await read_form(request)
        if lease is None:
            return form
        reason = form.get("reason", "")
        if reason not in LEFT_REASONS:
            return await refuse(request, 400, f"reason {reason[:40]!r} is not one of {', '.join(LEFT_REASONS)}",
                                _excerpt(form))
        try:
            await asyncio.to_thread(store.leave, lease, reason)
        except AlreadyRecorded:
            return await sent_on_again(lease)
        fresh = await asyncio.to_thread(store.lease, lease.number)
        return departed(fresh, fresh.left_reason or reason)

    served = plan.served(list(plan.slots)) | set(plan.videos)  # videos, practice videos, the sound check's clips

    async def video(request: Request) -> Response:
        name = request.path_params["name"]
        path = video_path(batch, name)
        if name not in served or not path.is_file():  # the plan's own files only
            return PlainTextResponse("not found", status_code=404)
        response = FileResponse(path, media_type="audio/wav" if name.endswith(".wav") else "video/mp4")
        response.headers["Cache-Control"] = "public, max-age=86400"
        return response

    async def read_form(request: Request):
        """A form posted by one of this server's pages: (its lease, its fields but the token), or
        the refusal to answer with."""
        origin = request.headers.get("origin")  # every browser names it on a form's POST; "null": a sandboxed frame
        if origin != f"{request.url.scheme}://{request.url.netloc}" and origin not in own_origins:
            return None, await refuse(request, 403, "submissions come from this server's own pages",
                                      "no Origin" if origin is None else origin)
        body = request.state.body
        try:  # the bytes percent-encoded must be UTF-8 too, as the raw ones must
            pairs = parse_qsl(body.decode("utf-8"), keep_blank_values=True, strict_parsing=bool(body), errors="strict")
        except (UnicodeDecodeError, ValueError):
            return None, await refuse(request, 400, "the form could not be read (not URL-encoded UTF-8)",
                                      body[:200].decode("utf-8", "replace"))
        if any("\x00" in k or "\x00" in v for k, v in pairs):
            return None, await refuse(request, 400, "the form holds a NUL character, which no page sends", "")
        form = dict(pairs)
        if len(form) != len(pairs):
            twice = sorted(name for name, n in Counter(name for name, _ in pairs).items() if n > 1)
            return None, await refuse(request, 400, f"a field sent twice: {', '.join(twice[:5])}", "")
        try:
            lease = await asyncio.to_thread(store.lease_of_token, form.pop(TOKEN_FIELD, ""))
        except ValueError as err:
            return None, await refuse(request, 403, str(err), _excerpt(form))
        if form.get("slot") != str(lease.slot):
            return None, await refuse(request, 403, f"this page was served for slot {lease.slot}, not "
                                      f"{form.get('slot')!r}", _excerpt(form))
        return lease, form

    async def save_progress(request: Request) -> Response:
        """The answers of the pages finished so far (`page`: the first one not finished), kept
        with the lease until its submission: only the page's own fields, none checked for
        completeness (that is the submission's)."""
        lease, form = await read_form(request)
        if lease is None:
            return form
        page = form.pop("page", "")
        known = set(page_fields(plan, design, plan.slots[lease.slot])) | {BATCH_FIELD}
        strange = sorted(set(form) - known)
        if not page.isdigit() or int(page) > 1000 or strange:
            return await refuse(request, 400, f"not fields of this page: {', '.join(strange[:5])}" if strange else
                                f"page {page!r} is not a page number", _excerpt(form))
        try:
            await asyncio.to_thread(store.save_progress, lease, int(page), form)
        except (AlreadyRecorded, HasLeft) as err:
            return await refuse(request, 409, str(err), _excerpt(form))
        return Response(status_code=204)

    async def submit(request: Request) -> Response:
        lease, form = await read_form(request)
        if lease is None:
            return form
        try:
            check_submission(plan, design, plan.slots[lease.slot], form)
            await asyncio.to_thread(store.record, lease, form, "local" if local else platform.name)
        except AlreadyRecorded:  # a resend after a lost answer, a second tab: sent on as the first was
            return await sent_on_again(lease)
        except HasLeft as err:
            return await refuse(request, 409, str(err), _excerpt(form))
        except SlotTaken as err:  # a person, not a forger: told what to do, in a page
            return await refuse(request, 409, str(err), _excerpt(form), answer=message_page(
                "Your time for this task ran out", "Your place in the study went to someone else after its time "
                "limit, so these answers could not be recorded.", "Please return the task on the platform you came "
                "from (on Prolific: \"Return\"); nothing here counts against you.", status=409))
        except ValueError as err:
            return await refuse(request, 400, str(err), _excerpt(form))
        return finished(lease, form)

    async def sent_on_again(lease) -> Response:
        """The end of a participant whose answers are recorded already, as they were sent on then."""
        fresh = await asyncio.to_thread(store.lease, lease.number)
        answers = await asyncio.to_thread(store.answers_of, fresh)
        return finished(fresh, answers)

    async def refuse(request: Request, status: int, reason: str, detail: str, answer: Response | None = None) -> Response:
        """Log a refused request; answer it with `answer`, else the reason in plain text."""
        await asyncio.to_thread(store.refuse, request.url.path, reason, detail)
        return answer or PlainTextResponse(f"not recorded: {reason}", status_code=status)

    def admitted(request: Request) -> bool:
        """Whether the request carries the admin token (an address that gave wrong ones too often is
        not asked: `locked` says when to try again)."""
        address = request.client.host if request.client else ""
        request.state.address = address
        request.state.locked = bool(wrong_tokens.wait(address))
        if request.state.locked:
            return False
        given = request.headers.get("authorization", "").removeprefix("Bearer ").strip()
        right = bool(admin_token) and secrets.compare_digest(given.encode(), admin_token.encode())
        if not right:
            wrong_tokens.add(address)
        return right

    def locked(request: Request) -> Response:
        waits = wrong_tokens.wait(request.state.address)
        if request.state.locked:
            return PlainTextResponse(f"too many wrong admin tokens from this address: try again in {minutes(waits)} "
                                     "minute(s)", status_code=429, headers={"Retry-After": str(math.ceil(waits))})
        return PlainTextResponse("the admin page needs the admin token (Authorization: Bearer TOKEN)", status_code=401)

    async def admin_page(request: Request) -> Response:
        """The admin page: it asks for the token and shows what the JSON routes give (no data in
        the page itself, so it needs no token to load)."""
        return nonced(ADMIN_PAGE, connect=True)

    async def admin(request: Request) -> Response:
        """Progress, each slot's state and the last refusals (JSON)."""
        if not admitted(request):
            return locked(request)
        progress = await asyncio.to_thread(store.progress)
        states = await asyncio.to_thread(store.slot_states)
        refused = await asyncio.to_thread(store.recent_refusals)
        return JSONResponse({**progress, "slot_states": states, "recent_refusals": refused})

    async def admin_exclusions(request: Request) -> Response:
        """Who the study's exclusion rules would exclude so far, with the platform's ids (JSON)."""
        if not admitted(request):
            return locked(request)
        submitted = await asyncio.to_thread(store.submissions)
        return JSONResponse(await asyncio.to_thread(preview_exclusions, plan, submitted))

    async def admin_export(request: Request) -> Response:
        """Every submission as the server's results file (CSV), for `responses ingest` elsewhere."""
        if not admitted(request):
            return locked(request)
        submitted = await asyncio.to_thread(store.submissions)
        fields = page_fields(plan, design, plan.published_slots()[0]) if plan.published_slots() else []
        key = await asyncio.to_thread(batch_key, batch)
        return Response(export_text(submitted, fields, key), media_type="text/csv; charset=utf-8", headers={
            "Content-Disposition": f'attachment; filename="{plan.batch_id}-results.csv"'})

    async def home(request: Request) -> Response:
        if local:  # the experimenter's own machine: a way in
            progress = await asyncio.to_thread(store.progress)
            body = (f"<p>A pilot of batch {html.escape(plan.batch_id)}: {progress['done']} of {progress['slots']} "
                    'slots done.</p><p><a href="/start?new=1">Start as a new participant</a> (each takes the next '
                    "open slot; <code>/start</code> comes back to this browser's last participant, "
                    "<code>/start?participant=ID</code> to ID's own).</p>")
            return HTMLResponse(END_PAGE.format(title="Study server (pilot)", body=body))
        return message_page("Study server", "Participants arrive through the study's own link.")

    routes = [Route("/", home), Route("/start", start), Route("/videos/{name}", video),
              Route("/submit", submit, methods=["POST"]), Route("/progress", save_progress, methods=["POST"]),
              Route("/leave", leave, methods=["POST"]),
              Route("/admin", admin),
              Route("/admin/exclusions", admin_exclusions), Route("/admin/export.csv", admin_export),
              Route("/admin/page", admin_page)]
    app = Starlette(routes=routes, exception_handlers={404: _not_found, 405: _not_allowed})
    app.router.redirect_slashes = False  # its redirect would name the request's own Host header
    return _hardened(app, _policy(None, framers, ends), framed=bool(framers))


async def _not_found(request, exc) -> Response:
    return PlainTextResponse("not found", status_code=404)


async def _not_allowed(request, exc) -> Response:
    return PlainTextResponse("method not allowed", status_code=405)


def _policy(nonce: str | None = None, framers: tuple[str, ...] = (), ends: tuple[str, ...] = (),
            connect: bool = False) -> str:
    """The Content-Security-Policy: scripts only with the page's nonce, media and forms of this
    server (forms also to the platform's end, `ends`: a browser holds a form's redirect to it),
    framing only by `framers` (MTurk's ExternalQuestion), else none; fetching from this server
    only where `connect` (the admin page)."""
    script = f"'nonce-{nonce}'" if nonce else "'none'"
    forms = " ".join(("'self'",) + tuple(ends))
    frames = " ".join(framers) or "'none'"
    fetches = "connect-src 'self'; " if connect else ""
    return (f"default-src 'none'; {fetches}script-src {script}; "
            "style-src 'unsafe-inline'; img-src 'self' data:; "
            f"media-src 'self'; form-action {forms}; frame-ancestors {frames}; base-uri 'none'")


def _hardened(app, default_policy: str, framed: bool = False):
    """The app behind the body limits and the security headers (an ASGI middleware);
    `default_policy`: the CSP of responses that set none; `framed`: the page may be framed (by
    the origins the policy names), so no X-Frame-Options."""
    fixed = [(b"x-content-type-options", b"nosniff"), (b"referrer-policy", b"same-origin"),
             (b"content-security-policy", default_policy.encode()), (b"cache-control", b"no-store")]
    if not framed:
        fixed.append((b"x-frame-options", b"DENY"))

    async def guarded(scope, receive, send):
        if scope["type"] != "http":
            return await app(scope, receive, send)

        async def send_with_headers(message):
            if message["type"] == "http.response.start":
                headers = [(k, v) for k, v in message.get("headers", []) if k.lower() != b"server"]
                names = {k.lower() for k, _ in headers}
                for name, value in fixed:
                    if name not in names:
                        headers.append((name, value))
                message = {**message, "headers": headers}
            await send(message)

        if sum(len(k) + len(v) + 4 for k, v in scope["headers"]) > MAX_HEADERS:
            return await _answer(send_with_headers, 431, f"request headers are at most {MAX_HEADERS} bytes")
        if scope["method"] == "POST":
            declared = dict(scope["headers"]).get(b"content-length")
            if declared is not None and (not declared.isdigit() or int(declared) > MAX_BODY):
                return await _answer(send_with_headers, 413, f"a submission is at most {MAX_BODY} bytes")
            body, started = b"", time.monotonic()
            while True:
                left = BODY_SECONDS - (time.monotonic() - started)
                try:
                    message = await asyncio.wait_for(receive(), timeout=max(left, 0.001))
                except asyncio.TimeoutError:
                    return await _answer(send_with_headers, 408, "the submission did not arrive in time")
                if message["type"] == "http.disconnect":
                    return
                body += message.get("body", b"")
                if len(body) > MAX_BODY:
                    return await _answer(send_with_headers, 413, f"a submission is at most {MAX_BODY} bytes")
                if not message.get("more_body"):
                    break
            scope.setdefault("state", {})["body"] = body

            async def replay():
                return {"type": "http.request", "body": body, "more_body": False}

            return await app(scope, replay, send_with_headers)
        return await app(scope, receive, send_with_headers)

    return guarded


async def _answer(send, status: int, text: str) -> None:
    body = f"not recorded: {text}".encode()
    await send({"type": "http.response.start", "status": status,
                "headers": [(b"content-type", PLAIN.encode()), (b"content-length", str(len(body)).encode()),
                            (b"connection", b"close")]})
    await send({"type": "http.response.body", "body": body})


def _excerpt(form: dict) -> str:
    return "&".join(f"{k}={v}" for k, v in list(form.items())[:40])[:2000]
