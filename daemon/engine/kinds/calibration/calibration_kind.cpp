// The calibration kind: start, restore, one frame per step, the analysis as the last step.
#include "daemon/engine/kinds/calibration/calibration_kind.h"

#include <chrono>
#include <thread>

#include <fmt/format.h>

#include "daemon/capture/shot_recorder.h"
#include "daemon/catalog/progress.h"
#include "daemon/engine/kinds/calibration/calibration_analysis.h"
#include "daemon/engine/camera_lock.h"

namespace flarerig {

CalibrationKind::CalibrationKind(Catalog& catalog, Camera& camera, Plate* plate, LensOperator& lens,
                                 CalibrationPlan plan)
    : catalog_(catalog),
      camera_(camera),
      plate_(plate),
      lens_(lens),
      plan_(std::move(plan)),
      positions_(plan_positions(plan_)) {}

CalibrationKind::~CalibrationKind() {
  if (lens_session_) lens_.session_ended();  // a start that never committed, or a restored run shut down
}

std::string CalibrationKind::run_dir() const { return fmt::format("calibrations/c{:04d}", run_id_); }

nlohmann::json CalibrationKind::event_tags() const {
  return {{"calibration_run_id", run_id_}, {"lens_state", plan_.lens_state}};
}

Result<std::pair<std::unique_ptr<CalibrationKind>, Step>> CalibrationKind::begin(Catalog& catalog, Camera& camera,
                                                                                 Plate* plate, LensOperator& lens,
                                                                                 const CalibrationPlan& plan) {
  if (!plate)
    return fail(ErrorCode::BadInput,
                "this rig has no point-source plate: start flarerigd with --plate SPEC (or --sim)");
  if (auto open = load_open_session(catalog); !open)
    return std::unexpected(open.error());
  else if (*open)
    return fail(
        ErrorCode::BadInput,
        fmt::format("capture session {} of this dataset is still open: finish or abort it first", (*open)->session_id));
  if (auto s = camera.open(); !s) return std::unexpected(s.error());
  auto current = camera.settings();
  if (!current) return std::unexpected(current.error());
  auto info = camera.info();
  if (!info) return std::unexpected(info.error());
  std::unique_ptr<CalibrationKind> kind(new CalibrationKind(catalog, camera, plate, lens, plan));
  kind->base_ = apply_request(plan.requested, *current);
  kind->plan_.locked = kind->base_;
  lens.session_began(kind->name(), plan.lens_state);
  kind->lens_session_ = true;  // the destructor ends it if this start goes no further
  if (auto s = kind->prepare_devices(); !s) return std::unexpected(s.error());
  auto camera_id = catalog.ensure_camera(info->model, info->serial);
  if (!camera_id) return std::unexpected(camera_id.error());
  CalibrationKind* k = kind.get();
  const nlohmann::json plan_json = calibration_plan_to_json(k->plan_);
  Step first;
  first.cursor = CalibrationCursor{};
  first.activity = Activity::Work;
  first.write = [k, plan_json, id = *camera_id](Catalog& c, Step&) -> Status {
    const auto& p = k->plan_;
    auto session = c.create_session(
        "calibration",
        "PSF similarity calibration, lens state " + p.lens_state + (p.notes.empty() ? "" : ": " + p.notes),
        plan_json.dump(), id, std::nullopt);
    if (!session) return std::unexpected(session.error());
    std::vector<CalibrationPointXY> xy;
    for (const auto& pt : k->positions_) xy.push_back({pt.x_mm, pt.y_mm});
    auto run = create_calibration_run(c, *session, p.lens_state, plan_json.dump(), xy);
    if (!run) return std::unexpected(run.error());
    k->session_id_ = *session;  // the kind is dropped if the start does not commit
    k->run_id_ = *run;
    return {};
  };
  first.log.emplace_back("calibration_started", plan_json);
  first.adopt = [k](const DurableCursor& c) { k->cursor_ = c.as<CalibrationCursor>(); };
  return std::pair{std::move(kind), std::move(first)};
}

Result<std::unique_ptr<CalibrationKind>> CalibrationKind::restore(Catalog& catalog, Camera& camera, Plate* plate,
                                                                  LensOperator& lens, const CalibrationRunRow& open) {
  auto plan = calibration_plan_from_json(nlohmann::json::parse(open.plan_json, nullptr, false));
  if (!plan) return fail(plan.error().code, "calibration run " + std::to_string(open.id) + ": " + plan.error().message);
  auto cursor = CalibrationCursor::from_json(nlohmann::json::parse(open.cursor_json, nullptr, false));
  if (!cursor)
    return fail(cursor.error().code, "calibration run " + std::to_string(open.id) + ": " + cursor.error().message);
  std::unique_ptr<CalibrationKind> kind(new CalibrationKind(catalog, camera, plate, lens, *plan));
  kind->cursor_ = *cursor;
  kind->run_id_ = open.id;
  kind->session_id_ = open.session_id;
  kind->base_ = plan->locked.value_or(apply_request(plan->requested, ExposureSettings{}));
  lens.session_began(kind->name(), plan->lens_state);
  kind->lens_session_ = true;
  return kind;
}

Status CalibrationKind::persist(Catalog& catalog, const std::string& state, const nlohmann::json& cursor) {
  // The run's own states: it never waits on an operator.
  const std::string s = state == "awaiting_operator" ? "running" : state;
  return save_calibration_state(catalog, run_id_, s, cursor.dump());
}

Status CalibrationKind::prepare_devices() {
  if (!plate_) return fail(ErrorCode::BadInput, "this rig has no point-source plate");
  ExposureSettings e = base_;
  e.shutter_s = plan_.brackets_s.front();
  if (auto s = open_and_lock(camera_, e); !s) return s;
  if (auto s = plate_->open(); !s) return s;
  positioned_ = false;  // the plate position is unknown until it has homed
  lit_ = -1;
  return plate_->home();
}

void CalibrationKind::release_devices() {
  camera_.close();
  if (plate_) plate_->close();
  positioned_ = false;
  lit_ = -1;
}

void CalibrationKind::watch(const Interrupt* interrupt) {
  camera_.watch(interrupt);
  if (plate_) plate_->watch(interrupt);
}

Result<Step> CalibrationKind::answer(const std::string& method, const nlohmann::json&) {
  return fail(ErrorCode::BadInput,
              "a calibration run is open: '" + method + "' is for capture sessions (pause, resume or abort the run)");
}

void CalibrationKind::on_end() {
  if (plate_) (void)plate_->set_source(-1, 0);
  if (lens_session_) lens_.session_ended();
  lens_session_ = false;
}

Result<Step> CalibrationKind::work() {
  if (cursor_.point >= static_cast<int>(positions_.size())) return analyse();
  return shoot_frame();
}

Result<Step> CalibrationKind::shoot_frame() {
  const CalibrationCursor c = cursor_;
  const auto& pos = positions_[static_cast<size_t>(c.point)];
  if (!positioned_) {
    if (auto s = plate_->move_to(pos.x_mm, pos.y_mm); !s)
      return std::unexpected(s.error());  // returns once the plate reports idle there
    std::this_thread::sleep_for(std::chrono::milliseconds(plan_.settle_ms));
    positioned_ = true;
  }
  const bool is_dark = plan_.dark && c.slot == 0;
  const int exposure_idx = plan_.dark ? c.slot - 1 : c.slot;
  const int want_lit = is_dark ? 0 : 1;
  if (lit_ != want_lit) {
    if (auto s = is_dark ? plate_->set_source(-1, 0) : plate_->set_source(plan_.source, plan_.level); !s)
      return std::unexpected(s.error());
    lit_ = want_lit;
  }
  ExposureSettings e = base_;
  e.shutter_s = is_dark ? plan_.brackets_s.back() : plan_.brackets_s[static_cast<size_t>(exposure_idx)];
  if (auto s = camera_.lock(e); !s) return std::unexpected(s.error());
  const std::string stem = is_dark ? fmt::format("{}/frames/p{:03d}-dark", run_dir(), c.point)
                                   : fmt::format("{}/frames/p{:03d}-e{}", run_dir(), c.point, exposure_idx);
  // A frame shot before a crash but never committed was quarantined by reconcile: the name is free.
  auto taken = take_durable_shot(camera_, catalog_.root(), stem);
  if (!taken) return std::unexpected(taken.error());
  auto shot = std::make_shared<DurableShot>(std::move(*taken));
  CalibrationCursor next = c;
  if (++next.slot >= frames_per_point(plan_)) {
    next.slot = 0;
    ++next.point;
  }
  auto point_id = calibration_point_id(catalog_, run_id_, c.point);
  if (!point_id) return std::unexpected(point_id.error());
  auto shown = std::make_shared<nlohmann::json>();
  Step s;
  s.shot = true;
  s.boundary = next.slot == 0;  // a deferred pause lands between grid points
  s.cursor = next;
  s.activity = Activity::Work;
  s.write = [this, c, shot, is_dark, e, exposure_idx, point = *point_id, shown, next](Catalog& cat,
                                                                                      Step& st) -> Status {
    CaptureRow row;
    row.kind = is_dark ? "dark" : "psf";
    row.seq = c.point;
    auto id = insert_shot_rows(cat, *shot, row, {});
    if (!id) return std::unexpected(id.error());
    if (auto l = link_calibration_frame(cat, *id, point, exposure_idx); !l) return l;
    *shown = {{"capture_id", *id},
              {"path", shot->relative_path},
              {"kind", row.kind},
              {"point", c.point + 1},
              {"exposure_s", e.shutter_s}};
    st.announce.push_back({{"event", "calibration_frame"}, {"frame", *shown}, {"progress", progress_of(next)}});
    return {};
  };
  s.adopt = [this, shown](const DurableCursor& committed) {
    cursor_ = committed.as<CalibrationCursor>();
    if (cursor_.slot == 0) positioned_ = false;
    last_frame_ = *shown;
  };
  return s;
}

Result<Step> CalibrationKind::analyse() {
  if (plate_) (void)plate_->set_source(-1, 0);
  auto outcome = analyse_calibration_run(catalog_, run_id_, plan_, run_dir());
  auto result = std::make_shared<nlohmann::json>();
  if (outcome) {
    *result = {{"summary", outcome->summary},
               {"homography_rms_px", outcome->homography_rms_px},
               {"report_dir", outcome->report_dir},
               {"frames", outcome->frames}};
  } else {
    // The frames are safe and catalogued; the analysis can be re-run (`flarerig calibrate --reanalyse`).
    *result = {{"error", outcome.error().message}, {"report_dir", run_dir()}};
  }
  CalibrationCursor next = cursor_;
  next.analysed = true;
  Step s;
  s.boundary = true;
  s.cursor = next;
  s.activity = Activity::Finished;
  s.log.emplace_back(outcome ? "calibration_done" : "calibration_analysis_failed", *result);
  if (outcome)
    s.write = [this, o = *outcome](Catalog& cat, Step&) { return store_calibration_outcome(cat, run_id_, o); };
  s.announce.push_back({{"event", "calibration_done"}, {"result", *result}});
  s.adopt = [this, result](const DurableCursor& committed) {
    cursor_ = committed.as<CalibrationCursor>();
    result_ = *result;
  };
  return s;
}

nlohmann::json CalibrationKind::progress_of(const CalibrationCursor& c) const {
  const int per = frames_per_point(plan_), total = static_cast<int>(positions_.size()) * per;
  const int done = std::min(total, c.point * per + c.slot);
  nlohmann::json p = {{"point", std::min(c.point + 1, static_cast<int>(positions_.size()))},
                      {"points", positions_.size()},
                      {"frame", c.slot},
                      {"frames_per_point", per},
                      {"frames_done", done},
                      {"frames", total}};
  if (c.point < static_cast<int>(positions_.size()))
    p["plate_mm"] = {positions_[static_cast<size_t>(c.point)].x_mm, positions_[static_cast<size_t>(c.point)].y_mm};
  return p;
}

nlohmann::json CalibrationKind::prompt(EngineState state, const std::string& fault) const {
  if (state == EngineState::Suspended)
    return {{"kind", "fault"},
            {"text", "Device problem: " + fault +
                         ". Fix it (cable, power, plate), then resume: the run re-homes and moves back."},
            {"options", {"resume", "abort"}}};
  if (state == EngineState::Paused)
    return {
        {"kind", "paused"}, {"text", "Calibration run paused. Resume when ready."}, {"options", {"resume", "abort"}}};
  return nullptr;
}

nlohmann::json CalibrationKind::status() const {
  return {{"last_frame", last_frame_},
          {"result", result_},
          {"plan", calibration_plan_to_json(plan_)},
          {"cursor", cursor_.to_json()}};
}

}  // namespace flarerig
