-- dsond cache, version 6: finding nodes without knowing where they are.
-- GET /v1/nodes?name=&label=&type=&file= searches every file's definitions
-- (node_library) and scene instances (scene.nodes); GET /v1/files?type=
-- &since= filters files. Each search walks one of these indexes from its
-- first match, in the index's order, so a page costs its rows and not the
-- cache's size; the trailing (file_id, ordinal) make the order total, which
-- is what the keyset cursors continue from.

-- An instance's type is what its scene says it is (preview.type, as DAZ
-- Studio writes for every instance): a search by type needs it in a column,
-- and the definition it names may not be in the cache.
ALTER TABLE instances ADD COLUMN type TEXT;
UPDATE instances SET type = json_extract(preview, '$.type')
    WHERE preview IS NOT NULL AND json_valid(preview)
      AND json_type(preview, '$.type') = 'text';

-- Names and types match exactly (BINARY); labels are for people and match
-- ASCII case-insensitively, as content paths do.
CREATE INDEX nodes_search_name ON nodes (name, file_id, ordinal);
CREATE INDEX nodes_search_label ON nodes (label COLLATE NOCASE, file_id, ordinal);
CREATE INDEX nodes_search_type ON nodes (type, file_id, ordinal);
CREATE INDEX instances_search_name ON instances (name, file_id, ordinal);
CREATE INDEX instances_search_label ON instances (label COLLATE NOCASE, file_id, ordinal);
CREATE INDEX instances_search_type ON instances (type, file_id, ordinal);
-- A scene's instances in file order (listing a scene, searching by file).
CREATE INDEX instances_by_ordinal ON instances (file_id, ordinal);

-- Files by asset_info.type and by when they were last written.
CREATE INDEX files_by_type ON files (asset_type, path_key);
CREATE INDEX files_by_ingested ON files (ingested_at);
