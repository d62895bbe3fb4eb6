-- Version 2: object ids are never reused. SQLite gives a new row max(id) + 1, so removing or
-- replacing the newest object handed its id to the next one, and the recognition index file,
-- stamped with the indexed ids, could not tell the new object from the old (a stale index
-- read as current). The last id handed out is kept here instead.
CREATE TABLE object_id_sequence (
  id      INTEGER PRIMARY KEY CHECK (id = 1),
  last_id INTEGER NOT NULL
);
INSERT INTO object_id_sequence (id, last_id) SELECT 1, coalesce(max(id), 0) FROM objects;
PRAGMA user_version = 2;
