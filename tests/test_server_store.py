"""The study server's database: slots handed out under leases (a returning participant gets theirs
back, an expired lease frees its slot, a done slot is never handed out again), submissions recorded
whole and once, signed tokens, two servers on one database never giving one slot to two people,
and the migrations making exactly the tables the code uses."""

import multiprocessing
import threading
from pathlib import Path
from types import SimpleNamespace

import pytest

from core.errors import UserError
from study.server.store import LEASE_SECONDS, Store


def plan_of(folder: Path, slots: int = 3, batch_id: str = "B1"):
    """The little of a plan the store reads: its folder, batch id and published slots."""
    return SimpleNamespace(folder=folder, batch_id=batch_id,
                           published_slots=lambda: [SimpleNamespace(number=n) for n in range(slots)])


def test_slots_go_in_order_return_to_their_holder_and_free_up_when_a_lease_runs_out(tmp_path, database):
    store = Store.open(plan_of(tmp_path), database)
    t = 1000.0
    a, how = store.arrive("A", "a1", now=t)
    assert (a.slot, how) == (0, "new")
    assert [store.arrive(p, p.lower(), now=t)[0].slot for p in ("B", "C")] == [1, 2]
    assert store.arrive("D", "d1", now=t) == (None, "full")
    again, how = store.arrive("A", "a1", now=t + 10)
    assert (again.number, again.slot, how) == (a.number, 0, "returning") and again.expires == t + 10 + LEASE_SECONDS
    assert [store.arrive(p, p.lower(), now=t + 20)[1] for p in ("B", "C")] == ["returning"] * 2  # theirs run on
    later = t + 10 + LEASE_SECONDS + 1  # A's lease has run out, not B's and C's: the next arrival gets slot 0
    e, how = store.arrive("E", "e1", now=later)
    assert (e.slot, how) == (0, "new")
    assert store.arrive("A", "a1", now=later) == (None, "full")  # A's slot is E's now, and none is free
    assert store.progress(now=later) == {"slots": 3, "done": 0, "held": 3, "open": 0, "submissions": 0, "refused": 0,
                                          "left": {"no_consent": 0, "screened_out": 0}}


def test_a_submission_is_recorded_once_and_its_slot_never_handed_out_again(tmp_path, database):
    store = Store.open(plan_of(tmp_path, slots=2), database)
    t = 1000.0
    a, _ = store.arrive("A", "a1", now=t)
    b, _ = store.arrive("B", "b1", now=t)
    store.record(b, {"slot": "1", "q": "3"}, "prolific", now=t + 60)
    with pytest.raises(ValueError, match="recorded already"):  # a replay, or the page submitted from two tabs
        store.record(b, {"slot": "1", "q": "4"}, "prolific", now=t + 61)
    assert store.arrive("B", "b1", now=t + 62)[1] == "done"
    late = t + LEASE_SECONDS + 100  # A went away; C takes slot 0; A's page, submitted now, is refused
    c, _ = store.arrive("C", "c1", now=late)
    assert c.slot == 0
    with pytest.raises(ValueError, match="went to another participant"):
        store.record(a, {"slot": "0"}, "prolific", now=late + 1)
    store.record(c, {"slot": "0", "q": "5"}, "prolific", now=late + 30)
    assert store.arrive("D", "d1", now=late + 31) == (None, "full")  # both slots done
    records = store.submissions()
    assert [(s.participant, s.assignment, s.slot, s.answers["q"], s.seconds) for s in records] == [
        ("B", "b1", "1", "3", 60.0), ("C", "c1", "0", "5", 30.0)]
    assert records[0].task == "B1-0001" and records[0].started == "1970-01-01T00:16:40+00:00"
    progress = store.progress(now=late + 31)
    assert (progress["done"], progress["submissions"]) == (2, 2)


def test_tokens_are_the_servers_own_and_name_their_lease(tmp_path):
    store = Store.open(plan_of(tmp_path))
    lease, _ = store.arrive("A", "a1", now=5.0)
    token = store.token(lease)
    assert store.lease_of_token(token) == lease
    number, issued, signature = token.split(".")
    for forged in (f"{int(number) + 1}.{issued}.{signature}", f"{number}.{issued}.{'0' * 32}", "nonsense",
                   f"{number}.{issued}.{signature}<script>", ""):
        with pytest.raises(ValueError, match="no token of this server|names no lease"):
            store.lease_of_token(forged)
    (tmp_path / "other").mkdir()
    other = Store.open(plan_of(tmp_path / "other"))  # another batch's database signs with its own secret
    with pytest.raises(ValueError, match="no token of this server"):
        other.lease_of_token(token)


def test_a_database_serves_one_batch(tmp_path):
    Store.open(plan_of(tmp_path, batch_id="B1"))
    with pytest.raises(UserError, match="the database holds batch 'B1', not 'B2'; give each batch its own database"):
        Store.open(plan_of(tmp_path, batch_id="B2"))
    with pytest.raises(UserError, match="give postgresql://USER@HOST/DATABASE or leave --db out"):
        Store.open(plan_of(tmp_path), "mysql://x/y")
    with pytest.raises(UserError, match=r"cannot open the server's database .*: unable to open database file; make "
                                        "the batch folder writable or give --db"):
        Store.open(plan_of(tmp_path / "missing"))


def test_many_arrivals_at_once_never_share_a_slot(tmp_path, database):
    """Threads in one server, and two server processes on the same database."""
    Store.open(plan_of(tmp_path, slots=120), database)
    held = []

    def arrive(prefix):
        store = Store.open(plan_of(tmp_path, slots=120), database)
        for i in range(20):
            held.append(store.arrive(f"{prefix}{i}", f"{prefix}{i}")[0].slot)

    threads = [threading.Thread(target=arrive, args=(f"T{k}-",)) for k in range(3)]
    for thread in threads:
        thread.start()
    context = multiprocessing.get_context("spawn")
    with context.Pool(2) as pool:
        from_processes = pool.starmap(_arrivals, [(str(tmp_path), "P1-", database), (str(tmp_path), "P2-", database)])
    for thread in threads:
        thread.join()
    slots = held + [s for chunk in from_processes for s in chunk]
    assert len(slots) == 100 and len(set(slots)) == 100 and max(slots) < 100  # 100 people, 100 first slots


def _arrivals(folder, prefix, database=None):
    store = Store.open(plan_of(Path(folder), slots=120), database)
    return [store.arrive(f"{prefix}{i}", f"{prefix}{i}")[0].slot for i in range(20)]


def test_the_migrations_make_the_tables_the_code_uses(tmp_path, database):
    from alembic.autogenerate import compare_metadata
    from alembic.migration import MigrationContext

    from study.server import schema

    store = Store.open(plan_of(tmp_path), database)
    with store.engine.connect() as connection:
        assert compare_metadata(MigrationContext.configure(connection), schema.metadata) == []
