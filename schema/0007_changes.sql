-- dsond cache, version 7: the change feed (GET /v1/changes) and the
-- cache's identity, so that read replicas can follow a writer.

-- One row per committed change of a file: 'ingest' (a new file), 'replace'
-- (new bytes at a path already there) or 'delete'. Written in the same
-- transaction as the change itself, so the feed never shows a change that
-- did not happen nor misses one that did. AUTOINCREMENT: a sequence number
-- is never used twice, even after the oldest rows are pruned (the feed
-- keeps --max-change-log entries).
CREATE TABLE changes (
    seq            INTEGER PRIMARY KEY AUTOINCREMENT,
    kind           TEXT    NOT NULL,   -- ingest | replace | delete
    path           TEXT    NOT NULL,   -- the file's content path
    sha256         TEXT    NOT NULL,   -- of the version stored (deleted, for a delete)
    generation     INTEGER NOT NULL,   -- files.generation of that version
    at             TEXT    NOT NULL    -- RFC 3339, UTC
) STRICT;

-- The files already in the cache are where a follower starts from: one
-- 'ingest' each, in the order they were stored.
INSERT INTO changes (kind, path, sha256, generation, at)
    SELECT 'ingest', path, sha256, generation, ingested_at FROM files
    ORDER BY ingested_at, file_id;

-- Facts about the cache itself. cache_id is random, made once: a replica
-- that sees another id behind the same URL knows the writer's cache was
-- rebuilt (its sequence numbers start again) and starts over from a
-- snapshot. A snapshot is a copy, so it keeps the id.
CREATE TABLE cache_meta (
    key            TEXT    PRIMARY KEY,
    value          TEXT    NOT NULL
) STRICT, WITHOUT ROWID;

INSERT INTO cache_meta (key, value) VALUES ('cache_id', lower(hex(randomblob(16))));
