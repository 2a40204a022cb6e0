-- dsond cache, version 1: files, their nodes, the nodes' transform channels,
-- and every reference a node makes (parent, source), resolved or not.
-- Applied by core/cache.c inside one transaction; PRAGMA user_version = 1.
-- Paths are stored percent-decoded with a leading '/'; path_key is the path
-- lower-cased (ASCII), because DAZ content is written on case-insensitive
-- file systems. Node ids and names are case-sensitive.

CREATE TABLE files (
    file_id        INTEGER PRIMARY KEY,
    path           TEXT    NOT NULL,
    path_key       TEXT    NOT NULL UNIQUE,
    sha256         TEXT    NOT NULL,
    bytes          INTEGER NOT NULL,   -- as uploaded
    inflated_bytes INTEGER NOT NULL,   -- JSON text after gzip/zlib
    encoding       TEXT    NOT NULL,   -- plain | gzip | zlib
    file_version   TEXT,
    asset_id       TEXT,               -- asset_info.id as written
    asset_type     TEXT,               -- asset_info.type as written
    node_count     INTEGER NOT NULL,
    generation     INTEGER NOT NULL,   -- 1 when created, +1 on each replace
    ingested_at    TEXT    NOT NULL    -- RFC 3339, UTC
) STRICT;

CREATE TABLE nodes (
    file_id        INTEGER NOT NULL REFERENCES files(file_id) ON DELETE CASCADE,
    node_id        TEXT    NOT NULL,
    ordinal        INTEGER NOT NULL,   -- position in node_library
    name           TEXT    NOT NULL,   -- falls back to node_id
    type           TEXT    NOT NULL,   -- node | bone | figure | camera | light | ...
    label          TEXT,
    source         TEXT,               -- URI as written
    parent         TEXT,               -- URI as written
    rotation_order TEXT    NOT NULL,
    inherits_scale INTEGER,            -- NULL when the file does not say
    extra          TEXT,               -- the node's other members, verbatim JSON
    PRIMARY KEY (file_id, node_id)
) STRICT, WITHOUT ROWID;

CREATE INDEX nodes_by_name ON nodes (file_id, name);
CREATE INDEX nodes_by_ordinal ON nodes (file_id, ordinal);

-- One row per channel present in the file; absent channels take their default.
CREATE TABLE channels (
    file_id        INTEGER NOT NULL,
    node_id        TEXT    NOT NULL,
    property       TEXT    NOT NULL,   -- center_point | end_point | orientation | rotation |
                                       -- translation | scale | general_scale
    axis           TEXT    NOT NULL,   -- x | y | z | general
    value          REAL,
    current_value  REAL,
    min            REAL,
    max            REAL,
    clamped        INTEGER NOT NULL,
    locked         INTEGER NOT NULL,
    raw            TEXT    NOT NULL,   -- the channel object verbatim
    PRIMARY KEY (file_id, node_id, property, axis),
    FOREIGN KEY (file_id, node_id) REFERENCES nodes(file_id, node_id) ON DELETE CASCADE
) STRICT, WITHOUT ROWID;

-- References are resolved by key at query time, so a file that arrives later
-- resolves every reference to it without touching the files that point to it.
CREATE TABLE refs (
    file_id        INTEGER NOT NULL,
    node_id        TEXT    NOT NULL,   -- the referencing node
    field          TEXT    NOT NULL,   -- parent | source
    target         TEXT    NOT NULL,   -- URI as written
    target_path    TEXT    NOT NULL,   -- decoded, normalised path of the target file
    target_key     TEXT    NOT NULL,   -- its path_key
    target_id      TEXT    NOT NULL,   -- decoded node id in that file
    PRIMARY KEY (file_id, node_id, field),
    FOREIGN KEY (file_id, node_id) REFERENCES nodes(file_id, node_id) ON DELETE CASCADE
) STRICT, WITHOUT ROWID;

CREATE INDEX refs_by_target ON refs (target_key, target_id, field);
