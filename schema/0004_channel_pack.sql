-- dsond cache, version 4: each node's 19 transform channels packed in one
-- column, so that evaluating a hierarchy reads one row per node instead of
-- one per channel (the channels table keeps every channel verbatim for
-- GET /v1/nodes). NULL for rows written before this version: those are read
-- from the channels table.
ALTER TABLE nodes ADD COLUMN channel_pack BLOB;
