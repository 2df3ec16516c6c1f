-- flarerig catalogue, version 5: PSF similarity calibration runs. A run is a session (operator-visible,
-- same event log) with a plan (grid, bracket, dark frames, lens state), a cursor the daemon resumes from,
-- one row per grid point (where the plate put the source, where the camera saw it, the metrics), and a
-- link from every psf / dark capture to its grid point and bracket slot.

CREATE TABLE calibration_run (
  id                INTEGER PRIMARY KEY,
  session_id        INTEGER NOT NULL UNIQUE REFERENCES session(id),
  lens_state        TEXT NOT NULL CHECK (length(lens_state) > 0),
  plan_json         TEXT NOT NULL,
  state             TEXT NOT NULL CHECK (state IN ('running', 'paused', 'suspended', 'done', 'aborted')),
  cursor_json       TEXT NOT NULL DEFAULT '{}',
  homography_json   TEXT,              -- 3x3 row-major, plate mm -> image px, fitted to the detected sources
  homography_rms_px REAL CHECK (homography_rms_px >= 0),
  summary_json      TEXT,              -- similarity.json "summary"
  report_dir        TEXT,              -- relative to the dataset root
  updated_at        TEXT NOT NULL
);

CREATE TABLE calibration_point (
  id               INTEGER PRIMARY KEY,
  run_id           INTEGER NOT NULL REFERENCES calibration_run(id),
  idx              INTEGER NOT NULL CHECK (idx >= 0),
  plate_x_mm       REAL NOT NULL,
  plate_y_mm       REAL NOT NULL,
  x_px             REAL,               -- detected source position
  y_px             REAL,
  ok               INTEGER CHECK (ok IN (0, 1)),
  truncated        INTEGER CHECK (truncated IN (0, 1)),
  clipped          INTEGER CHECK (clipped IN (0, 1)),
  log_ncc          REAL CHECK (log_ncc BETWEEN -1 AND 1),
  spectrum_ncc     REAL CHECK (spectrum_ncc BETWEEN -1 AND 1),
  ee50_px          REAL,
  ee80_px          REAL,
  ee95_px          REAL,
  ee80_ratio       REAL,
  streak_deg       REAL,
  streak_coherence REAL,
  reason           TEXT NOT NULL DEFAULT '',
  UNIQUE (run_id, idx)
);

CREATE TABLE calibration_frame (
  capture_id    INTEGER PRIMARY KEY REFERENCES capture(id),
  point_id      INTEGER NOT NULL REFERENCES calibration_point(id),
  exposure_idx  INTEGER NOT NULL CHECK (exposure_idx >= -1),  -- -1: the dark frame
  UNIQUE (point_id, exposure_idx)
);

CREATE TRIGGER calibration_frame_kind BEFORE INSERT ON calibration_frame
WHEN (SELECT kind FROM capture WHERE id = NEW.capture_id) NOT IN ('psf', 'dark')
BEGIN
  SELECT RAISE(ABORT, 'a calibration frame is a psf or dark capture');
END;
