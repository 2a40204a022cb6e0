-- dsond cache, version 2: where a file came from, so that rescans of the
-- content roots are incremental (size and mtime unchanged = not read again)
-- and files gone from disk can be dropped without touching uploads; and
-- references by name (the name:// scheme) beside references by id.

ALTER TABLE files ADD COLUMN origin TEXT NOT NULL DEFAULT 'upload'; -- upload | root
ALTER TABLE files ADD COLUMN host_path TEXT;        -- the file under its content root
ALTER TABLE files ADD COLUMN host_size INTEGER;     -- st_size when read
ALTER TABLE files ADD COLUMN host_mtime_ns INTEGER; -- st_mtim when read, nanoseconds

CREATE INDEX files_by_origin ON files (origin, path_key);

-- 'id': target_id is a node id; 'name': a node name, falling back to an id.
ALTER TABLE refs ADD COLUMN target_scheme TEXT NOT NULL DEFAULT 'id';
