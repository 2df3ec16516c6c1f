-- flarerig catalogue, version 8: multi-view sequences (issue #15 part 2). A sequence is a session (same
-- event log) of V views of one static scene; between views the camera moves by `step_mm`, by the
-- operator or on a slider. Every take of a view is a capture of kind 'view' with its view index, take,
-- slider position and sharpness; a blurred take is kept as 'rejected' and the view is shot again.

-- capture.kind gains 'view'. SQLite cannot alter a CHECK; widening one does not change a stored row, so
-- the table's SQL text is rewritten in place (https://sqlite.org/lang_altertable.html#otheralter) and
-- the schema reloaded, inside this migration's transaction.
PRAGMA writable_schema = ON;
UPDATE sqlite_schema
   SET sql = replace(sql, 'CHECK (kind IN (''gt'', ''flare'', ''dark'', ''psf''))', 'CHECK (kind IN (''gt'', ''flare'', ''dark'', ''psf'', ''view''))')
 WHERE type = 'table' AND name = 'capture';
PRAGMA writable_schema = RESET;

CREATE TABLE view_sequence (
  id                   INTEGER PRIMARY KEY,
  session_id           INTEGER NOT NULL UNIQUE REFERENCES session(id),
  scene_id             INTEGER NOT NULL REFERENCES scene(id),
  views                INTEGER NOT NULL CHECK (views >= 3),
  step_mm              REAL NOT NULL,
  slider               TEXT NOT NULL DEFAULT '',  -- '' the operator moves the camera; 'sim', 'grbl:PORT'
  reference_capture_id INTEGER REFERENCES capture(id),  -- the first view's accepted take
  plan_json            TEXT NOT NULL,
  state                TEXT NOT NULL CHECK (state IN ('running', 'awaiting_operator', 'paused', 'suspended', 'done', 'aborted')),
  cursor_json          TEXT NOT NULL DEFAULT '{}',
  updated_at           TEXT NOT NULL
);

CREATE TABLE view_capture (
  capture_id   INTEGER PRIMARY KEY REFERENCES capture(id),
  sequence_id  INTEGER NOT NULL REFERENCES view_sequence(id),
  view_idx     INTEGER NOT NULL CHECK (view_idx >= 0),
  take         INTEGER NOT NULL CHECK (take >= 0),
  slider_mm    REAL,                -- NULL: the operator moved the camera (nominally view_idx * step_mm)
  sharpness    REAL NOT NULL CHECK (sharpness >= 0),  -- variance of the Laplacian of the luminance
  accepted     INTEGER NOT NULL CHECK (accepted IN (0, 1)),
  UNIQUE (sequence_id, view_idx, take)
);
CREATE UNIQUE INDEX view_capture_accepted ON view_capture(sequence_id, view_idx) WHERE accepted = 1;

CREATE TRIGGER view_capture_kind BEFORE INSERT ON view_capture
WHEN (SELECT kind FROM capture WHERE id = NEW.capture_id) IS NOT 'view'
BEGIN
  SELECT RAISE(ABORT, 'a view_capture row is a capture of kind view');
END;
