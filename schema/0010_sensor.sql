-- flarerig catalogue, version 10: sensor calibrations (issue #27). A calibration is a session (same event
-- log) of dark frames (lens capped) and flat pairs (light panel) at one camera's locked settings; its row
-- holds the plan, the cursor the daemon resumes from and the result: black level, read noise, gain, the
-- same noise model in luminance for the static check, hot pixels and the photon transfer curve. Image
-- units (1.0 = white); electrons and electrons per DN beside them.

-- capture.kind gains 'flat', the way 0008 added 'view' (https://sqlite.org/lang_altertable.html#otheralter).
PRAGMA writable_schema = ON;
UPDATE sqlite_schema
   SET sql = replace(sql, 'CHECK (kind IN (''gt'', ''flare'', ''dark'', ''psf'', ''view''))', 'CHECK (kind IN (''gt'', ''flare'', ''dark'', ''psf'', ''view'', ''flat''))')
 WHERE type = 'table' AND name = 'capture';
PRAGMA writable_schema = RESET;

CREATE TABLE sensor_calibration (
  id                      INTEGER PRIMARY KEY,
  session_id              INTEGER NOT NULL UNIQUE REFERENCES session(id),
  camera_id               INTEGER NOT NULL REFERENCES camera(id),
  iso                     INTEGER NOT NULL CHECK (iso > 0),
  shutter_s               REAL NOT NULL CHECK (shutter_s > 0),
  aperture_f              REAL NOT NULL CHECK (aperture_f > 0),
  plan_json               TEXT NOT NULL,
  state                   TEXT NOT NULL CHECK (state IN ('running', 'awaiting_operator', 'paused', 'suspended', 'done', 'aborted')),
  cursor_json             TEXT NOT NULL DEFAULT '{}',
  black_level             REAL,
  read_noise              REAL CHECK (read_noise >= 0),
  gain_e_per_unit         REAL CHECK (gain_e_per_unit > 0),
  e_per_dn                REAL CHECK (e_per_dn > 0),
  read_noise_e            REAL CHECK (read_noise_e >= 0),
  luminance_read_variance REAL CHECK (luminance_read_variance >= 0),
  luminance_gain          REAL,
  hot_pixels_json         TEXT,              -- [[x, y], ...]
  ptc_json                TEXT,              -- [{shutter_s, mean, variance, used}, ...]
  updated_at              TEXT NOT NULL
);
CREATE INDEX sensor_calibration_camera ON sensor_calibration(camera_id, iso);

CREATE TABLE sensor_frame (
  capture_id     INTEGER PRIMARY KEY REFERENCES capture(id),
  calibration_id INTEGER NOT NULL REFERENCES sensor_calibration(id),
  kind           TEXT NOT NULL CHECK (kind IN ('dark', 'flat')),
  idx            INTEGER NOT NULL CHECK (idx >= 0),
  UNIQUE (calibration_id, kind, idx)
);

CREATE TRIGGER sensor_frame_kind BEFORE INSERT ON sensor_frame
WHEN (SELECT kind FROM capture WHERE id = NEW.capture_id) IS NOT NEW.kind
BEGIN
  SELECT RAISE(ABORT, 'a sensor frame is a dark or flat capture of its own kind');
END;
