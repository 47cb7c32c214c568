"""One coordinator per database: the ``lease`` row, its heartbeat, its takeover.

A coordinator (``locoman coordinator``, or the embedded one of ``locoman run``) takes
the lease before it changes anything: the row ``lease.id = 1`` names it (a random
holder id, host, pid, what it is for, its endpoint and cluster) and it writes
``heartbeat_at`` every ``heartbeat_s`` (``stale_after_s / 5``, at most 2 s). Another
coordinator on the same database refuses to start while the heartbeat is younger than
the holder's own ``stale_after_s`` (default 15 s) and names the holder; after that it
takes the lease over and logs whose it was. A holder of this host whose process no
longer runs (killed, crashed: the row names its host and pid) is not waited for: its
lease is taken over at once. A holder on another host cannot be checked, so its lease
is waited out. A clean stop releases the lease
(``released_at``), so the next coordinator starts at once.

Every write transaction of a coordinator first checks (``Lease.check``, the fence)
that the row still names it, inside the same ``BEGIN IMMEDIATE`` transaction: a
coordinator that was frozen past its timeout and lost the lease cannot write one more
row; it stops with ``LeaseError``. The check is one prepared statement
(``coordinator.store.prepared``) reading the holder and ``released_at``, and the
holder's transactions run on one connection it keeps (``Lease.begin``; closed by
``release`` or ``close``), so the fence costs a few tens of µs per transaction. All
times are the database host's wall clock.
"""

from __future__ import annotations

import json
import logging
import os
import time
import uuid
from contextlib import contextmanager
from dataclasses import dataclass, field

from sqlalchemy import Connection, Engine, insert, select, update

from locoman.common.errors import LeaseError
from locoman.common.hostpid import holder_gone, this_host
from locoman.coordinator.store.prepared import Prepared
from locoman.coordinator.store.schema import lease

log = logging.getLogger("locoman.lease")

DEFAULT_STALE_AFTER_S = 15.0
STALE_AFTER_RANGE = (1.0, 3600.0)
MAX_HEARTBEAT_S = 2.0


def describe(row: dict, now: float | None = None) -> str:
    """``coordinator 3f2a9c1b0d4e (host h, pid 123, locoman coordinator, heartbeat 0.4 s ago)``."""
    age = (now or time.time()) - row["heartbeat_at"]
    where = f", {row['listen']}" if row.get("listen") else ""
    return (
        f"coordinator {row['holder']} (host {row['host']}, pid {row['pid']}, "
        f"{row['purpose']}{where}, heartbeat {age:.1f} s ago)"
    )


_HOLDER = Prepared(select(lease.c.holder, lease.c.released_at).where(lease.c.id == 1))


def read(conn: Connection) -> dict | None:
    """The lease row (held or released), or None on a database nobody coordinated yet."""
    row = conn.execute(select(lease).where(lease.c.id == 1)).mappings().first()
    return dict(row) if row is not None else None


def dead_here(row: dict) -> bool:
    """Whether the row's holder is a process of this host that no longer runs."""
    return holder_gone(row.get("host"), row.get("pid"))


def is_live(row: dict | None, now: float | None = None) -> bool:
    """Held (not released), heartbeating within its holder's ``stale_after_s``, and not
    a process of this host that no longer runs."""
    if row is None or row["released_at"] is not None:
        return False
    if (now or time.time()) - row["heartbeat_at"] > row["stale_after_s"]:
        return False
    return not dead_here(row)


@dataclass
class Lease:
    """The lease this process holds; ``heartbeat`` it, ``check`` it in every write."""

    engine: Engine
    holder: str
    stale_after_s: float
    purpose: str
    last_heartbeat: float = 0.0
    counters: dict = field(default_factory=dict)
    _conn: Connection | None = field(default=None, repr=False)

    @property
    def heartbeat_s(self) -> float:
        return min(MAX_HEARTBEAT_S, self.stale_after_s / 5.0)

    def check(self, conn: Connection) -> None:
        """The fence: raise ``LeaseError`` unless the row still names this holder."""
        held = _HOLDER.run(conn).first()
        if held is not None and held[0] == self.holder and held[1] is None:
            return
        row = read(conn)
        other = describe(row) if row is not None else "nobody"
        raise LeaseError(f"lost the database lease (now held by {other}); stopping")

    @contextmanager
    def begin(self):
        """A transaction on the holder's connection with the fence checked first (use for
        every write); after an error the connection is closed (the next one is new)."""
        if self._conn is None:
            self._conn = self.engine.connect()
        try:
            with self._conn.begin():
                self.check(self._conn)
                yield self._conn
        except BaseException:
            self.close()
            raise

    def close(self) -> None:
        """Close the holder's connection (``begin`` opens a new one if called again)."""
        conn, self._conn = self._conn, None
        if conn is not None:
            conn.close()

    def heartbeat(self, counters: dict | None = None, force: bool = False) -> bool:
        """Write the heartbeat (and the counters) if one is due; ``LeaseError`` if lost."""
        now = time.time()
        if not force and now - self.last_heartbeat < self.heartbeat_s:
            return False
        values: dict = {"heartbeat_at": now}
        if counters is not None:
            values["counters"] = json.dumps(dict(sorted(counters.items())))
        with self.engine.begin() as conn:
            res = conn.execute(
                update(lease)
                .where(
                    lease.c.id == 1, lease.c.holder == self.holder, lease.c.released_at.is_(None)
                )
                .values(**values)
            )
            if res.rowcount != 1:
                self.check(conn)
        self.last_heartbeat = now
        return True

    def release(self, counters: dict | None = None) -> None:
        """A clean stop: the next coordinator may start at once."""
        values: dict = {"released_at": time.time()}
        if counters is not None:
            values["counters"] = json.dumps(dict(sorted(counters.items())))
        self.close()
        with self.engine.begin() as conn:
            conn.execute(
                update(lease).where(lease.c.id == 1, lease.c.holder == self.holder).values(**values)
            )


def acquire(
    engine: Engine,
    purpose: str,
    stale_after_s: float = DEFAULT_STALE_AFTER_S,
    listen: str | None = None,
    cluster: str | None = None,
) -> Lease:
    """Take the lease, or take over a stale one; ``LeaseError`` naming a live holder."""
    holder = uuid.uuid4().hex[:12]
    now = time.time()
    values = dict(
        holder=holder,
        host=this_host(),
        pid=os.getpid(),
        purpose=purpose,
        listen=listen,
        cluster=cluster,
        stale_after_s=float(stale_after_s),
        started_at=now,
        heartbeat_at=now,
        released_at=None,
        counters="{}",
    )
    with engine.begin() as conn:
        row = read(conn)
        if row is None:
            conn.execute(insert(lease).values(id=1, **values))
        else:
            if is_live(row, now):
                raise LeaseError(
                    f"the database is in use by {describe(row, now)}; stop it first, or wait "
                    f"{row['stale_after_s']:.0f} s after it died for its lease to go stale"
                )
            if row["released_at"] is None and dead_here(row):
                log.warning(
                    "took over the lease of %s: pid %s no longer runs on this host",
                    describe(row, now),
                    row["pid"],
                )
            elif row["released_at"] is None:
                log.warning("took over the stale lease of %s", describe(row, now))
            conn.execute(update(lease).where(lease.c.id == 1).values(**values))
    return Lease(engine, holder, float(stale_after_s), purpose, last_heartbeat=now)
