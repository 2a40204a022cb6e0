-- dsond cache, version 5: modifier definitions (modifier_library: morph
-- dials, controllers, aliases) and the formulas of nodes and modifiers, so
-- that a transform query can find every formula that drives a figure
-- without reading the files again.

-- How many of each a file has, for the ingest answer and file metadata.
ALTER TABLE files ADD COLUMN modifier_count INTEGER NOT NULL DEFAULT 0;
ALTER TABLE files ADD COLUMN formula_count INTEGER NOT NULL DEFAULT 0;

-- 1: stored by a dsond that did not read modifiers and formulas, so the
-- same bytes again are stored again rather than answered "unchanged". The
-- host size is forgotten too, so that the next scan reads such files.
ALTER TABLE files ADD COLUMN stale INTEGER NOT NULL DEFAULT 0;
UPDATE files SET stale = 1, host_size = NULL, host_mtime_ns = NULL;

-- One row per modifier_library entry. Morph deltas and skin weights are
-- counted, not kept: transforms never read them. `parent_key` is the file
-- the parent names (the modifier's own file for "#id" or no parent), so a
-- figure finds the modifiers attached to it, in any file, by its key.
CREATE TABLE modifiers (
    file_id         INTEGER NOT NULL REFERENCES files(file_id) ON DELETE CASCADE,
    modifier_id     TEXT    NOT NULL,
    ordinal         INTEGER NOT NULL,  -- position in modifier_library
    name            TEXT    NOT NULL,  -- falls back to modifier_id
    label           TEXT,
    parent          TEXT,              -- as written; NULL when absent
    parent_path     TEXT    NOT NULL,  -- decoded, normalised file the parent names
    parent_key      TEXT    NOT NULL,  -- its path_key
    parent_id       TEXT,              -- decoded id it names (a node, a geometry...); NULL when absent
    parent_scheme   TEXT    NOT NULL,  -- 'id' | 'name', as refs.target_scheme
    channel_id      TEXT,              -- channel.id; NULL when there is no channel
    type            TEXT    NOT NULL,  -- float | int | bool | alias | as written
    value           REAL,              -- bool channels: 1 or 0
    current_value   REAL,
    min             REAL,
    max             REAL,
    clamped         INTEGER NOT NULL,
    locked          INTEGER NOT NULL,
    target_channel  TEXT,              -- an alias's target as written
    target_node     TEXT,              -- ... parsed: NODE, decoded, NULL when absent
    target_path     TEXT,              -- normalised decoded file path
    target_key      TEXT,              -- its path_key
    target_asset    TEXT,              -- decoded ASSET id
    target_slot     INTEGER,           -- dson_slot, or -1 value, -2 another property
    target_property TEXT,              -- the property as written when target_slot is -2
    region          TEXT,
    group_path      TEXT,              -- `group`, a '/' path for the UI
    delta_count     INTEGER NOT NULL,  -- morph.deltas.count (or its values' length)
    skin_count      INTEGER NOT NULL,  -- skin.joints' length
    formula_count   INTEGER NOT NULL,  -- its formulas array's length
    PRIMARY KEY (file_id, modifier_id)
) STRICT, WITHOUT ROWID;

CREATE INDEX modifiers_by_parent ON modifiers (parent_key);
CREATE INDEX modifiers_by_ordinal ON modifiers (file_id, ordinal);

-- One row per formula of a node or a modifier, in file order (node_library
-- first). `program` is formula_encode's compact form of the checked
-- formula, decoded at query time instead of parsing the JSON again;
-- `operations` is the array as written, for the API. Outputs are found by
-- the file they name (output_key), in whichever file the formula is.
CREATE TABLE formulas (
    file_id         INTEGER NOT NULL REFERENCES files(file_id) ON DELETE CASCADE,
    ordinal         INTEGER NOT NULL,  -- position among the file's formulas
    owner_kind      TEXT    NOT NULL,  -- node | modifier
    owner_id        TEXT    NOT NULL,  -- the node or modifier it is written in
    output          TEXT    NOT NULL,  -- as written
    output_key      TEXT    NOT NULL,  -- path_key of the file the output names
    output_asset    TEXT    NOT NULL,  -- decoded asset id there
    output_slot     INTEGER NOT NULL,  -- dson_slot, or -1 value, -2 another property
    stage           TEXT    NOT NULL,  -- sum | mult
    operations      TEXT    NOT NULL,  -- the operations array verbatim (compact JSON)
    program         BLOB    NOT NULL,  -- formula_encode
    PRIMARY KEY (file_id, ordinal)
) STRICT, WITHOUT ROWID;

CREATE INDEX formulas_by_output ON formulas (output_key);
CREATE INDEX formulas_by_owner ON formulas (file_id, owner_kind, owner_id);
