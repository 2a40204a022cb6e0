-- dsond cache, version 3: channel animations (scene.animations) of pose
-- presets and scenes, applied to a figure by transform requests ("pose").

CREATE TABLE animations (
    file_id        INTEGER NOT NULL REFERENCES files(file_id) ON DELETE CASCADE,
    ordinal        INTEGER NOT NULL,   -- position in scene.animations
    url            TEXT    NOT NULL,   -- the channel URI as written
    keys           TEXT    NOT NULL,   -- the keys array verbatim (validated at ingest)
    PRIMARY KEY (file_id, ordinal)
) STRICT, WITHOUT ROWID;

-- Scene node instances (scene.nodes): keyed by (file, instance id), which is
-- a namespace apart from the definitions' ids and from names. `url` names
-- the definition, in this or another file; overrides are kept normalised
-- (channels as {"rotation": {"x": {...}}, ...}) and merged at query time.
CREATE TABLE instances (
    file_id         INTEGER NOT NULL REFERENCES files(file_id) ON DELETE CASCADE,
    instance_id     TEXT    NOT NULL,
    ordinal         INTEGER NOT NULL,  -- position in scene.nodes
    name            TEXT,
    label           TEXT,
    url             TEXT    NOT NULL,  -- the definition URI as written
    url_path        TEXT,              -- its decoded, normalised file path (NULL: unusable URI)
    url_key         TEXT,
    url_id          TEXT,
    parent          TEXT,              -- as written
    parent_id       TEXT,              -- decoded instance id in this scene
    parent_in_place INTEGER NOT NULL,
    conform_target  TEXT,              -- as written
    rotation_order  TEXT,              -- overrides; NULL when not overridden
    inherits_scale  INTEGER,
    preview         TEXT,              -- the stand-in data verbatim
    channels        TEXT,              -- normalised channel overrides, JSON
    PRIMARY KEY (file_id, instance_id)
) STRICT, WITHOUT ROWID;

CREATE INDEX instances_by_url ON instances (url_key, url_id);

-- Modifier instances (scene.modifiers: morph dials, controllers) with their
-- channel values, kept for formula evaluation.
CREATE TABLE modifier_instances (
    file_id         INTEGER NOT NULL REFERENCES files(file_id) ON DELETE CASCADE,
    instance_id     TEXT    NOT NULL,
    ordinal         INTEGER NOT NULL,
    url             TEXT,              -- the modifier definition, as written
    parent          TEXT,              -- the node or geometry it acts on, as written
    value           REAL,              -- channel current_value, else value; NULL when none
    raw             TEXT    NOT NULL,  -- the whole instance verbatim
    PRIMARY KEY (file_id, instance_id)
) STRICT, WITHOUT ROWID;
