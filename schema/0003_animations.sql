-- dsond cache, version 3: channel animations (scene.animations) of pose
-- presets and scenes, applied to a figure by transform requests ("pose").

CREATE TABLE animations (
    file_id        INTEGER NOT NULL REFERENCES files(file_id) ON DELETE CASCADE,
    ordinal        INTEGER NOT NULL,   -- position in scene.animations
    url            TEXT    NOT NULL,   -- the channel URI as written
    keys           TEXT    NOT NULL,   -- the keys array verbatim (validated at ingest)
    PRIMARY KEY (file_id, ordinal)
) STRICT, WITHOUT ROWID;
