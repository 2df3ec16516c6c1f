-- flarerig catalogue, version 1: rig, sessions, scenes, degradations, captures, pairs, event log.
-- Append-only: never edit a released migration, add NNNN_name.sql instead.

CREATE TABLE rig (
  id          INTEGER PRIMARY KEY,
  name        TEXT NOT NULL UNIQUE,
  notes       TEXT NOT NULL DEFAULT ''
);

CREATE TABLE camera (
  id          INTEGER PRIMARY KEY,
  model       TEXT NOT NULL,
  serial      TEXT NOT NULL,
  UNIQUE (model, serial)
);

CREATE TABLE lens (
  id          INTEGER PRIMARY KEY,
  model       TEXT NOT NULL,
  serial      TEXT NOT NULL DEFAULT '',
  UNIQUE (model, serial)
);

CREATE TABLE session (
  id           INTEGER PRIMARY KEY,
  rig_id       INTEGER REFERENCES rig(id),
  camera_id    INTEGER REFERENCES camera(id),
  lens_id      INTEGER REFERENCES lens(id),
  operator     TEXT NOT NULL CHECK (length(operator) > 0),
  notes        TEXT NOT NULL DEFAULT '',
  plan_json    TEXT NOT NULL DEFAULT '{}',
  status       TEXT NOT NULL DEFAULT 'open' CHECK (status IN ('open', 'done', 'aborted')),
  abort_reason TEXT,
  started_at   TEXT NOT NULL,
  ended_at     TEXT
);

CREATE TABLE scene (
  id           INTEGER PRIMARY KEY,
  session_id   INTEGER NOT NULL REFERENCES session(id),
  idx          INTEGER NOT NULL CHECK (idx >= 0),
  description  TEXT NOT NULL DEFAULT '',
  UNIQUE (session_id, idx)
);

CREATE TABLE degradation (
  id           INTEGER PRIMARY KEY,
  scene_id     INTEGER NOT NULL REFERENCES scene(id),
  idx          INTEGER NOT NULL CHECK (idx >= 0),
  kind         TEXT NOT NULL CHECK (kind IN ('oil', 'dust', 'fingerprint', 'scratch', 'other')),
  description  TEXT NOT NULL DEFAULT '',
  applied_at   TEXT NOT NULL,
  UNIQUE (scene_id, idx)
);

CREATE TABLE capture (
  id              INTEGER PRIMARY KEY,
  scene_id        INTEGER REFERENCES scene(id),
  degradation_id  INTEGER REFERENCES degradation(id),
  kind            TEXT NOT NULL CHECK (kind IN ('gt', 'flare', 'dark', 'psf')),
  seq             INTEGER NOT NULL DEFAULT 0,
  path            TEXT NOT NULL UNIQUE CHECK (substr(path, 1, 1) <> '/' AND instr(path, '..') = 0),
  sha256          TEXT NOT NULL CHECK (length(sha256) = 64),
  bytes           INTEGER NOT NULL CHECK (bytes > 0),
  width           INTEGER NOT NULL CHECK (width > 0),
  height          INTEGER NOT NULL CHECK (height > 0),
  iso             INTEGER,
  shutter_s       REAL CHECK (shutter_s > 0),
  aperture_f      REAL CHECK (aperture_f > 0),
  focal_length_mm REAL,
  white_balance   TEXT,
  camera_serial   TEXT,
  captured_at     TEXT NOT NULL,
  status          TEXT NOT NULL DEFAULT 'ok' CHECK (status IN ('ok', 'rejected', 'missing')),
  CHECK ((kind = 'flare') = (degradation_id IS NOT NULL))
);
CREATE INDEX capture_scene ON capture(scene_id, kind);

-- Light sources found on a capture (on every GT): the flare mask and "number of light sources" use them.
CREATE TABLE light_source (
  capture_id  INTEGER NOT NULL REFERENCES capture(id),
  idx         INTEGER NOT NULL,
  x_px        REAL NOT NULL,
  y_px        REAL NOT NULL,
  area_px     REAL NOT NULL,
  peak        REAL NOT NULL,
  saturated   INTEGER NOT NULL CHECK (saturated IN (0, 1)),
  PRIMARY KEY (capture_id, idx)
);

-- One GT to many flare shots, with the static-check result that decided the verdict.
CREATE TABLE pair (
  id                INTEGER PRIMARY KEY,
  gt_capture_id     INTEGER NOT NULL REFERENCES capture(id),
  flare_capture_id  INTEGER NOT NULL UNIQUE REFERENCES capture(id),
  dx_px             REAL NOT NULL,
  dy_px             REAL NOT NULL,
  rotation_deg      REAL NOT NULL,
  confidence        REAL NOT NULL CHECK (confidence >= 0 AND confidence <= 1),
  scene_change      INTEGER NOT NULL CHECK (scene_change IN (0, 1)),
  settings_match    INTEGER NOT NULL CHECK (settings_match IN (0, 1)),
  verdict           TEXT NOT NULL CHECK (verdict IN ('accepted', 'rejected')),
  reason            TEXT NOT NULL DEFAULT '',
  checked_at        TEXT NOT NULL
);
CREATE INDEX pair_gt ON pair(gt_capture_id);
CREATE INDEX pair_verdict ON pair(verdict);

CREATE TRIGGER pair_kinds BEFORE INSERT ON pair
WHEN (SELECT kind FROM capture WHERE id = NEW.gt_capture_id) IS NOT 'gt'
  OR (SELECT kind FROM capture WHERE id = NEW.flare_capture_id) IS NOT 'flare'
BEGIN
  SELECT RAISE(ABORT, 'a pair joins a gt capture to a flare capture');
END;

-- Append-only event log: what happened, in order. Updates and deletes are refused.
CREATE TABLE event (
  id          INTEGER PRIMARY KEY,
  at          TEXT NOT NULL,
  session_id  INTEGER REFERENCES session(id),
  kind        TEXT NOT NULL,
  payload     TEXT NOT NULL DEFAULT '{}'
);
CREATE TRIGGER event_no_update BEFORE UPDATE ON event BEGIN
  SELECT RAISE(ABORT, 'the event log is append-only');
END;
CREATE TRIGGER event_no_delete BEFORE DELETE ON event BEGIN
  SELECT RAISE(ABORT, 'the event log is append-only');
END;
