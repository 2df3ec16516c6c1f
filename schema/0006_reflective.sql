-- flarerig catalogue: reflective flare. The ghost analysis of a capture (issue #15): the fitted optical
-- centre, how it is constrained (a point from two or more sources, a line from one, none), the
-- centrosymmetry score, and every ghost candidate with its source, ratio k and line distance.
-- A capture holds one analysis (the latest); re-analysing replaces its rows in one transaction.

CREATE TABLE ghost_analysis (
  capture_id           INTEGER PRIMARY KEY REFERENCES capture(id),
  mode                 TEXT NOT NULL CHECK (mode IN ('image', 'pair')),
  pair_id              INTEGER REFERENCES pair(id),    -- mode 'pair': the pair whose flare layer was analysed
  centre_constraint    TEXT NOT NULL CHECK (centre_constraint IN ('point', 'line', 'none')),
  centre_x_px          REAL,
  centre_y_px          REAL,
  centrosymmetry       REAL NOT NULL CHECK (centrosymmetry BETWEEN 0 AND 1),
  rms_line_distance_px REAL NOT NULL CHECK (rms_line_distance_px >= 0),
  light_sources        INTEGER NOT NULL CHECK (light_sources >= 0),
  candidates           INTEGER NOT NULL CHECK (candidates >= 0),
  ghosts               INTEGER NOT NULL CHECK (ghosts >= 0),
  note                 TEXT NOT NULL DEFAULT '',
  analysed_at          TEXT NOT NULL,
  CHECK ((centre_constraint = 'none') = (centre_x_px IS NULL)),
  CHECK (mode = 'pair' OR pair_id IS NULL)
);

CREATE TABLE ghost (
  capture_id        INTEGER NOT NULL REFERENCES ghost_analysis(capture_id),
  idx               INTEGER NOT NULL CHECK (idx >= 0),
  x_px              REAL NOT NULL,
  y_px              REAL NOT NULL,
  radius_px         REAL NOT NULL CHECK (radius_px > 0),
  energy            REAL NOT NULL,
  source_idx        INTEGER,   -- NULL: a candidate the model does not explain
  source_x_px       REAL,
  source_y_px       REAL,
  k                 REAL,
  line_distance_px  REAL CHECK (line_distance_px >= 0),
  PRIMARY KEY (capture_id, idx),
  CHECK ((source_idx IS NULL) = (k IS NULL))
);
