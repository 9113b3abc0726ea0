"""The study server's tables (SQLAlchemy Core), the engine for a database URL, and the schema's
upgrade by Alembic (`study/server/migrations`: each change of these tables is a revision there,
so a database made by an older toolkit is brought up to date, never rebuilt).

SQLite is opened in WAL mode (readers never wait for the writer), with a busy timeout and every
transaction begun IMMEDIATE (it takes the write lock at once, so two transactions never both read
and then find they cannot write), `synchronous=NORMAL` (a committed submission survives the server
being killed; a power cut may lose the last ones, which PostgreSQL is for).
"""

from __future__ import annotations

import threading
from pathlib import Path

from sqlalchemy import (Boolean, Column, Float, ForeignKey, Integer, MetaData, String, Table, Text, create_engine,
                        event)

metadata = MetaData()
meta = Table("meta", metadata, Column("key", String(64), primary_key=True), Column("value", Text, nullable=False))
slots = Table(
    "slots", metadata,
    Column("number", Integer, primary_key=True, autoincrement=False),
    Column("done", Boolean, nullable=False, default=False),
    Column("lease", Integer, nullable=True),  # the lease holding it, while `expires` is ahead
    Column("expires", Float, nullable=True),
)
leases = Table(
    "leases", metadata,
    Column("number", Integer, primary_key=True, autoincrement=True),
    Column("slot", Integer, ForeignKey("slots.number"), nullable=False, index=True),
    Column("participant", String(200), nullable=False, index=True),
    Column("assignment", String(200), nullable=False),
    Column("issued", Float, nullable=False),
    Column("expires", Float, nullable=False),
    Column("completed", Float, nullable=True),
    Column("details", Text, nullable=True),  # JSON: the platform's own values of the arrival (its task, where to end)
    Column("left", Float, nullable=True),  # when the participant left without answers (declined, screened out)
    Column("left_reason", String(32), nullable=True),  # "no_consent" or "screened_out"
)
submissions = Table(
    "submissions", metadata,
    Column("number", Integer, primary_key=True, autoincrement=True),
    Column("lease", Integer, ForeignKey("leases.number"), nullable=False, unique=True),  # one per lease
    Column("slot", Integer, nullable=False),
    Column("participant", String(200), nullable=False),
    Column("assignment", String(200), nullable=False, unique=True),
    Column("answers", Text, nullable=False),  # the form's fields as JSON
    Column("started", Float, nullable=False),
    Column("submitted", Float, nullable=False),
    Column("source", String(40), nullable=False),  # the platform the participant came from
)
progress = Table(  # the pages a lease's participant has finished: the first page not yet done, and their answers
    "progress", metadata,
    Column("lease", Integer, ForeignKey("leases.number"), primary_key=True, autoincrement=False),
    Column("page", Integer, nullable=False),
    Column("answers", Text, nullable=False),  # the form's fields so far as JSON
    Column("saved", Float, nullable=False),
)
refusals = Table(
    "refusals", metadata,
    Column("number", Integer, primary_key=True, autoincrement=True),
    Column("at", Float, nullable=False),
    Column("route", String(200), nullable=False),
    Column("reason", String(500), nullable=False),
    Column("detail", Text, nullable=False, default=""),
)
MIGRATIONS = Path(__file__).with_name("migrations")


def engine_for(url: str):
    """An engine for `url`, SQLite set up as the module's docstring says."""
    if not url.startswith("sqlite"):
        return create_engine(url, pool_pre_ping=True)
    engine = create_engine(url, connect_args={"timeout": 30})

    @event.listens_for(engine, "connect")
    def _sqlite_settings(connection, _record):
        connection.isolation_level = None  # the driver begins nothing itself: "begin" below does
        cursor = connection.cursor()
        cursor.execute("PRAGMA journal_mode=WAL")
        cursor.execute("PRAGMA synchronous=NORMAL")
        cursor.execute("PRAGMA foreign_keys=ON")
        cursor.execute("PRAGMA busy_timeout=30000")
        cursor.close()

    @event.listens_for(engine, "begin")
    def _begin_immediate(connection):
        connection.exec_driver_sql("BEGIN IMMEDIATE")

    return engine


_UPGRADING = threading.Lock()  # Alembic's `context` and `op` are module globals: one upgrade at a time per process
UPGRADE_LOCK = 0x6E57  # PostgreSQL's advisory lock that servers starting at once upgrade under, one after another


def upgrade(engine) -> None:
    """Bring the database's schema to the newest revision (made from nothing, or from an older
    one); servers starting together on one database take turns (SQLite: its write lock, which
    the transaction takes at once; PostgreSQL: an advisory lock)."""
    from alembic import command
    from alembic.config import Config

    config = Config()
    config.set_main_option("script_location", str(MIGRATIONS))
    with _UPGRADING, engine.begin() as connection:
        if engine.dialect.name == "postgresql":
            connection.exec_driver_sql(f"SELECT pg_advisory_xact_lock({UPGRADE_LOCK})")
        config.attributes["connection"] = connection
        command.upgrade(config, "head")
