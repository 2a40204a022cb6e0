-- dsond cache, version 8: one index fewer to write per node. A node found
-- by name in its file (file_id = ? AND name = ?) is found as well through
-- nodes_search_name (name, file_id, ordinal), which version 6 added for
-- the search; nodes_by_name was a second copy of the same entries, and
-- each node an ingest stores cost one more B-tree insert for it.
DROP INDEX IF EXISTS nodes_by_name;
