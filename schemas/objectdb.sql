-- defrecon object database, schema version 3 (PRAGMA user_version).
-- Blobs are little-endian arrays; their element layout is given beside each column.
-- A later version adds schemas/migrations/NNN_to_MMM.sql and raises user_version; the
-- library applies migrations in order, each in one transaction.

PRAGMA user_version = 3;

CREATE TABLE objects (
  id          INTEGER PRIMARY KEY,
  name        TEXT NOT NULL UNIQUE,
  kind        TEXT NOT NULL CHECK (kind IN ('developable', 'non-developable')),
  material    TEXT NOT NULL DEFAULT '',
  deformation TEXT NOT NULL DEFAULT 'isometric',  -- isometric | extensible | conformal | rigid
  deformation_params TEXT NOT NULL DEFAULT '{}',  -- JSON: the model's parameters (stiffness)
  width_mm    REAL,            -- developable: flattened size
  height_mm   REAL,
  extent_mm   REAL,            -- non-developable: longest side of the oriented bounding box
  notes       TEXT NOT NULL DEFAULT '',
  manifest    TEXT NOT NULL,   -- object.json as ingested
  created_at  TEXT NOT NULL    -- ISO 8601, UTC
);

-- The last object id handed out: ids are never reused, so an object removed or replaced and
-- a new one never share one (index files are stamped with the indexed ids).
CREATE TABLE object_id_sequence (
  id      INTEGER PRIMARY KEY CHECK (id = 1),
  last_id INTEGER NOT NULL
);
INSERT INTO object_id_sequence (id, last_id) VALUES (1, 0);

-- The files an object was built from, so a rebuild can tell changed contents from a touch.
CREATE TABLE source_files (
  object_id INTEGER NOT NULL REFERENCES objects(id) ON DELETE CASCADE,
  path      TEXT NOT NULL,
  sha256    TEXT NOT NULL,
  PRIMARY KEY (object_id, path)
);

-- Appearance descriptors and where each feature sits on the template.
CREATE TABLE features (
  object_id   INTEGER PRIMARY KEY REFERENCES objects(id) ON DELETE CASCADE,
  count       INTEGER NOT NULL,
  keypoints   BLOB NOT NULL,   -- float32[4]: u, v (parameterization P), scale, orientation
  descriptors BLOB NOT NULL,   -- uint8[128]: RootSIFT
  points      BLOB NOT NULL,   -- float32[3]: position on the template T, millimetres
  faces       BLOB NOT NULL,   -- int32: mesh face holding the feature
  barycentric BLOB NOT NULL    -- float32[3]: barycentric coordinates in that face
);

-- Template mesh T with its parameterization P (same vertices and faces).
CREATE TABLE meshes (
  object_id    INTEGER PRIMARY KEY REFERENCES objects(id) ON DELETE CASCADE,
  num_vertices INTEGER NOT NULL,
  num_faces    INTEGER NOT NULL,
  vertices     BLOB NOT NULL,  -- float32[3]: T, millimetres
  uv           BLOB NOT NULL,  -- float32[2]: P
  faces        BLOB NOT NULL,  -- int32[3]
  face_metric  BLOB            -- float32[3] per face: G = [g11 g12; g12 g22] of P -> T; NULL: G = I
);

-- The object's picture in parameterization space (rectified sheet), for textured export.
CREATE TABLE textures (
  object_id INTEGER PRIMARY KEY REFERENCES objects(id) ON DELETE CASCADE,
  format    TEXT NOT NULL,     -- 'png' or 'jpg'
  width     INTEGER NOT NULL,
  height    INTEGER NOT NULL,
  px_per_mm REAL NOT NULL,     -- texture pixels per parameterization unit
  data      BLOB NOT NULL
);

-- Recognition index written by index-vocab: the tree, and each object's visual words.
-- Node weights (idf) are derived from object_words, so adding or removing an object needs
-- no retraining.
CREATE TABLE vocab_tree (
  id             INTEGER PRIMARY KEY CHECK (id = 1),
  format_version INTEGER NOT NULL,
  params         TEXT NOT NULL,   -- JSON: branching, depth, seed, training size
  created_at     TEXT NOT NULL,
  -- char[8] "DRVOCAB\0" | int32 branching, depth, num_nodes | num_nodes x int32[3] (parent,
  -- first_child, num_children; breadth-first, children consecutive) | num_nodes x float32[128]
  -- centres (lib/recognition/vocab_tree.h)
  data           BLOB NOT NULL
);

CREATE TABLE object_words (
  object_id      INTEGER PRIMARY KEY REFERENCES objects(id) ON DELETE CASCADE,
  format_version INTEGER NOT NULL,
  -- format_version 2: uint32 n | n x int32 leaf node id, one per descriptor in descriptor
  -- order (version 1 held word counts); lib/recognition/inverted_index.h. index-vocab derives
  -- the recognition index file <database>.rindex from these rows and the descriptors.
  data           BLOB NOT NULL
);
