-- flarerig catalogue, version 9: the reflective pair (issue #15). A multi-view sequence's reference view
-- and its ghost-free ground truth, fused from the sequence's accepted views (`flarerig reflect fuse
-- --sequence`). It is not a row of `pair`: that table joins a 'gt' capture to a 'flare' capture shot
-- through a degraded lens, while here the flare image is a view capture and the ground truth is
-- computed, not shot — so it has files of its own (fused view, support counts, fusion report under
-- fused/<sequence>/), content-addressed by SHA-256 like captures, and the fusion's numbers.
-- A reference is fused once: a second fusion of it is refused, never replaced.

CREATE TABLE reflective_pair (
  id                   INTEGER PRIMARY KEY,
  sequence_id          INTEGER NOT NULL REFERENCES view_sequence(id),
  reference_capture_id INTEGER NOT NULL REFERENCES capture(id),  -- the flare image: an accepted view of the sequence
  view_idx             INTEGER NOT NULL CHECK (view_idx >= 0),    -- the reference's view index (a copy, for queries)
  fused_path           TEXT NOT NULL UNIQUE CHECK (substr(fused_path, 1, 1) <> '/' AND instr(fused_path, '..') = 0),
  fused_sha256         TEXT NOT NULL CHECK (length(fused_sha256) = 64),
  support_path         TEXT NOT NULL UNIQUE CHECK (substr(support_path, 1, 1) <> '/' AND instr(support_path, '..') = 0),
  support_sha256       TEXT NOT NULL CHECK (length(support_sha256) = 64),
  report_path          TEXT NOT NULL UNIQUE CHECK (substr(report_path, 1, 1) <> '/' AND instr(report_path, '..') = 0),
  report_sha256        TEXT NOT NULL CHECK (length(report_sha256) = 64),
  views_fused          INTEGER NOT NULL CHECK (views_fused >= 3),
  estimator            TEXT NOT NULL CHECK (estimator IN ('median', 'trimmed-mean')),
  mean_support         REAL NOT NULL CHECK (mean_support >= 0),   -- views fused per pixel, on average
  unsupported_pixels   INTEGER NOT NULL CHECK (unsupported_pixels >= 0),  -- support 0: no view saw them unmasked
  centre_x_px          REAL,                                      -- the fitted (or given) optical centre; NULL: no lens model
  centre_y_px          REAL,
  created_at           TEXT NOT NULL,
  CHECK ((centre_x_px IS NULL) = (centre_y_px IS NULL)),
  UNIQUE (sequence_id, reference_capture_id)
);

-- A CHECK cannot look at another table: the reference must be an accepted take of that very view of that
-- sequence (a rejected, blurred take is never a pair's flare image).
CREATE TRIGGER reflective_pair_reference BEFORE INSERT ON reflective_pair
WHEN NOT EXISTS (SELECT 1 FROM view_capture WHERE capture_id = NEW.reference_capture_id AND sequence_id = NEW.sequence_id
                 AND view_idx = NEW.view_idx AND accepted = 1)
BEGIN
  SELECT RAISE(ABORT, 'a reflective pair''s reference is an accepted view capture of its sequence');
END;

-- The row names files whose hashes it holds: it is written once and never changed.
CREATE TRIGGER reflective_pair_no_update BEFORE UPDATE ON reflective_pair
BEGIN
  SELECT RAISE(ABORT, 'a reflective pair is never changed: its files are content-addressed');
END;
