-- Version 3: each object's deformation model (isometric, extensible, conformal, rigid) is read
-- by reconstruct, and its parameters are one JSON object beside it, so a model with other
-- parameters needs no new column. Version 2's stiffness had no unit and no reader; it is kept
-- only for extensible objects, which version 2 could not hold (the manifest refused them).
ALTER TABLE objects ADD COLUMN deformation_params TEXT NOT NULL DEFAULT '{}';
UPDATE objects SET deformation_params = json_object('stiffness', stiffness)
  WHERE deformation = 'extensible' AND stiffness IS NOT NULL;
ALTER TABLE objects DROP COLUMN stiffness;
PRAGMA user_version = 3;
