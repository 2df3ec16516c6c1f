// The PostgreSQL dialect of schema/*.sql, written once here: every table keyed by (rig_uid, local id), so
// the ids a rig's SQLite catalogue hands out stay its own; the same CHECKs, foreign keys and triggers.
// Dialect differences: BIGINT / DOUBLE PRECISION for INTEGER / REAL, left() / strpos() for substr() /
// instr(), PL/pgSQL trigger functions for RAISE(ABORT), a STORED generated column for SQLite's VIRTUAL one.
#include "daemon/catalog/pg/shared_schema.h"

#include "daemon/catalog/pg/pg_native_query.h"

#include <string>

namespace flarerig::shared {
namespace {

constexpr std::string_view kInit = R"SQL(
CREATE TABLE rig_root (
  rig_uid         UUID PRIMARY KEY,
  host            TEXT NOT NULL DEFAULT '',
  root            TEXT NOT NULL CHECK (length(root) > 0),
  first_synced_at TIMESTAMPTZ NOT NULL DEFAULT now(),
  last_synced_at  TIMESTAMPTZ NOT NULL DEFAULT now()
);

-- How far each rig's last sync got, per table: committed with the rows it covers, so a cut sync resumes there.
CREATE TABLE sync_state (
  rig_uid     UUID NOT NULL REFERENCES rig_root(rig_uid),
  table_name  TEXT NOT NULL,
  last_key    BIGINT NOT NULL,
  PRIMARY KEY (rig_uid, table_name)
);

CREATE TABLE rig (
  rig_uid UUID NOT NULL REFERENCES rig_root(rig_uid), id BIGINT NOT NULL,
  name    TEXT NOT NULL,
  notes   TEXT NOT NULL DEFAULT '',
  PRIMARY KEY (rig_uid, id), UNIQUE (rig_uid, name)
);

CREATE TABLE camera (
  rig_uid UUID NOT NULL REFERENCES rig_root(rig_uid), id BIGINT NOT NULL,
  model   TEXT NOT NULL,
  serial  TEXT NOT NULL,
  PRIMARY KEY (rig_uid, id), UNIQUE (rig_uid, model, serial)
);

CREATE TABLE lens (
  rig_uid UUID NOT NULL REFERENCES rig_root(rig_uid), id BIGINT NOT NULL,
  model   TEXT NOT NULL,
  serial  TEXT NOT NULL DEFAULT '',
  PRIMARY KEY (rig_uid, id), UNIQUE (rig_uid, model, serial)
);

CREATE TABLE session (
  rig_uid      UUID NOT NULL REFERENCES rig_root(rig_uid), id BIGINT NOT NULL,
  rig_id       BIGINT,
  camera_id    BIGINT,
  lens_id      BIGINT,
  operator     TEXT NOT NULL CHECK (length(operator) > 0),
  notes        TEXT NOT NULL DEFAULT '',
  plan_json    TEXT NOT NULL DEFAULT '{}',
  status       TEXT NOT NULL DEFAULT 'open' CHECK (status IN ('open', 'done', 'aborted')),
  abort_reason TEXT,
  started_at   TEXT NOT NULL,
  ended_at     TEXT,
  PRIMARY KEY (rig_uid, id),
  FOREIGN KEY (rig_uid, rig_id) REFERENCES rig(rig_uid, id),
  FOREIGN KEY (rig_uid, camera_id) REFERENCES camera(rig_uid, id),
  FOREIGN KEY (rig_uid, lens_id) REFERENCES lens(rig_uid, id)
);

CREATE TABLE scene (
  rig_uid      UUID NOT NULL, id BIGINT NOT NULL,
  session_id   BIGINT NOT NULL,
  idx          BIGINT NOT NULL CHECK (idx >= 0),
  description  TEXT NOT NULL DEFAULT '',
  PRIMARY KEY (rig_uid, id), UNIQUE (rig_uid, session_id, idx),
  FOREIGN KEY (rig_uid, session_id) REFERENCES session(rig_uid, id)
);

CREATE TABLE degradation (
  rig_uid      UUID NOT NULL, id BIGINT NOT NULL,
  scene_id     BIGINT NOT NULL,
  idx          BIGINT NOT NULL CHECK (idx >= 0),
  kind         TEXT NOT NULL CHECK (kind IN ('oil', 'dust', 'fingerprint', 'scratch', 'other')),
  description  TEXT NOT NULL DEFAULT '',
  applied_at   TEXT NOT NULL,
  PRIMARY KEY (rig_uid, id), UNIQUE (rig_uid, scene_id, idx),
  FOREIGN KEY (rig_uid, scene_id) REFERENCES scene(rig_uid, id)
);

-- A file: under its rig's root (rig_root.root) at path, content-addressed by sha256.
CREATE TABLE capture (
  rig_uid         UUID NOT NULL, id BIGINT NOT NULL,
  scene_id        BIGINT,
  degradation_id  BIGINT,
  kind            TEXT NOT NULL CHECK (kind IN ('gt', 'flare', 'dark', 'psf')),
  seq             BIGINT NOT NULL DEFAULT 0,
  path            TEXT NOT NULL CHECK (left(path, 1) <> '/' AND strpos(path, '..') = 0),
  sha256          TEXT NOT NULL CHECK (length(sha256) = 64),
  bytes           BIGINT NOT NULL CHECK (bytes > 0),
  width           BIGINT NOT NULL CHECK (width > 0),
  height          BIGINT NOT NULL CHECK (height > 0),
  iso             BIGINT,
  shutter_s       DOUBLE PRECISION CHECK (shutter_s > 0),
  aperture_f      DOUBLE PRECISION CHECK (aperture_f > 0),
  focal_length_mm DOUBLE PRECISION,
  white_balance   TEXT,
  camera_serial   TEXT,
  captured_at     TEXT NOT NULL,
  status          TEXT NOT NULL DEFAULT 'ok' CHECK (status IN ('ok', 'rejected', 'missing')),
  take            BIGINT NOT NULL DEFAULT 1 CHECK (take >= 1),
  CHECK ((kind = 'flare') = (degradation_id IS NOT NULL)),
  PRIMARY KEY (rig_uid, id), UNIQUE (rig_uid, path),
  FOREIGN KEY (rig_uid, scene_id) REFERENCES scene(rig_uid, id),
  FOREIGN KEY (rig_uid, degradation_id) REFERENCES degradation(rig_uid, id)
);
CREATE INDEX capture_scene ON capture(rig_uid, scene_id, kind);
CREATE INDEX capture_degradation ON capture(rig_uid, degradation_id);
CREATE INDEX capture_captured_at ON capture(captured_at);
CREATE INDEX capture_sha256 ON capture(sha256);

CREATE TABLE light_source (
  rig_uid     UUID NOT NULL,
  capture_id  BIGINT NOT NULL,
  idx         BIGINT NOT NULL,
  x_px        DOUBLE PRECISION NOT NULL,
  y_px        DOUBLE PRECISION NOT NULL,
  area_px     DOUBLE PRECISION NOT NULL,
  peak        DOUBLE PRECISION NOT NULL,
  saturated   BIGINT NOT NULL CHECK (saturated IN (0, 1)),
  PRIMARY KEY (rig_uid, capture_id, idx),
  FOREIGN KEY (rig_uid, capture_id) REFERENCES capture(rig_uid, id)
);

CREATE TABLE pair (
  rig_uid           UUID NOT NULL, id BIGINT NOT NULL,
  gt_capture_id     BIGINT NOT NULL,
  flare_capture_id  BIGINT NOT NULL,
  dx_px             DOUBLE PRECISION NOT NULL,
  dy_px             DOUBLE PRECISION NOT NULL,
  rotation_deg      DOUBLE PRECISION NOT NULL,
  confidence        DOUBLE PRECISION NOT NULL CHECK (confidence >= 0 AND confidence <= 1),
  scene_change      BIGINT NOT NULL CHECK (scene_change IN (0, 1)),
  settings_match    BIGINT NOT NULL CHECK (settings_match IN (0, 1)),
  verdict           TEXT NOT NULL CHECK (verdict IN ('accepted', 'rejected')),
  reason            TEXT NOT NULL DEFAULT '',
  checked_at        TEXT NOT NULL,
  shift_px          DOUBLE PRECISION GENERATED ALWAYS AS (sqrt(dx_px * dx_px + dy_px * dy_px)) STORED,
  PRIMARY KEY (rig_uid, id), UNIQUE (rig_uid, flare_capture_id),
  FOREIGN KEY (rig_uid, gt_capture_id) REFERENCES capture(rig_uid, id),
  FOREIGN KEY (rig_uid, flare_capture_id) REFERENCES capture(rig_uid, id)
);
CREATE INDEX pair_gt ON pair(rig_uid, gt_capture_id);
CREATE INDEX pair_verdict ON pair(verdict);
CREATE INDEX pair_confidence ON pair(confidence);
CREATE INDEX pair_shift ON pair(shift_px);

CREATE FUNCTION pair_kinds() RETURNS trigger LANGUAGE plpgsql AS $$
BEGIN
  IF (SELECT kind FROM capture WHERE rig_uid = NEW.rig_uid AND id = NEW.gt_capture_id) IS DISTINCT FROM 'gt'
     OR (SELECT kind FROM capture WHERE rig_uid = NEW.rig_uid AND id = NEW.flare_capture_id) IS DISTINCT FROM 'flare' THEN
    RAISE EXCEPTION 'a pair joins a gt capture to a flare capture';
  END IF;
  RETURN NEW;
END $$;
CREATE TRIGGER pair_kinds BEFORE INSERT ON pair FOR EACH ROW EXECUTE FUNCTION pair_kinds();

CREATE TABLE event (
  rig_uid     UUID NOT NULL, id BIGINT NOT NULL,
  at          TEXT NOT NULL,
  session_id  BIGINT,
  kind        TEXT NOT NULL,
  payload     TEXT NOT NULL DEFAULT '{}',
  PRIMARY KEY (rig_uid, id),
  FOREIGN KEY (rig_uid, session_id) REFERENCES session(rig_uid, id)
);
CREATE FUNCTION event_append_only() RETURNS trigger LANGUAGE plpgsql AS $$
BEGIN
  RAISE EXCEPTION 'the event log is append-only';
END $$;
CREATE TRIGGER event_no_update BEFORE UPDATE OR DELETE ON event FOR EACH ROW EXECUTE FUNCTION event_append_only();
CREATE TRIGGER event_no_truncate BEFORE TRUNCATE ON event FOR EACH STATEMENT EXECUTE FUNCTION event_append_only();

CREATE TABLE session_progress (
  rig_uid      UUID NOT NULL,
  session_id   BIGINT NOT NULL,
  state        TEXT NOT NULL CHECK (state IN ('running', 'awaiting_operator', 'paused', 'suspended', 'done', 'aborted')),
  cursor_json  TEXT NOT NULL,
  updated_at   TEXT NOT NULL,
  PRIMARY KEY (rig_uid, session_id),
  FOREIGN KEY (rig_uid, session_id) REFERENCES session(rig_uid, id)
);

CREATE TABLE calibration_run (
  rig_uid           UUID NOT NULL, id BIGINT NOT NULL,
  session_id        BIGINT NOT NULL,
  lens_state        TEXT NOT NULL CHECK (length(lens_state) > 0),
  plan_json         TEXT NOT NULL,
  state             TEXT NOT NULL CHECK (state IN ('running', 'paused', 'suspended', 'done', 'aborted')),
  cursor_json       TEXT NOT NULL DEFAULT '{}',
  homography_json   TEXT,
  homography_rms_px DOUBLE PRECISION CHECK (homography_rms_px >= 0),
  summary_json      TEXT,
  report_dir        TEXT,
  updated_at        TEXT NOT NULL,
  PRIMARY KEY (rig_uid, id), UNIQUE (rig_uid, session_id),
  FOREIGN KEY (rig_uid, session_id) REFERENCES session(rig_uid, id)
);

CREATE TABLE calibration_point (
  rig_uid          UUID NOT NULL, id BIGINT NOT NULL,
  run_id           BIGINT NOT NULL,
  idx              BIGINT NOT NULL CHECK (idx >= 0),
  plate_x_mm       DOUBLE PRECISION NOT NULL,
  plate_y_mm       DOUBLE PRECISION NOT NULL,
  x_px             DOUBLE PRECISION,
  y_px             DOUBLE PRECISION,
  ok               BIGINT CHECK (ok IN (0, 1)),
  truncated        BIGINT CHECK (truncated IN (0, 1)),
  clipped          BIGINT CHECK (clipped IN (0, 1)),
  log_ncc          DOUBLE PRECISION CHECK (log_ncc BETWEEN -1 AND 1),
  spectrum_ncc     DOUBLE PRECISION CHECK (spectrum_ncc BETWEEN -1 AND 1),
  ee50_px          DOUBLE PRECISION,
  ee80_px          DOUBLE PRECISION,
  ee95_px          DOUBLE PRECISION,
  ee80_ratio       DOUBLE PRECISION,
  streak_deg       DOUBLE PRECISION,
  streak_coherence DOUBLE PRECISION,
  reason           TEXT NOT NULL DEFAULT '',
  PRIMARY KEY (rig_uid, id), UNIQUE (rig_uid, run_id, idx),
  FOREIGN KEY (rig_uid, run_id) REFERENCES calibration_run(rig_uid, id)
);

CREATE TABLE calibration_frame (
  rig_uid       UUID NOT NULL,
  capture_id    BIGINT NOT NULL,
  point_id      BIGINT NOT NULL,
  exposure_idx  BIGINT NOT NULL CHECK (exposure_idx >= -1),
  PRIMARY KEY (rig_uid, capture_id), UNIQUE (rig_uid, point_id, exposure_idx),
  FOREIGN KEY (rig_uid, capture_id) REFERENCES capture(rig_uid, id),
  FOREIGN KEY (rig_uid, point_id) REFERENCES calibration_point(rig_uid, id)
);
CREATE FUNCTION calibration_frame_kind() RETURNS trigger LANGUAGE plpgsql AS $$
BEGIN
  IF (SELECT kind FROM capture WHERE rig_uid = NEW.rig_uid AND id = NEW.capture_id) NOT IN ('psf', 'dark') THEN
    RAISE EXCEPTION 'a calibration frame is a psf or dark capture';
  END IF;
  RETURN NEW;
END $$;
CREATE TRIGGER calibration_frame_kind BEFORE INSERT ON calibration_frame FOR EACH ROW EXECUTE FUNCTION calibration_frame_kind();

CREATE INDEX degradation_kind ON degradation(kind);
)SQL";

// schema/0006_reflective.sql: the ghost analysis of a capture and its ghosts. A re-analysis replaces a
// capture's rows on the rig; the sync re-sends them (rows of ghosts the rig no longer has stay here).
constexpr const char* kReflective = R"SQL(
CREATE TABLE ghost_analysis (
  rig_uid              UUID NOT NULL,
  capture_id           BIGINT NOT NULL,
  mode                 TEXT NOT NULL CHECK (mode IN ('image', 'pair')),
  pair_id              BIGINT,
  centre_constraint    TEXT NOT NULL CHECK (centre_constraint IN ('point', 'line', 'none')),
  centre_x_px          DOUBLE PRECISION,
  centre_y_px          DOUBLE PRECISION,
  centrosymmetry       DOUBLE PRECISION NOT NULL CHECK (centrosymmetry BETWEEN 0 AND 1),
  rms_line_distance_px DOUBLE PRECISION NOT NULL CHECK (rms_line_distance_px >= 0),
  light_sources        BIGINT NOT NULL CHECK (light_sources >= 0),
  candidates           BIGINT NOT NULL CHECK (candidates >= 0),
  ghosts               BIGINT NOT NULL CHECK (ghosts >= 0),
  note                 TEXT NOT NULL DEFAULT '',
  analysed_at          TEXT NOT NULL,
  CHECK ((centre_constraint = 'none') = (centre_x_px IS NULL)),
  CHECK (mode = 'pair' OR pair_id IS NULL),
  PRIMARY KEY (rig_uid, capture_id),
  FOREIGN KEY (rig_uid, capture_id) REFERENCES capture(rig_uid, id),
  FOREIGN KEY (rig_uid, pair_id) REFERENCES pair(rig_uid, id)
);

CREATE TABLE ghost (
  rig_uid           UUID NOT NULL,
  capture_id        BIGINT NOT NULL,
  idx               BIGINT NOT NULL CHECK (idx >= 0),
  x_px              DOUBLE PRECISION NOT NULL,
  y_px              DOUBLE PRECISION NOT NULL,
  radius_px         DOUBLE PRECISION NOT NULL CHECK (radius_px > 0),
  energy            DOUBLE PRECISION NOT NULL,
  source_idx        BIGINT,
  source_x_px       DOUBLE PRECISION,
  source_y_px       DOUBLE PRECISION,
  k                 DOUBLE PRECISION,
  line_distance_px  DOUBLE PRECISION CHECK (line_distance_px >= 0),
  CHECK ((source_idx IS NULL) = (k IS NULL)),
  PRIMARY KEY (rig_uid, capture_id, idx),
  FOREIGN KEY (rig_uid, capture_id) REFERENCES ghost_analysis(rig_uid, capture_id)
);
)SQL";

// The pair queries walk pairs in id order and stop at their LIMIT (shared_queries.cpp); the key is
// (rig_uid, id), which that order cannot use.
constexpr const char* kPairOrder = R"SQL(
CREATE INDEX pair_by_id ON pair(id);
)SQL";

// schema/0008_multiview.sql: a rig's captures may be views of a multi-view sequence, with the sequence and
// each take's view index, slider position and sharpness.
constexpr const char* kViewCaptures = R"SQL(
ALTER TABLE capture DROP CONSTRAINT capture_kind_check;
ALTER TABLE capture ADD CONSTRAINT capture_kind_check CHECK (kind IN ('gt', 'flare', 'dark', 'psf', 'view'));

CREATE TABLE view_sequence (
  rig_uid              UUID NOT NULL, id BIGINT NOT NULL,
  session_id           BIGINT NOT NULL,
  scene_id             BIGINT NOT NULL,
  views                BIGINT NOT NULL CHECK (views >= 3),
  step_mm              DOUBLE PRECISION NOT NULL,
  slider               TEXT NOT NULL DEFAULT '',
  reference_capture_id BIGINT,
  plan_json            TEXT NOT NULL,
  state                TEXT NOT NULL CHECK (state IN ('running', 'awaiting_operator', 'paused', 'suspended', 'done', 'aborted')),
  cursor_json          TEXT NOT NULL DEFAULT '{}',
  updated_at           TEXT NOT NULL,
  PRIMARY KEY (rig_uid, id), UNIQUE (rig_uid, session_id),
  FOREIGN KEY (rig_uid, session_id) REFERENCES session(rig_uid, id),
  FOREIGN KEY (rig_uid, scene_id) REFERENCES scene(rig_uid, id),
  FOREIGN KEY (rig_uid, reference_capture_id) REFERENCES capture(rig_uid, id)
);

CREATE TABLE view_capture (
  rig_uid      UUID NOT NULL,
  capture_id   BIGINT NOT NULL,
  sequence_id  BIGINT NOT NULL,
  view_idx     BIGINT NOT NULL CHECK (view_idx >= 0),
  take         BIGINT NOT NULL CHECK (take >= 0),
  slider_mm    DOUBLE PRECISION,
  sharpness    DOUBLE PRECISION NOT NULL CHECK (sharpness >= 0),
  accepted     BIGINT NOT NULL CHECK (accepted IN (0, 1)),
  PRIMARY KEY (rig_uid, capture_id), UNIQUE (rig_uid, sequence_id, view_idx, take),
  FOREIGN KEY (rig_uid, capture_id) REFERENCES capture(rig_uid, id),
  FOREIGN KEY (rig_uid, sequence_id) REFERENCES view_sequence(rig_uid, id)
);
)SQL";

// schema/0009_reflective_pair.sql: a sequence's reference view and its fused ghost-free ground truth, the
// files under the rig's root (rig_root.root) content-addressed like captures. Written once on the rig.
constexpr const char* kReflectivePair = R"SQL(
CREATE TABLE reflective_pair (
  rig_uid              UUID NOT NULL, id BIGINT NOT NULL,
  sequence_id          BIGINT NOT NULL,
  reference_capture_id BIGINT NOT NULL,
  view_idx             BIGINT NOT NULL CHECK (view_idx >= 0),
  fused_path           TEXT NOT NULL CHECK (left(fused_path, 1) <> '/' AND strpos(fused_path, '..') = 0),
  fused_sha256         TEXT NOT NULL CHECK (length(fused_sha256) = 64),
  support_path         TEXT NOT NULL CHECK (left(support_path, 1) <> '/' AND strpos(support_path, '..') = 0),
  support_sha256       TEXT NOT NULL CHECK (length(support_sha256) = 64),
  report_path          TEXT NOT NULL CHECK (left(report_path, 1) <> '/' AND strpos(report_path, '..') = 0),
  report_sha256        TEXT NOT NULL CHECK (length(report_sha256) = 64),
  views_fused          BIGINT NOT NULL CHECK (views_fused >= 3),
  estimator            TEXT NOT NULL CHECK (estimator IN ('median', 'trimmed-mean')),
  mean_support         DOUBLE PRECISION NOT NULL CHECK (mean_support >= 0),
  unsupported_pixels   BIGINT NOT NULL CHECK (unsupported_pixels >= 0),
  centre_x_px          DOUBLE PRECISION,
  centre_y_px          DOUBLE PRECISION,
  created_at           TEXT NOT NULL,
  CHECK ((centre_x_px IS NULL) = (centre_y_px IS NULL)),
  PRIMARY KEY (rig_uid, id), UNIQUE (rig_uid, sequence_id, reference_capture_id),
  UNIQUE (rig_uid, fused_path), UNIQUE (rig_uid, support_path), UNIQUE (rig_uid, report_path),
  FOREIGN KEY (rig_uid, sequence_id) REFERENCES view_sequence(rig_uid, id),
  FOREIGN KEY (rig_uid, reference_capture_id) REFERENCES capture(rig_uid, id)
);

CREATE FUNCTION reflective_pair_reference() RETURNS trigger LANGUAGE plpgsql AS $$
BEGIN
  IF NOT EXISTS (SELECT 1 FROM view_capture WHERE rig_uid = NEW.rig_uid AND capture_id = NEW.reference_capture_id
                 AND sequence_id = NEW.sequence_id AND view_idx = NEW.view_idx AND accepted = 1) THEN
    RAISE EXCEPTION 'a reflective pair''s reference is an accepted view capture of its sequence';
  END IF;
  RETURN NEW;
END $$;
CREATE TRIGGER reflective_pair_reference BEFORE INSERT ON reflective_pair FOR EACH ROW EXECUTE FUNCTION reflective_pair_reference();
)SQL";

// schema/0010_sensor.sql: sensor calibrations (darks and flat pairs at one camera's locked settings) and
// their result; a capture may be a flat.
constexpr const char* kSensor = R"SQL(
ALTER TABLE capture DROP CONSTRAINT capture_kind_check;
ALTER TABLE capture ADD CONSTRAINT capture_kind_check CHECK (kind IN ('gt', 'flare', 'dark', 'psf', 'view', 'flat'));

CREATE TABLE sensor_calibration (
  rig_uid                 UUID NOT NULL, id BIGINT NOT NULL,
  session_id              BIGINT NOT NULL,
  camera_id               BIGINT NOT NULL,
  iso                     BIGINT NOT NULL CHECK (iso > 0),
  shutter_s               DOUBLE PRECISION NOT NULL CHECK (shutter_s > 0),
  aperture_f              DOUBLE PRECISION NOT NULL CHECK (aperture_f > 0),
  plan_json               TEXT NOT NULL,
  state                   TEXT NOT NULL CHECK (state IN ('running', 'awaiting_operator', 'paused', 'suspended', 'done', 'aborted')),
  cursor_json             TEXT NOT NULL DEFAULT '{}',
  black_level             DOUBLE PRECISION,
  read_noise              DOUBLE PRECISION CHECK (read_noise >= 0),
  gain_e_per_unit         DOUBLE PRECISION CHECK (gain_e_per_unit > 0),
  e_per_dn                DOUBLE PRECISION CHECK (e_per_dn > 0),
  read_noise_e            DOUBLE PRECISION CHECK (read_noise_e >= 0),
  luminance_read_variance DOUBLE PRECISION CHECK (luminance_read_variance >= 0),
  luminance_gain          DOUBLE PRECISION,
  hot_pixels_json         TEXT,
  ptc_json                TEXT,
  updated_at              TEXT NOT NULL,
  PRIMARY KEY (rig_uid, id), UNIQUE (rig_uid, session_id),
  FOREIGN KEY (rig_uid, session_id) REFERENCES session(rig_uid, id),
  FOREIGN KEY (rig_uid, camera_id) REFERENCES camera(rig_uid, id)
);
CREATE INDEX sensor_calibration_camera ON sensor_calibration(rig_uid, camera_id, iso);

CREATE TABLE sensor_frame (
  rig_uid        UUID NOT NULL,
  capture_id     BIGINT NOT NULL,
  calibration_id BIGINT NOT NULL,
  kind           TEXT NOT NULL CHECK (kind IN ('dark', 'flat')),
  idx            BIGINT NOT NULL CHECK (idx >= 0),
  PRIMARY KEY (rig_uid, capture_id), UNIQUE (rig_uid, calibration_id, kind, idx),
  FOREIGN KEY (rig_uid, capture_id) REFERENCES capture(rig_uid, id),
  FOREIGN KEY (rig_uid, calibration_id) REFERENCES sensor_calibration(rig_uid, id)
);
CREATE FUNCTION sensor_frame_kind() RETURNS trigger LANGUAGE plpgsql AS $$
BEGIN
  IF (SELECT kind FROM capture WHERE rig_uid = NEW.rig_uid AND id = NEW.capture_id) IS DISTINCT FROM NEW.kind THEN
    RAISE EXCEPTION 'a sensor frame is a dark or flat capture of its own kind';
  END IF;
  RETURN NEW;
END $$;
CREATE TRIGGER sensor_frame_kind BEFORE INSERT ON sensor_frame FOR EACH ROW EXECUTE FUNCTION sensor_frame_kind();
)SQL";

// Any number will do as long as every flarerig uses the same one: "FLRG".
constexpr std::int64_t kSchemaLock = 0x464C5247;

}  // namespace

const std::vector<SharedMigration>& shared_migrations() {
  static const std::vector<SharedMigration> all = {{1, "shared_0001_init", kInit},
                                                   {2, "shared_0002_reflective", kReflective},
                                                   {3, "shared_0003_pair_order", kPairOrder},
                                                   {4, "shared_0004_view_captures", kViewCaptures},
                                                   {5, "shared_0005_reflective_pair", kReflectivePair},
                                                   {6, "shared_0006_sensor", kSensor}};
  return all;
}

int shared_schema_version() { return shared_migrations().back().version; }

Status migrate_shared(pg::Connection& conn) {
  const auto schema_error = [](const Error& e) {
    return Error{e.code, "shared catalogue schema: " + e.message, e.retryable};
  };
  if (auto s = conn.exec("BEGIN"); !s) return std::unexpected(schema_error(s.error()));
  struct RollbackUnlessCommitted {
    pg::Connection& conn;
    ~RollbackUnlessCommitted() { (void)conn.exec("ROLLBACK"); }  // a no-op after COMMIT; nothing to report to here
  } rollback{conn};
  const auto run = [&](std::string_view sql, const pg::NativeParams& params = {}) -> Result<pg::NativeResult> {
    auto r = pg::run_native(conn, sql, params);
    if (!r) return std::unexpected(schema_error(r.error()));
    return r;
  };
  // Transaction-scoped: released at commit, so rigs syncing at once apply each migration exactly once.
  if (auto r = run("SELECT pg_advisory_xact_lock($1)", {pg::param(kSchemaLock)}); !r) return std::unexpected(r.error());
  if (auto r = run("CREATE TABLE IF NOT EXISTS flarerig_schema (version INTEGER PRIMARY KEY, name TEXT NOT NULL,"
                   " applied_at TIMESTAMPTZ NOT NULL DEFAULT now())");
      !r)
    return std::unexpected(r.error());
  auto version = run("SELECT coalesce(max(version), 0) FROM flarerig_schema");
  if (!version) return std::unexpected(version.error());
  const auto current = version->integer(0, 0);
  if (current > shared_schema_version())
    return fail(ErrorCode::BadInput, "the shared catalogue has schema version " + std::to_string(current) +
                                         ", newer than this flarerig (" + std::to_string(shared_schema_version()) +
                                         "): use a newer flarerig");
  for (const auto& m : shared_migrations()) {
    if (m.version <= current) continue;
    if (auto r = run(m.sql); !r) return std::unexpected(r.error());
    if (auto r = run("INSERT INTO flarerig_schema(version, name) VALUES ($1, $2)",
                     {pg::param(m.version), pg::param(std::string(m.name))});
        !r)
      return std::unexpected(r.error());
  }
  if (auto s = conn.exec("COMMIT"); !s) return std::unexpected(schema_error(s.error()));
  return {};
}

}  // namespace flarerig::shared
