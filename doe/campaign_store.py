"""The campaign store: one SQLite file per campaign folder, one row per run.

Why SQLite (stdlib `sqlite3`): a run's result must be committed atomically and survive a
``kill -9`` at any moment. Each finished run is written in its own transaction, so after a
crash the store holds every run that finished and none half-written; the run number is the
primary key, so no run can be recorded twice. WAL journal with ``synchronous=FULL``: readers
(``seedcal status``) never block the writer, and a committed run survives a power cut too.

One writer: only the client process writes (workers return results to it); a second client on
the same folder is refused by an exclusive POSIX lock on ``campaign.lock`` (released by the
kernel when the holder dies, so a killed campaign never leaves a stale lock; POSIX locks are
not inherited by worker processes).

Damage is caught, never used (issue 30): every open runs ``PRAGMA integrity_check``; each run's
row carries a checksum of its content (``checksum``, verified on every read), so a changed digit
is refused, not exported (the meta table has one checksum too, ``meta_checksum``); and the lock file doubles as a ledger (`CampaignLock`): the writer
records in it whether the store is open and how many runs and outcomes it has committed. A
store holding fewer than the ledger says (its ``-wal`` file lost or damaged after a kill -9, an
older copy put back) or a store left open by a killed writer whose ``-wal`` file is gone is
refused with the way to recover (`InputError`: exit 2), so no committed run is silently lost or
re-run. The WAL is checkpointed into the main file at creation and at most every second after
a commit, so accepting a lost ``-wal`` costs at most that last second's runs
(benchmarks/bench_store.py measures what each setting costs).

Schema (``schema_version`` 2; a version-1 store, without ``checksum``, is read as it is and
upgraded when next opened for writing):

- ``meta(key, value)``: ``format`` = ``seedcal-campaign``, ``schema_version``, ``created_at``,
  ``seedcal_version``, ``campaign_seed``, ``evaluator_spec``, ``config_hash``,
  ``evaluator_config`` (JSON), ``parameters``, ``responses``, ``plan_columns``,
  ``plan_factors`` (JSON: the plan's sidecar factors or null), ``plan_source``, ``n_runs``;
  an adaptive campaign (`doe.adaptive_campaign`) adds ``design`` = ``adaptive``, ``adaptive``
  (JSON: its settings) and ``adaptive_state`` (JSON: how far it got, how it ended); its plan
  grows by batches (`CampaignStore.append`), rows already recorded never change.
- ``runs``: ``run`` (primary key, the plan's run number), ``plan_row`` (JSON of the plan's row),
  ``params`` (JSON: the evaluator's inputs), ``seed``, ``config_hash``, ``seedcal_version`` (of
  the process that computed the run), ``status`` (pending, done, failed), ``responses`` (JSON),
  ``attempts``, ``started_at``/``finished_at`` [s since the epoch], ``wall_s``/``cpu_s`` [s],
  ``error`` (one line), ``traceback``, ``checksum`` (`row_checksum` of the other columns).

Floats are stored as JSON text written with `repr`, which round-trips every float64 exactly,
so a resumed campaign's results are bitwise those of an uninterrupted one.
"""
from __future__ import annotations

import contextlib
import errno
import fcntl
import hashlib
import json
import os
import sqlite3
import time
from pathlib import Path
from typing import Any, Iterable, Sequence

from seedcal import __version__
from seedcal.errors import InputError
from seedcal.jsonio import to_jsonable
from seedcal.jsonio import dumps

__all__ = ["STORE_NAME", "LOCK_NAME", "FORMAT", "SCHEMA_VERSION", "CampaignStore", "CampaignLock",
           "store_path", "read_ledger", "row_checksum", "blank_lock"]

STORE_NAME = "campaign.sqlite"
LOCK_NAME = "campaign.lock"
FORMAT = "seedcal-campaign"
SCHEMA_VERSION = 2
READABLE_SCHEMAS = ("1", "2")   # 1: no checksums (upgraded to 2 on a write open)
STATUSES = ("pending", "done", "failed")
_SQLITE_MAGIC = b"SQLite format 3\x00"

_SCHEMA = """
CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE runs (
    run INTEGER PRIMARY KEY,
    plan_row TEXT NOT NULL,
    params TEXT NOT NULL,
    seed INTEGER NOT NULL,
    config_hash TEXT NOT NULL,
    seedcal_version TEXT,
    status TEXT NOT NULL CHECK (status IN ('pending', 'done', 'failed')),
    responses TEXT,
    attempts INTEGER NOT NULL DEFAULT 0,
    started_at REAL,
    finished_at REAL,
    wall_s REAL,
    cpu_s REAL,
    error TEXT,
    traceback TEXT,
    checksum TEXT
);
"""

RUN_COLUMNS = ("run", "plan_row", "params", "seed", "config_hash", "seedcal_version", "status",
               "responses", "attempts", "started_at", "finished_at", "wall_s", "cpu_s", "error",
               "traceback")
_JSON_COLUMNS = ("plan_row", "params", "responses")
# meta entries every reader relies on, and how each must parse
_META_REQUIRED = {"created_at": float, "seedcal_version": str, "campaign_seed": int, "evaluator_spec": str,
                  "config_hash": str, "evaluator_config": json.loads}
_META_JSON = ("evaluator_config", "parameters", "responses", "plan_columns", "plan_factors", "adaptive",
              "adaptive_state")
# A checkpoint costs about 15 ms on a local disk, 4 times a FULL commit (benchmarks/bench_store.py):
# at most one a second keeps that under 2 % of a campaign's time
CHECKPOINT_EVERY_S = 1.0
LEDGER_BYTES = 512   # the lock file's record, padded so that each update overwrites it in place


def store_path(directory: str | os.PathLike) -> Path:
    return Path(directory) / STORE_NAME


def row_checksum(values: Iterable) -> str:
    """Checksum of a run's row (its `RUN_COLUMNS` values as stored): SHA-256 of their JSON."""
    text = json.dumps(list(values), separators=(",", ":"), allow_nan=True)
    return hashlib.sha256(text.encode()).hexdigest()[:32]


def _json(obj: Any) -> str:
    # strict JSON; floats by repr (exact round trip)
    return json.dumps(to_jsonable(obj), allow_nan=False, separators=(",", ":"))


# ---------------------------------------------------------------------------------- lock

_HELD: dict[str, "CampaignLock"] = {}   # POSIX locks are per process: refuse a second in-process holder too


class CampaignLock:
    """Exclusive lock of a campaign folder (`campaign.lock`), held while a campaign runs.

    The file also holds the store's ledger, one JSON line written by the holder: ``pid``,
    ``store`` (``open`` from the writer's first open of the store until its clean close,
    ``closed`` after), ``runs`` and ``recorded`` (the runs and the outcomes committed so far,
    each counted only after its commit). It is what `CampaignStore` checks a store against
    (`read_ledger`); deleting the file forgets it (the way to accept a store that lost runs).
    """

    def __init__(self, directory: str | os.PathLike):
        self.path = Path(directory) / LOCK_NAME
        self._fd: int | None = None
        self.ledger: dict = {}

    def acquire(self) -> "CampaignLock":
        key = str(self.path.resolve())
        if key in _HELD:
            raise InputError(f"{self.path.parent}: another campaign in this process is running on this folder")
        try:
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
        except IsADirectoryError:
            raise InputError(f"{self.path}: is a folder, not the campaign's lock file; remove it") from None
        except OSError as exc:   # a read-only folder or file system, no permission
            raise InputError(f"{self.path}: cannot open the campaign's lock file ({exc.strerror}): the campaign "
                             f"folder must be writable to run a campaign") from None
        try:
            fcntl.lockf(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            os.close(fd)
            if exc.errno in (errno.EACCES, errno.EAGAIN):
                holder = self._holder()
                raise InputError(f"{self.path.parent}: another `seedcal run` is running on this folder"
                                 f"{f' (pid {holder})' if holder else ''}; wait for it or stop it first") from None
            raise
        self._fd = fd
        self.ledger = _parse_ledger(os.pread(fd, 4 * LEDGER_BYTES, 0)) or {"store": None, "runs": 0, "recorded": 0}
        try:
            self.update(pid=os.getpid())
        except OSError as exc:   # (a full disk)
            self._fd = None
            os.close(fd)
            raise InputError(f"{self.path}: cannot write the campaign's lock file ({exc.strerror})") from None
        _HELD[key] = self
        return self

    def update(self, **fields) -> None:
        """Rewrite the ledger with `fields` changed (in place: no fsync, a kill -9 keeps it)."""
        self.ledger.update(fields)
        text = json.dumps({"ledger": 1, **self.ledger}, separators=(",", ":"))
        data = text.encode().ljust(LEDGER_BYTES - 1) + b"\n"
        if os.fstat(self._fd).st_size != len(data):
            os.ftruncate(self._fd, 0)
        os.pwrite(self._fd, data, 0)

    def _holder(self) -> str:
        try:
            raw = self.path.read_bytes()
        except OSError:
            return ""
        led = _parse_ledger(raw)
        if led is not None:
            return str(led.get("pid", ""))
        return raw.decode(errors="replace").strip()   # (a lock file of an older seedcal: the pid alone)

    def release(self) -> None:
        if self._fd is not None:
            _HELD.pop(str(self.path.resolve()), None)
            os.close(self._fd)   # closing the descriptor drops the POSIX lock
            self._fd = None

    def __enter__(self):
        return self.acquire()

    def __exit__(self, *exc):
        self.release()


def _parse_ledger(raw: bytes) -> dict | None:
    try:
        d = json.loads(raw.decode())
    except (UnicodeDecodeError, ValueError):
        return None
    if not isinstance(d, dict) or d.get("ledger") != 1:
        return None
    d.pop("ledger")
    return d


def read_ledger(directory: str | os.PathLike) -> dict | None:
    """The ledger in `directory`'s lock file: the lock holder's own, else the file's (None when
    there is none: no file, or one of an older seedcal)."""
    lock = _HELD.get(str((Path(directory) / LOCK_NAME).resolve()))
    if lock is not None:
        return dict(lock.ledger)
    try:
        return _parse_ledger((Path(directory) / LOCK_NAME).read_bytes())
    except OSError:
        return None


def blank_lock(path: Path) -> bool:
    """True when `path` is a campaign lock file, not held, that never saw a store (a campaign
    refused before it began); such a file is removed then (it records nothing)."""
    path = Path(path)
    if path.name != LOCK_NAME or not path.is_file() or str(path.resolve()) in _HELD:
        return False
    try:
        led = _parse_ledger(path.read_bytes())
    except OSError:
        return False
    if led is None or led.get("store") is not None or led.get("runs") or led.get("recorded"):
        return False
    if (path.parent / STORE_NAME).exists():
        return False
    path.unlink()
    return True


def _held_lock(p: Path) -> "CampaignLock | None":
    return _HELD.get(str((p.parent / LOCK_NAME).resolve()))


# ---------------------------------------------------------------------------------- store

class CampaignStore:
    """A campaign's SQLite store. Open with `CampaignStore.open` (existing) or `create`.

    Opened for writing, the caller holds the folder's `CampaignLock`: the store then keeps the
    lock's ledger (see the module docstring) up to date after every commit.
    """

    def __init__(self, path: Path, conn: sqlite3.Connection, meta: dict, sealed: bool = True,
                 writer: bool = False):
        self.path = path
        self._conn = conn
        self.meta = meta
        self._sealed = sealed          # the rows carry checksums (schema 2)
        self._checkpointed = time.monotonic()
        self._lock = _held_lock(path) if writer else None
        self._counts = _counts(conn, path) if self._lock is not None else None
        if self._lock is not None:
            self._lock.update(store="open", runs=self._counts[0], recorded=self._counts[1])

    # -- opening -----------------------------------------------------------------------------
    @staticmethod
    def exists(directory: str | os.PathLike) -> bool:
        """True when `directory` holds a store with a committed campaign in it.

        Refused (`InputError`) when the folder's ledger says runs were committed to a store
        that is missing or empty: that campaign would otherwise be started again from scratch.
        """
        p = store_path(directory)
        if not p.is_file() or p.stat().st_size == 0:
            _check_not_lost(p, None)
            return False
        conn = _connect_checked(p, readonly=True)
        try:
            found = _has_tables(conn)
        except sqlite3.DatabaseError as exc:
            raise _corrupt(p, exc) from None
        finally:
            conn.close()
        if not found:
            _check_not_lost(p, None)
        return found

    @classmethod
    def open(cls, directory: str | os.PathLike, readonly: bool = False) -> "CampaignStore":
        p = store_path(directory)
        if not p.is_file():
            _check_not_lost(p, None)
            raise InputError(f"{directory}: no campaign here (no {STORE_NAME})")
        ledger = read_ledger(p.parent)   # before the counts: a live writer only adds to both, ledger last
        conn = _connect_checked(p, readonly=readonly)
        try:
            meta = _read_meta(conn, p)
            _check_not_lost(p, _counts(conn, p), ledger)
            sealed = "checksum" in _columns(conn, p)
            if not readonly:
                _set_pragmas(conn)
                if not sealed:
                    _upgrade(conn, p)
                    meta = _read_meta(conn, p)
                    sealed = True
        except BaseException:
            conn.close()
            raise
        return cls(p, conn, meta, sealed=sealed, writer=not readonly)

    @classmethod
    def create(cls, directory: str | os.PathLike, meta: dict, rows: Iterable[dict]) -> "CampaignStore":
        """Create the store with its meta and every run pending, in one transaction.

        A crash before the commit leaves a store with no tables, which `exists` reports as
        empty and the next `create` replaces.
        """
        directory = Path(directory)
        p = store_path(directory)
        _check_not_lost(p, None)
        lock = _held_lock(p)
        if lock is not None:   # before the -wal exists: a kill from here on leaves the ledger "open"
            lock.update(store="open")
        try:
            if p.exists() and p.stat().st_size > 0:
                conn = _connect_checked(p, readonly=False)
                if _has_tables(conn):
                    conn.close()
                    raise InputError(f"{p}: a campaign store already exists")
            else:
                conn = sqlite3.connect(p, isolation_level=None)
            _set_pragmas(conn)
        except sqlite3.OperationalError as exc:   # a read-only folder, a full disk
            raise InputError(f"{p}: cannot create the campaign store ({exc})") from None
        full = {"format": FORMAT, "schema_version": str(SCHEMA_VERSION), "created_at": repr(time.time()),
                "seedcal_version": __version__, **{k: str(v) for k, v in meta.items()}}
        try:
            conn.execute("BEGIN IMMEDIATE")
            # statements one by one: executescript() would commit the open transaction
            for stmt in _SCHEMA.split(";"):
                if stmt.strip():
                    conn.execute(stmt)
            conn.executemany("INSERT INTO meta(key, value) VALUES (?, ?)", sorted(full.items()))
            _seal_meta(conn)
            conn.executemany(
                "INSERT INTO runs(run, plan_row, params, seed, config_hash, status) VALUES (?, ?, ?, ?, ?, 'pending')",
                [(int(r["run"]), _json(r["plan_row"]), _json(r["params"]), int(r["seed"]), r["config_hash"])
                 for r in rows])
            _seal(conn)
            conn.execute("COMMIT")
            _checkpoint(conn)
        except BaseException as exc:
            if conn.in_transaction:
                conn.execute("ROLLBACK")
            conn.close()
            if isinstance(exc, sqlite3.OperationalError):   # disk full, read-only folder, ...
                raise InputError(f"{p}: cannot create the campaign store ({exc})") from None
            raise
        return cls(p, conn, _read_meta(conn, p), writer=True)

    def close(self) -> None:
        if self._lock is not None:
            # the WAL into the main file first: the ledger then says "closed" truthfully
            with contextlib.suppress(sqlite3.Error):
                self._conn.execute("PRAGMA wal_checkpoint(TRUNCATE)")
            with contextlib.suppress(OSError):
                self._lock.update(store="closed")
            self._lock = None
        self._conn.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # -- reading -----------------------------------------------------------------------------
    def runs(self, status: str | None = None) -> list[dict]:
        """All runs (or those with `status`), in run order, JSON columns decoded.

        Each row is checked against its checksum; a row that fails, or whose JSON does not
        parse, is refused (`InputError` naming the run), never returned.
        """
        cols = RUN_COLUMNS + (("checksum",) if self._sealed else ())
        sql = f"SELECT {', '.join(cols)} FROM runs"
        args: tuple = ()
        if status is not None:
            sql += " WHERE status = ?"
            args = (status,)
        try:
            rows = self._conn.execute(sql + " ORDER BY run", args).fetchall()
        except sqlite3.DatabaseError as exc:
            raise _corrupt(self.path, exc) from None
        out = []
        for row in rows:
            if self._sealed and row_checksum(row[:-1]) != row[-1]:
                raise InputError(f"{self.path}, run {row[0]}: its stored record does not match its checksum "
                                 f"(the file was changed outside seedcal); nothing was changed: restore "
                                 f"{STORE_NAME} from a copy, or run the campaign again in another --dir")
            d = dict(zip(RUN_COLUMNS, row))
            for k in _JSON_COLUMNS:
                try:
                    d[k] = None if d[k] is None else json.loads(d[k])
                except (TypeError, ValueError):
                    raise InputError(f"{self.path}, run {row[0]}, column {k!r}: not valid JSON (a damaged "
                                     f"store); nothing was changed") from None
            out.append(d)
        return out

    def counts(self) -> dict[str, int]:
        try:
            got = dict(self._conn.execute("SELECT status, COUNT(*) FROM runs GROUP BY status").fetchall())
        except sqlite3.DatabaseError as exc:
            raise _corrupt(self.path, exc) from None
        return {s: int(got.get(s, 0)) for s in STATUSES}

    # -- writing (the one writer) ----------------------------------------------------------
    def append(self, rows: Iterable[dict], n_runs: int | None = None) -> None:
        """Add runs (pending) to a growing plan, in one transaction (an adaptive design's batch).

        Runs already recorded are immutable: a run number that exists is refused (primary key),
        nothing of the batch is written then. A crash before the commit leaves the store as it
        was. `n_runs` updates the meta's plan length.
        """
        rows = list(rows)
        self._conn.execute("BEGIN IMMEDIATE")
        try:
            self._conn.executemany(
                "INSERT INTO runs(run, plan_row, params, seed, config_hash, status) VALUES (?, ?, ?, ?, ?, 'pending')",
                [(int(r["run"]), _json(r["plan_row"]), _json(r["params"]), int(r["seed"]), r["config_hash"])
                 for r in rows])
            _seal(self._conn, [int(r["run"]) for r in rows])
            if n_runs is not None:
                self._conn.execute("UPDATE meta SET value = ? WHERE key = 'n_runs'", (str(int(n_runs)),))
                _seal_meta(self._conn)
            self._conn.execute("COMMIT")
        except sqlite3.IntegrityError:
            self._conn.execute("ROLLBACK")
            raise InputError(f"{self.path}: a run of the batch is already recorded (recorded runs are immutable)") from None
        except BaseException:
            if self._conn.in_transaction:
                self._conn.execute("ROLLBACK")
            raise
        self._committed(runs=len(rows))
        self.meta = _read_meta(self._conn, self.path)

    def set_meta(self, key: str, value: str) -> None:
        """Set one meta entry (e.g. how an adaptive design ended), in its own transaction."""
        if key in ("format", "schema_version", "created_at", "campaign_seed", "config_hash", "evaluator_spec"):
            raise ValueError(f"set_meta: {key!r} identifies the campaign and is never changed")
        self._conn.execute("BEGIN IMMEDIATE")
        try:
            self._conn.execute("INSERT INTO meta(key, value) VALUES (?, ?) "
                               "ON CONFLICT(key) DO UPDATE SET value = excluded.value", (key, str(value)))
            if self._sealed:
                _seal_meta(self._conn)
            self._conn.execute("COMMIT")
        except BaseException:
            if self._conn.in_transaction:
                self._conn.execute("ROLLBACK")
            raise
        self._committed()
        self.meta[key] = str(value)

    def record(self, run: int, outcome: dict) -> None:
        """Commit one run's outcome (``status`` done or failed) in one transaction.

        A run already done is never overwritten (the WHERE clause), so a result cannot be
        recorded twice even if a run were evaluated twice.
        """
        status = outcome["status"]
        if status not in ("done", "failed"):
            raise ValueError(f"record: bad status {status!r}")
        responses = outcome.get("responses")
        self._conn.execute("BEGIN IMMEDIATE")
        try:
            cur = self._conn.execute(
                "UPDATE runs SET status = ?, responses = ?, seedcal_version = ?, attempts = attempts + 1, "
                "started_at = ?, finished_at = ?, wall_s = ?, cpu_s = ?, error = ?, traceback = ? "
                "WHERE run = ? AND status != 'done'",
                (status, None if responses is None else _json(responses), __version__,
                 outcome.get("started_at"), outcome.get("finished_at"), outcome.get("wall_s"),
                 outcome.get("cpu_s"), outcome.get("error"), outcome.get("traceback"), int(run)))
            changed = cur.rowcount
            if self._sealed:
                _seal(self._conn, [int(run)])
            self._conn.execute("COMMIT")
        except BaseException:
            if self._conn.in_transaction:
                self._conn.execute("ROLLBACK")
            raise
        self._committed(recorded=max(changed, 0))

    def _committed(self, runs: int = 0, recorded: int = 0) -> None:
        """After a commit: the WAL into the main file at most every `CHECKPOINT_EVERY_S` (a lost
        -wal then costs at most the runs of that last interval, and its loss is detected), then
        the ledger, which counts a commit only once it is durable."""
        now = time.monotonic()
        if now - self._checkpointed >= CHECKPOINT_EVERY_S:
            _checkpoint(self._conn)
            self._checkpointed = now
        if self._lock is not None:
            n, k = self._counts
            self._counts = (n + runs, k + recorded)
            self._lock.update(runs=self._counts[0], recorded=self._counts[1])


def _checkpoint(conn: sqlite3.Connection) -> None:
    conn.execute("PRAGMA wal_checkpoint(PASSIVE)")   # (a reader's snapshot may hold part back: harmless)


def _seal(conn: sqlite3.Connection, runs: Sequence[int] | None = None) -> None:
    """Write the checksum of the given runs' rows (all rows: None), inside the caller's transaction."""
    sql = f"SELECT {', '.join(RUN_COLUMNS)} FROM runs"
    if runs is None:
        rows = conn.execute(sql).fetchall()
    else:
        rows = [r for run in runs for r in conn.execute(sql + " WHERE run = ?", (int(run),)).fetchall()]
    conn.executemany("UPDATE runs SET checksum = ? WHERE run = ?", [(row_checksum(r), r[0]) for r in rows])


META_CHECKSUM = "meta_checksum"


def _meta_checksum(meta: dict) -> str:
    return row_checksum(sorted((k, v) for k, v in meta.items() if k != META_CHECKSUM))


def _seal_meta(conn: sqlite3.Connection) -> None:
    """Write the meta table's checksum (of every other entry), inside the caller's transaction."""
    meta = dict(conn.execute("SELECT key, value FROM meta").fetchall())
    conn.execute("INSERT INTO meta(key, value) VALUES (?, ?) ON CONFLICT(key) DO UPDATE SET value = excluded.value",
                 (META_CHECKSUM, _meta_checksum(meta)))


def _upgrade(conn: sqlite3.Connection, p: Path) -> None:
    """Schema 1 -> 2: add the checksums (of the rows as they are now), in one transaction."""
    conn.execute("BEGIN IMMEDIATE")
    try:
        conn.execute("ALTER TABLE runs ADD COLUMN checksum TEXT")
        _seal(conn)
        conn.execute("UPDATE meta SET value = ? WHERE key = 'schema_version'", (str(SCHEMA_VERSION),))
        _seal_meta(conn)
        conn.execute("COMMIT")
    except BaseException as exc:
        if conn.in_transaction:
            conn.execute("ROLLBACK")
        if isinstance(exc, sqlite3.OperationalError):
            raise InputError(f"{p}: cannot upgrade the campaign store to schema {SCHEMA_VERSION} ({exc})") from None
        raise


def _counts(conn: sqlite3.Connection, p: Path) -> tuple[int, int]:
    """(runs, outcomes recorded) in the store: what the ledger counts."""
    try:
        n, k = conn.execute("SELECT COUNT(*), COALESCE(SUM(attempts), 0) FROM runs").fetchone()
    except sqlite3.DatabaseError as exc:
        raise _corrupt(p, exc) from None
    return int(n), int(k)


def _recover_hint(p: Path) -> str:
    return (f"put back the {p.name}-wal file that went with it (or a copy of the whole folder), or, to go on "
            f"with what {p.name} holds and evaluate the lost runs again, delete {p.parent / LOCK_NAME}")


def _check_not_lost(p: Path, counts: tuple[int, int] | None, ledger: dict | None = None) -> None:
    """Refuse a store holding fewer runs or outcomes than its ledger (read before the counts)
    says were committed."""
    ledger = read_ledger(p.parent) if ledger is None else ledger
    if not ledger:
        return
    want = (int(ledger.get("runs") or 0), int(ledger.get("recorded") or 0))
    have = counts or (0, 0)
    if want[0] > have[0] or want[1] > have[1]:
        what = (f"holds {have[0]} runs and {have[1]} recorded outcomes" if counts else
                "is missing or empty")
        raise InputError(f"{p}: {what}, but {want[0]} runs and {want[1]} outcomes were committed to it "
                         f"(ledger {p.parent / LOCK_NAME}): committed runs were lost (a missing or damaged "
                         f"-wal file, or an older copy); nothing was changed: {_recover_hint(p)}")


def _check_wal(p: Path) -> None:
    """Refuse a store that a killed writer left open (its ledger says so) whose -wal file is gone:
    the runs committed since its last checkpoint would be silently lost."""
    ledger = read_ledger(p.parent)
    wal = p.with_name(p.name + "-wal")
    if not ledger or ledger.get("store") != "open" or wal.exists():
        return
    if _header(p)[18:20] != b"\x02\x02":   # not in WAL mode: there is no -wal file to lose
        return
    if (read_ledger(p.parent) or {}).get("store") != "open":   # a writer closing cleanly meanwhile
        return
    raise InputError(f"{p}: its {wal.name} file is missing after an unclean stop (the `seedcal run` holding "
                     f"the folder, pid {ledger.get('pid')}, was killed): runs it committed may be lost; "
                     f"nothing was changed: {_recover_hint(p)}")


def _header(p: Path) -> bytes:
    try:
        with open(p, "rb") as fh:
            return fh.read(100)
    except OSError:
        return b""


def _corrupt(p: Path, exc: BaseException) -> InputError:
    return InputError(f"{p}: corrupt campaign store ({' '.join(str(exc).split())}); nothing was changed: restore it "
                      f"from a copy, or run the campaign again in another --dir")


def _connect_checked(p: Path, readonly: bool) -> sqlite3.Connection:
    """Connect only to a real, undamaged SQLite file, and read nothing else before the checks pass."""
    try:
        with open(p, "rb") as fh:
            head = fh.read(len(_SQLITE_MAGIC))
    except OSError as exc:
        raise InputError(f"{p}: cannot read the campaign store ({exc.strerror})") from None
    if head and head != _SQLITE_MAGIC:
        raise InputError(f"{p}: not a seedcal campaign store (not an SQLite file); nothing was changed")
    _check_wal(p)   # before SQLite opens the file (it would create an empty -wal)
    wal = p.with_name(p.name + "-wal")
    try:
        if readonly:
            uri = f"{p.resolve().as_uri()}?mode=ro"
            if not wal.exists() and not os.access(p.parent, os.W_OK):
                # a read-only folder: SQLite cannot make the -shm a WAL reader needs, and with no
                # -wal file (a clean close) there is nothing it could miss: read the file as is
                uri += "&immutable=1"
            conn = sqlite3.connect(uri, uri=True, isolation_level=None)
        else:
            conn = sqlite3.connect(p, isolation_level=None)
        conn.execute("SELECT name FROM sqlite_master LIMIT 1").fetchall()
        check = [r[0] for r in conn.execute("PRAGMA integrity_check(5)").fetchall()]
    except sqlite3.DatabaseError as exc:
        if readonly and not os.access(p.parent, os.W_OK) and "unable to open" in str(exc):
            raise InputError(f"{p}: cannot be read in this read-only folder ({exc}); copy the folder "
                             f"somewhere writable and read the copy") from None
        raise _corrupt(p, exc) from None
    if check != ["ok"]:
        conn.close()
        raise InputError(f"{p}: corrupt campaign store (integrity check: {' '.join(check[0].split())}); nothing "
                         f"was changed: restore it from a copy, or run the campaign again in another --dir")
    return conn


def _has_tables(conn: sqlite3.Connection) -> bool:
    return bool(conn.execute("SELECT COUNT(*) FROM sqlite_master WHERE type = 'table'").fetchone()[0])


def _columns(conn: sqlite3.Connection, p: Path) -> list[str]:
    try:
        return [r[1] for r in conn.execute("PRAGMA table_info(runs)")]
    except sqlite3.DatabaseError as exc:
        raise _corrupt(p, exc) from None


def _read_meta(conn: sqlite3.Connection, p: Path) -> dict:
    try:
        names = {r[0] for r in conn.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
        if not {"meta", "runs"} <= names:
            raise InputError(f"{p}: not a seedcal campaign store (an SQLite file without its tables); nothing was changed")
        meta = dict(conn.execute("SELECT key, value FROM meta").fetchall())
        cols = [r[1] for r in conn.execute("PRAGMA table_info(runs)")]
    except sqlite3.DatabaseError as exc:
        raise _corrupt(p, exc) from None
    if meta.get("format") != FORMAT:
        raise InputError(f"{p}: not a seedcal campaign store (format {meta.get('format')!r}); nothing was changed")
    if meta.get("schema_version") not in READABLE_SCHEMAS:
        raise InputError(f"{p}: campaign store schema {meta.get('schema_version')!r} is not the supported "
                         f"{SCHEMA_VERSION}; nothing was changed")
    missing = [c for c in RUN_COLUMNS if c not in cols]
    if missing:
        raise InputError(f"{p}: corrupt campaign store (runs table lacks {missing[0]!r}); nothing was changed")
    for key, parse in _META_REQUIRED.items():
        if key not in meta:
            raise InputError(f"{p}: corrupt campaign store (meta entry {key!r} is missing); nothing was changed")
        try:
            parse(meta[key])
        except (TypeError, ValueError):
            raise InputError(f"{p}: corrupt campaign store (meta entry {key!r} = {meta[key][:40]!r} does not "
                             f"parse); nothing was changed") from None
    for key in _META_JSON:
        if meta.get(key) is not None:
            try:
                json.loads(meta[key])
            except (TypeError, ValueError):
                raise InputError(f"{p}: corrupt campaign store (meta entry {key!r} is not valid JSON); "
                                 f"nothing was changed") from None
    if meta.get("schema_version") != "1" and meta.get(META_CHECKSUM) != _meta_checksum(meta):
        raise InputError(f"{p}: its meta table does not match its checksum (the file was changed outside "
                         f"seedcal); nothing was changed: restore {STORE_NAME} from a copy, or run the campaign "
                         f"again in another --dir")
    return meta


def _set_pragmas(conn: sqlite3.Connection) -> None:
    conn.execute("PRAGMA journal_mode=WAL")
    conn.execute("PRAGMA synchronous=FULL")
    conn.execute("PRAGMA busy_timeout=10000")


# ------------------------------------------------------------------ sequential designs' resume

def recorded_design_runs(directory, design: str, label: str, settings: dict, columns: Sequence[str]):
    """The runs a sequential design (``adaptive``, ``multifidelity``) recorded in `directory`, as
    a frame of their plan rows (`columns`), or None when it holds no campaign yet.

    The store must hold that design (``meta["design"]``) started with the same `settings`
    (``meta[design]``, compared key by key as strict JSON); otherwise `InputError` names the
    first differing key (`label`: the design's name in messages, e.g. "multi-fidelity")."""
    import pandas as pd
    if not CampaignStore.exists(directory):
        return None
    with CampaignStore.open(directory) as store:
        meta, where = store.meta, store.path.parent
        if meta.get("design") != design:
            article = "an" if label[0] in "aeiou" else "a"
            raise InputError(f"{where}: holds a campaign of plan {meta.get('plan_source')!r}, not {article} "
                             f"{label} design: use another --dir")
        old = json.loads(meta.get(design) or "{}")
        for k in sorted(set(old) | set(settings), key=lambda k: (k not in settings, k)):
            if dumps(old.get(k)) != dumps(settings.get(k)):
                raise InputError(f"{where}: this {label} campaign was started with {k} = {dumps(old.get(k))[:80]}; "
                                 f"here {dumps(settings.get(k))[:80]}: resume with the same settings or use "
                                 f"another --dir")
        recorded = [{c: r["plan_row"].get(c) for c in columns} for r in store.runs()]
    return pd.DataFrame.from_records(recorded, columns=list(columns))
