"""The storage layer: every SQL statement of the coordinator, SQLAlchemy Core.

The caller owns the connection: every function takes a ``Connection`` that is inside a
transaction (``with engine.begin() as conn``). Status values are the ``StrEnum``s of
``common.statuses``. Results are recorded idempotently by job id: a job leaves
``queued``/``leased`` exactly once (conditional UPDATE) and a solution row is
``INSERT ... ON CONFLICT (job_id) DO NOTHING``.

One module per table group: ``run_rows``, ``job_rows`` (and ``JobRow``), ``tree_rows``
(nodes, solutions, simulations), ``retries`` (the queries of the retry rules),
``audit_rows``, ``worker_rows``, ``cache`` (``result_cache``), ``lease`` (the
coordinator's lease row), ``reads`` (what readers ask), ``query`` (``locoman query``);
``schema``, ``db`` (engines), ``codec`` and ``columns`` (results <-> columns),
``conflict`` (idempotent inserts). The names below are the ones the rest of the
coordinator uses (tables as in ``schema``, but for ``lease``, the module).
"""

from __future__ import annotations

from locoman.coordinator.store.conflict import insert_ignore
from locoman.coordinator.store.db import (
    DEFAULT_DB,
    create_schema,
    db_url,
    make_engine,
    open_reader,
    open_store,
)
from locoman.coordinator.store.job_rows import (
    ACTIVE,
    JobRow,
    active_jobs,
    fail_jobs,
    finish_job,
    get_job,
    insert_job,
    lease_job,
    requeue_all_leased,
    requeue_job,
    set_job_child,
)
from locoman.coordinator.store.run_rows import fail_run, get_run, insert_run, run_ids, update_run
from locoman.coordinator.store.schema import (
    RUN_STATUSES,
    SCHEMA_VERSION,
    ColumnInfo,
    describe_schema,
    jobs,
    metadata,
    nodes,
    result_cache,
    runs,
    simulations,
    solutions,
    workers,
)
from locoman.coordinator.store.tree_rows import (
    backpropagate,
    get_solution,
    insert_node,
    insert_simulation,
    insert_solution,
    mark_exhausted,
    run_nodes,
    update_node,
    write_child,
)

__all__ = [
    "ACTIVE",
    "DEFAULT_DB",
    "RUN_STATUSES",
    "SCHEMA_VERSION",
    "ColumnInfo",
    "JobRow",
    "active_jobs",
    "backpropagate",
    "create_schema",
    "db_url",
    "describe_schema",
    "fail_jobs",
    "fail_run",
    "finish_job",
    "get_job",
    "get_run",
    "get_solution",
    "insert_ignore",
    "insert_job",
    "insert_node",
    "insert_run",
    "insert_simulation",
    "insert_solution",
    "jobs",
    "lease_job",
    "make_engine",
    "mark_exhausted",
    "metadata",
    "nodes",
    "open_reader",
    "open_store",
    "requeue_all_leased",
    "requeue_job",
    "result_cache",
    "run_ids",
    "run_nodes",
    "runs",
    "set_job_child",
    "simulations",
    "solutions",
    "update_node",
    "update_run",
    "workers",
    "write_child",
]
