-- flarerig catalogue, version 2: where an operator-guided session stands, so the daemon resumes exactly
-- there after a crash. Written in the same transaction as the shot that advances it.

CREATE TABLE session_progress (
  session_id   INTEGER PRIMARY KEY REFERENCES session(id),
  state        TEXT NOT NULL CHECK (state IN ('running', 'awaiting_operator', 'paused', 'suspended', 'done', 'aborted')),
  cursor_json  TEXT NOT NULL,
  updated_at   TEXT NOT NULL
);

-- Retakes and re-shot GTs need more than one capture per (scene, kind, seq): `take` counts them.
ALTER TABLE capture ADD COLUMN take INTEGER NOT NULL DEFAULT 1 CHECK (take >= 1);
