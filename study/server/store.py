"""The study server's database: which slot each participant holds (leases), what they submitted,
and what the server refused, in SQLite (one file in the batch folder, WAL mode, the default) or
PostgreSQL (a URL), through SQLAlchemy 2; its schema made and upgraded by Alembic
(`study/server/migrations`).

Slots are handed out as HEMVIP does: a participant arriving gets the first open slot of the
counterbalanced plan under a lease; a lease not completed by its expiry gives the slot back; a
completed slot is never handed out again; a returning participant gets their own lease back. One
statement takes a slot (an UPDATE whose WHERE holds only for an open slot), so two servers on one
database never give one slot to two people: the one that loses the race finds no row changed and
takes the next.

A submission is recorded in one transaction with its lease's completion: recorded whole or not at
all. The token a page submits with is its lease's number signed with the database's own secret
(HMAC-SHA256), so a form not made by this server, for another lease or used before is refused.
"""

from __future__ import annotations

import hashlib
import hmac
import json
import os
import secrets
import time
from dataclasses import dataclass
from pathlib import Path

from sqlalchemy import and_, func, or_, select, update
from sqlalchemy.exc import IntegrityError, OperationalError

from core.errors import UserError
from study.batch_folder import DATABASE_FILE
from study.server import schema
from study.server.schema import leases, progress, refusals, slots, submissions

LEASE_SECONDS = 3600.0  # how long a participant holds a slot before it is offered again
REFUSAL_DETAIL = 2000  # characters of a refused request kept with the reason


def database_url(batch: Path, url: str | None = None) -> str:
    """The database a batch's server uses: `url` (postgresql://...) or the SQLite file in the batch."""
    if url:
        if not url.startswith(("postgresql", "sqlite")):
            raise UserError(f"--db {url.split(':', 1)[0]}:...: the server keeps its data in SQLite or PostgreSQL; "
                            "give postgresql://USER@HOST/DATABASE or leave --db out (SQLite in the batch folder)")
        return url.replace("postgresql://", "postgresql+psycopg://", 1) if url.startswith("postgresql://") else url
    return f"sqlite:///{(Path(batch) / DATABASE_FILE).resolve()}"


class AlreadyRecorded(ValueError):
    """A lease's answers came a second time (a replay, a second tab, a resend after a lost answer)."""


class SlotTaken(ValueError):
    """A lease's answers came after it ran out and its slot went to another participant."""


class HasLeft(ValueError):
    """A lease's participant left the study without answers (declined, screened out) before."""


LEFT_REASONS = ("no_consent", "screened_out")  # why a participant may leave without answers


@dataclass(frozen=True)
class Lease:
    """A slot held by a participant: `number` (the lease's own), the slot, who, until when."""

    number: int
    slot: int
    participant: str
    assignment: str
    issued: float
    expires: float
    completed: float | None = None
    details: dict | None = None  # the platform's own values of the arrival (`Platform.arrival`)
    left_reason: str | None = None  # why they left without answers (`LEFT_REASONS`), if they did


class Store:
    """A batch's database: `open(batch, url)` makes or upgrades its schema and fills its slots."""

    def __init__(self, engine, batch_id: str, secret: bytes, folder: Path | None = None, url: str = ""):
        self.engine, self.batch_id, self.secret = engine, batch_id, secret
        self.folder, self.url = folder, url  # the batch folder, and the database's URL (no password hidden)

    @classmethod
    def open(cls, plan, url: str | None = None) -> "Store":
        url = database_url(plan.folder, url)
        if url.startswith("sqlite:///"):
            _private_file(Path(url[len("sqlite:///"):]))
        engine = schema.engine_for(url)
        try:
            schema.upgrade(engine)
        except OperationalError as err:
            where = url.split("@")[-1] if "@" in url else url  # no password in the message
            raise UserError(f"cannot open the server's database {where}: {err.orig}; make the batch folder writable "
                            "or give --db") from None
        with engine.begin() as db:
            meta = dict(db.execute(schema.meta.select()).all())
            if "batch_id" in meta and meta["batch_id"] != plan.batch_id:
                raise UserError(f"the database holds batch {meta['batch_id']!r}, not {plan.batch_id!r}; give each "
                                "batch its own database (--db), or this batch's folder")
            if "batch_id" not in meta:
                secret = secrets.token_hex(32)
                db.execute(schema.meta.insert(), [{"key": "batch_id", "value": plan.batch_id},
                                                   {"key": "secret", "value": secret}])
                meta = {"batch_id": plan.batch_id, "secret": secret}
            have = {row[0] for row in db.execute(schema.slots.select().with_only_columns(schema.slots.c.number))}
            new = [{"number": s.number, "done": False} for s in plan.published_slots() if s.number not in have]
            if new:
                db.execute(schema.slots.insert(), new)
        return cls(engine, plan.batch_id, bytes.fromhex(meta["secret"]), Path(plan.folder), url)

    # -- tokens -------------------------------------------------------------------------------------

    def token(self, lease: Lease) -> str:
        """The token a lease's page submits with: its number and when it was issued, signed."""
        payload = f"{lease.number}.{int(lease.issued * 1000)}"
        return f"{payload}.{hmac.new(self.secret, payload.encode(), hashlib.sha256).hexdigest()[:32]}"

    def lease_of_token(self, token: str) -> Lease:
        """The lease a token was issued for; a ValueError when the token is not this server's."""
        parts = str(token).split(".")
        if len(parts) != 3 or not all(p.isascii() and p.isalnum() for p in parts):
            raise ValueError("the form carries no token of this server")
        payload = f"{parts[0]}.{parts[1]}"
        expected = hmac.new(self.secret, payload.encode(), hashlib.sha256).hexdigest()[:32]
        if not hmac.compare_digest(expected, parts[2]) or not parts[0].isdigit():
            raise ValueError("the form carries no token of this server")
        lease = self.lease(int(parts[0]))
        if lease is None or int(lease.issued * 1000) != int(parts[1]):
            raise ValueError("the form's token names no lease of this server")
        return lease

    # -- leases -------------------------------------------------------------------------------------

    def lease(self, number: int) -> Lease | None:
        with self.engine.connect() as db:
            row = db.execute(leases.select().where(leases.c.number == number)).mappings().first()
        return _lease(row)

    def arrive(self, participant: str, assignment: str, now: float | None = None,
               seconds: float = LEASE_SECONDS, details: dict | None = None,
               latest: bool = False) -> tuple[Lease | None, str]:
        """A participant arriving: (their lease, "returning" | "new" | "done" | "left") or (None,
        "full") when every slot is taken or done, (None, "foreign") when `assignment` is another
        participant's; "left": they left the study before (declined consent, failed the sound
        check) and are not given a slot again. A returning participant's lease runs on; one that
        had expired is renewed when its slot is still free. `details`: the platform's own values of
        this arrival, kept with a new lease; `latest`: a returning participant's lease takes this
        arrival's assignment and details (a worker who accepted the HIT again submits the new
        assignment, at the site it came from)."""
        now = time.time() if now is None else now
        text = json.dumps(details, sort_keys=True) if details else None
        with self.engine.begin() as db:
            if latest:  # a session or assignment id reused under another participant takes nothing
                other = db.execute(select(leases.c.number).where(leases.c.assignment == assignment,
                                                                 leases.c.participant != participant).limit(1)).first()
                if other is not None:
                    return None, "foreign"
            own = db.execute(leases.select().where(leases.c.participant == participant)
                             .order_by(leases.c.number.desc())).mappings().first()
            if own is not None:
                if own["completed"] is not None:
                    return _lease(own), "done"
                if own["left"] is not None:
                    return _lease(own), "left"
                holder = db.execute(select(slots.c.lease).where(slots.c.number == own["slot"])).scalar()
                if holder == own["number"]:  # still theirs (expired or not): it runs on from now
                    values = {"expires": now + seconds}
                    if latest and (own["assignment"], own["details"]) != (assignment, text):
                        values.update(assignment=assignment, details=text)
                    db.execute(update(slots).where(slots.c.number == own["slot"]).values(expires=now + seconds))
                    db.execute(update(leases).where(leases.c.number == own["number"]).values(**values))
                    return _lease({**own, **values}), "returning"
            for _ in range(20):  # another server may take the slot chosen: then the next
                free = and_(slots.c.done.is_(False), or_(slots.c.lease.is_(None), slots.c.expires < now))
                choice = select(slots.c.number).where(free).order_by(slots.c.number).limit(1)
                if self.engine.dialect.name == "postgresql":
                    choice = choice.with_for_update(skip_locked=True)
                number = db.execute(choice).scalar()
                if number is None:
                    return None, "full"
                lease_number = db.execute(leases.insert().values(
                    slot=number, participant=participant, assignment=assignment, issued=now, expires=now + seconds,
                    details=text).returning(leases.c.number)).scalar()
                taken = db.execute(update(slots).where(and_(slots.c.number == number, free))
                                   .values(lease=lease_number, expires=now + seconds))
                if taken.rowcount == 1:
                    row = db.execute(leases.select().where(leases.c.number == lease_number)).mappings().first()
                    return _lease(row), "new"
                db.execute(leases.delete().where(leases.c.number == lease_number))
        raise RuntimeError("no slot could be taken in 20 tries")

    # -- submissions --------------------------------------------------------------------------------

    def record(self, lease: Lease, answers: dict[str, str], source: str, now: float | None = None) -> int:
        """One submission, whole, with its lease's and slot's completion; `AlreadyRecorded` when the
        lease was used already, a ValueError when its slot went to someone else."""
        now = time.time() if now is None else now
        try:
            with self.engine.begin() as db:
                done = db.execute(update(leases).where(and_(leases.c.number == lease.number, leases.c.completed.is_(None),
                                                            leases.c.left.is_(None))).values(completed=now))
                if done.rowcount != 1:
                    self._refuse_left(db, lease)
                    raise AlreadyRecorded("this page's answers were recorded already")
                holder = db.execute(select(slots.c.lease, slots.c.done).where(slots.c.number == lease.slot)).first()
                if holder is None or holder.done or holder.lease != lease.number:
                    raise SlotTaken("this page's slot went to another participant after the lease ran out")
                db.execute(update(slots).where(slots.c.number == lease.slot).values(done=True))
                number = db.execute(submissions.insert().values(
                    lease=lease.number, slot=lease.slot, participant=lease.participant, assignment=lease.assignment,
                    answers=json.dumps(answers, ensure_ascii=False, sort_keys=True), started=lease.issued,
                    submitted=now, source=source).returning(submissions.c.number)).scalar()
        except IntegrityError as err:
            raise AlreadyRecorded("this page's answers were recorded already") from err
        return number

    def save_progress(self, lease: Lease, page: int, answers: dict[str, str], now: float | None = None) -> None:
        """The answers of the pages a lease's participant has finished, `page` the first one not
        finished (kept until the lease's submission; an `AlreadyRecorded` after it). A later save
        replaces an earlier one, never with fewer pages (a second tab behind the first)."""
        now = time.time() if now is None else now
        text = json.dumps(answers, ensure_ascii=False, sort_keys=True)
        for _ in range(2):  # two tabs saving the first time at once: one inserts, the other then updates
            try:
                with self.engine.begin() as db:
                    self._refuse_left(db, lease)
                    completed = db.execute(select(leases.c.completed).where(leases.c.number == lease.number)).scalar()
                    if completed is not None:
                        raise AlreadyRecorded("this page's answers were recorded already")
                    saved = db.execute(select(progress.c.page).where(progress.c.lease == lease.number)).scalar()
                    if saved is None:
                        db.execute(progress.insert().values(lease=lease.number, page=page, answers=text, saved=now))
                    elif page >= saved:
                        db.execute(update(progress).where(progress.c.lease == lease.number)
                                   .values(page=page, answers=text, saved=now))
                return
            except IntegrityError:
                continue

    def leave(self, lease: Lease, reason: str, now: float | None = None) -> None:
        """The participant leaves without answers (`reason`: one of `LEFT_REASONS`): the lease
        records it and its slot goes back to the study at once. `AlreadyRecorded` when the lease's
        answers were recorded; leaving twice keeps the first reason."""
        if reason not in LEFT_REASONS:
            raise ValueError(f"reason {reason!r} is not one of {', '.join(LEFT_REASONS)}")
        now = time.time() if now is None else now
        with self.engine.begin() as db:
            marked = db.execute(update(leases).where(and_(leases.c.number == lease.number, leases.c.completed.is_(None),
                                                          leases.c.left.is_(None))).values(left=now, left_reason=reason))
            if marked.rowcount != 1:
                completed = db.execute(select(leases.c.completed).where(leases.c.number == lease.number)).scalar()
                if completed is not None:
                    raise AlreadyRecorded("this page's answers were recorded already")
                return
            db.execute(update(slots).where(and_(slots.c.number == lease.slot, slots.c.lease == lease.number))
                       .values(lease=None, expires=None))

    @staticmethod
    def _refuse_left(db, lease: Lease) -> None:
        reason = db.execute(select(leases.c.left_reason).where(leases.c.number == lease.number)).scalar()
        if reason is not None:
            raise HasLeft(f"this participant left the study before ({reason.replace('_', ' ')})")

    def progress_of(self, lease: Lease) -> tuple[int, dict[str, str]]:
        """(the first page a lease's participant has not finished, the answers before it); (0, {})
        when none was saved."""
        with self.engine.connect() as db:
            row = db.execute(select(progress.c.page, progress.c.answers).where(progress.c.lease == lease.number)).first()
        return (row.page, json.loads(row.answers)) if row else (0, {})

    def answers_of(self, lease: Lease) -> dict[str, str]:
        """The answers recorded with a lease (empty when none are)."""
        with self.engine.connect() as db:
            text = db.execute(select(submissions.c.answers).where(submissions.c.lease == lease.number)).scalar()
        return json.loads(text) if text else {}

    def holds_place(self, participant: str) -> bool:
        """Whether `participant` was given a place before (held, done or left): they come back to it."""
        with self.engine.connect() as db:
            return db.execute(select(leases.c.number).where(leases.c.participant == participant).limit(1)).first() \
                is not None

    def refuse(self, route: str, reason: str, detail: str = "", now: float | None = None) -> None:
        """Log a refused request: when, where, why, and its start (a NUL written as `\\x00`: PostgreSQL's
        text holds none)."""
        def text(value: str, size: int) -> str:
            return value.replace("\x00", "\\x00")[:size]

        with self.engine.begin() as db:
            db.execute(refusals.insert().values(at=time.time() if now is None else now, route=text(route, 200),
                                                reason=text(reason, 500), detail=text(detail, REFUSAL_DETAIL)))

    def submissions(self) -> list:
        """Every recorded submission as `study.submissions.Submission`s, in the order recorded."""
        from datetime import datetime, timezone

        from study.submissions import Submission

        def iso(t):
            return datetime.fromtimestamp(t, timezone.utc).isoformat(timespec="seconds")

        with self.engine.connect() as db:
            rows = db.execute(select(submissions, leases.c.details).join(leases, leases.c.number == submissions.c.lease)
                              .order_by(submissions.c.number)).mappings().all()
        return [Submission(participant=r["participant"], assignment=r["assignment"], answers=json.loads(r["answers"]),
                           seconds=round(r["submitted"] - r["started"], 3),
                           task=json.loads(r["details"] or "{}").get("task") or f"{self.batch_id}-{r['slot']:04d}",
                           started=iso(r["started"]), submitted=iso(r["submitted"]), source=("database", r["number"]))
                for r in rows]

    def progress(self, now: float | None = None) -> dict:
        """Slots done, held under a running lease, and open; submissions and refusals so far."""
        now = time.time() if now is None else now
        with self.engine.connect() as db:
            total = db.execute(select(func.count()).select_from(slots)).scalar()
            done = db.execute(select(func.count()).select_from(slots).where(slots.c.done.is_(True))).scalar()
            held = db.execute(select(func.count()).select_from(slots).where(
                slots.c.done.is_(False), slots.c.lease.is_not(None), slots.c.expires >= now)).scalar()
            recorded = db.execute(select(func.count()).select_from(submissions)).scalar()
            refused = db.execute(select(func.count()).select_from(refusals)).scalar()
            left = dict(db.execute(select(leases.c.left_reason, func.count()).where(leases.c.left.is_not(None))
                                   .group_by(leases.c.left_reason)).all())
        return {"slots": total, "done": done, "held": held, "open": total - done - held, "submissions": recorded,
                "refused": refused, "left": {reason: left.get(reason, 0) for reason in LEFT_REASONS}}


    def slot_states(self, now: float | None = None) -> list[dict]:
        """Each slot: "done", "held" (under a running lease: by whom, until when) or "open"."""
        now = time.time() if now is None else now
        with self.engine.connect() as db:
            rows = db.execute(select(slots.c.number, slots.c.done, slots.c.expires, leases.c.participant)
                              .outerjoin(leases, leases.c.number == slots.c.lease).order_by(slots.c.number)).all()
        return [{"slot": r.number, "state": "done" if r.done else "held" if r.expires is not None and r.expires >= now
                 else "open", "participant": r.participant if r.done or (r.expires or 0) >= now else None,
                 "expires": r.expires if not r.done and (r.expires or 0) >= now else None} for r in rows]

    def recent_refusals(self, count: int = 50) -> list[dict]:
        """The last `count` refused requests, newest first."""
        with self.engine.connect() as db:
            rows = db.execute(refusals.select().order_by(refusals.c.number.desc()).limit(count)).mappings().all()
        return [{"at": r["at"], "route": r["route"], "reason": r["reason"]} for r in rows]


def _private_file(path: Path) -> None:
    """The SQLite file made, or kept, readable by its owner only (mode 0600: it holds the
    participants' platform ids and the secret that signs tokens); SQLite gives its -wal and -shm
    files the database file's mode."""
    if not path.parent.is_dir():
        return  # the store's own error names it
    try:
        os.close(os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600))
    except FileExistsError:
        pass
    except OSError:
        return  # an unwritable folder: the store's own error names it
    for made in (path, path.with_name(path.name + "-wal"), path.with_name(path.name + "-shm")):
        try:
            if made.exists() and made.stat().st_mode & 0o077 and made.stat().st_uid == os.getuid():
                os.chmod(made, 0o600)
        except OSError:
            pass


def _lease(row) -> Lease | None:
    if row is None:
        return None
    return Lease(number=row["number"], slot=row["slot"], participant=row["participant"], assignment=row["assignment"],
                 issued=row["issued"], expires=row["expires"], completed=row["completed"],
                 details=json.loads(row["details"]) if row["details"] else None, left_reason=row.get("left_reason"))
