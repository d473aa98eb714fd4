"""append function: on PostgreSQL one append is one call, so a transaction costs one round trip and a commit.

Revision ID: 0006_append_function
Revises: 0005_checkpoints
Create Date: 2026-12-24

`amrorch_append` does on the server what `SqlEventStore._write` does on SQLite, in the
same order and under the same advisory write lock: the fence, the command id, each
stream's end and expected version, positions as max(position)+1, the rows, the
stream ends, the notification. It writes nothing unless every check passes, and
answers rows the store turns into the same results and errors (`postgres.py`).
Each statement of a VOLATILE function takes its own snapshot, so the reads after
the lock see every append committed before it was granted. SQLite has no such
functions: there the revision does nothing.
"""

from __future__ import annotations

from alembic import op

from orchestrator.store.base import ANY_VERSION
from orchestrator.store.postgres import WRITE_LOCK_KEY

revision = "0006_append_function"
down_revision = "0005_checkpoints"
branch_labels = None
depends_on = None

_FUNCTION = f"""
CREATE OR REPLACE FUNCTION amrorch_append(
    p_lease text, p_epoch bigint, p_command text,
    p_streams text[], p_expected bigint[],
    p_row_streams int[], p_row_offsets int[],
    p_types text[], p_schemas int[], p_payloads text[], p_metas text[], p_sim_times float8[], p_ends boolean[],
    p_recorded_at float8, p_channel text
) RETURNS TABLE (outcome text, stream text, num bigint, txt text)
LANGUAGE plpgsql VOLATILE AS $$
#variable_conflict use_column
DECLARE
    held_holder text;
    held_epoch bigint;
    actual bigint;
    ended_by text;
    ended_at bigint;
    first_position bigint;
    bases bigint[] := '{{}}';
BEGIN
    PERFORM pg_advisory_xact_lock({WRITE_LOCK_KEY});
    IF p_lease IS NOT NULL THEN
        -- FOR SHARE: a takeover holding the row FOR UPDATE makes this wait for its commit.
        SELECT l.holder, l.epoch INTO held_holder, held_epoch FROM leases l WHERE l.name = p_lease FOR SHARE;
        IF NOT FOUND THEN
            RETURN QUERY SELECT 'no_lease'::text, NULL::text, NULL::bigint, NULL::text;
            RETURN;
        END IF;
        IF held_epoch IS DISTINCT FROM p_epoch THEN
            RETURN QUERY SELECT 'fenced'::text, NULL::text, held_epoch, held_holder;
            RETURN;
        END IF;
    END IF;
    IF p_command IS NOT NULL THEN
        RETURN QUERY SELECT 'seen'::text, e.stream_id::text, e.position, NULL::text
            FROM events e WHERE e.command_id = p_command ORDER BY e.position;
        IF FOUND THEN
            RETURN;
        END IF;
    END IF;
    first_position := coalesce((SELECT max(e.position) FROM events e), 0) + 1;
    FOR i IN 1 .. coalesce(array_length(p_streams, 1), 0) LOOP
        SELECT s.event_type, s.position INTO ended_by, ended_at FROM stream_ends s WHERE s.stream_id = p_streams[i];
        IF FOUND THEN
            RETURN QUERY SELECT 'ended'::text, p_streams[i], ended_at, ended_by::text;
            RETURN;
        END IF;
        actual := coalesce((SELECT max(e.stream_version) FROM events e WHERE e.stream_id = p_streams[i]), 0);
        IF p_expected[i] <> {ANY_VERSION} AND p_expected[i] <> actual THEN
            RETURN QUERY SELECT 'conflict'::text, p_streams[i], actual, NULL::text;
            RETURN;
        END IF;
        bases := bases || actual;
    END LOOP;
    -- Row k of the append (in order) is at first_position + k - 1, version its stream's last + its offset.
    INSERT INTO events (position, stream_id, stream_version, event_type, schema_version, payload, metadata,
                        command_id, sim_time, recorded_at)
        SELECT first_position + u.k - 1, p_streams[u.si], bases[u.si] + u.off, u.typ, u.sch, u.pay::jsonb,
               u.meta::jsonb, p_command, u.sim, p_recorded_at
        FROM unnest(p_row_streams, p_row_offsets, p_types, p_schemas, p_payloads, p_metas, p_sim_times)
            WITH ORDINALITY AS u(si, off, typ, sch, pay, meta, sim, k);
    INSERT INTO stream_ends (stream_id, position, event_type)
        SELECT p_streams[u.si], first_position + u.k - 1, u.typ
        FROM unnest(p_row_streams, p_types, p_ends) WITH ORDINALITY AS u(si, typ, fin, k)
        WHERE u.fin;
    PERFORM pg_notify(p_channel, (first_position + array_length(p_types, 1) - 1)::text);
    RETURN QUERY SELECT 'ok'::text, NULL::text, first_position, NULL::text;
END
$$
"""

_DROP = (
    "DROP FUNCTION IF EXISTS amrorch_append(text, bigint, text, text[], bigint[], int[], int[], text[], int[], "
    "text[], text[], float8[], boolean[], float8, text)"
)


def upgrade() -> None:
    if op.get_bind().dialect.name == "postgresql":
        op.get_bind().exec_driver_sql(_FUNCTION)


def downgrade() -> None:
    if op.get_bind().dialect.name == "postgresql":
        op.get_bind().exec_driver_sql(_DROP)
