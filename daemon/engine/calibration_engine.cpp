#include "daemon/engine/calibration_engine.h"

#include <chrono>
#include <thread>

#include <fmt/format.h>

#include "daemon/capture/shot_recorder.h"
#include "daemon/catalog/calibration_store.h"
#include "daemon/catalog/progress.h"
#include "daemon/engine/calibration_analysis.h"
#include "daemon/engine/session_log.h"

namespace flarerig {
namespace {

Error illegal(const std::string& what, EngineState s) {
  return {ErrorCode::BadInput, fmt::format("cannot {} while the calibration run is {}", what, to_string(s)), false};
}

std::string persisted(EngineState s) {
  switch (s) {
    case EngineState::Paused: return "paused";
    case EngineState::Suspended: return "suspended";
    case EngineState::Done: return "done";
    case EngineState::Aborted: return "aborted";
    default: return "running";
  }
}

}  // namespace

CalibrationEngine::CalibrationEngine(Catalog& catalog, Camera& camera, Plate* plate, LensOperator& lens, EventSink sink)
    : catalog_(catalog), camera_(camera), plate_(plate), lens_(lens), sink_(std::move(sink)) {}

void CalibrationEngine::emit(nlohmann::json event) {
  event["mode"] = "calibration";
  event["session_id"] = session_id_;
  event["calibration_run_id"] = run_id_;
  if (plan_) event["lens_state"] = plan_->lens_state;
  event["at"] = utc_now_iso8601();
  if (sink_) sink_(event);
}

Status CalibrationEngine::save() {
  return save_calibration_state(catalog_, run_id_, persisted(state_), calibration_cursor_to_json(cursor_).dump());
}

std::string CalibrationEngine::run_dir() const { return fmt::format("calibrations/c{:04d}", run_id_); }

nlohmann::json CalibrationEngine::progress() const {
  if (!plan_) return nullptr;
  const int per = frames_per_point(*plan_), total = static_cast<int>(positions_.size()) * per;
  const int done = std::min(total, cursor_.point * per + cursor_.slot);
  nlohmann::json p = {{"point", std::min(cursor_.point + 1, static_cast<int>(positions_.size()))}, {"points", positions_.size()},
                      {"frame", cursor_.slot}, {"frames_per_point", per}, {"frames_done", done}, {"frames", total}};
  if (cursor_.point < static_cast<int>(positions_.size()))
    p["plate_mm"] = {positions_[static_cast<size_t>(cursor_.point)].x_mm, positions_[static_cast<size_t>(cursor_.point)].y_mm};
  return p;
}

nlohmann::json CalibrationEngine::status() const {
  nlohmann::json s = {{"mode", "calibration"}, {"state", to_string(state_)}, {"session_id", session_id_}, {"calibration_run_id", run_id_},
                      {"progress", progress()}, {"last_frame", last_frame_}, {"result", result_},
                      {"fault", fault_.empty() ? nlohmann::json(nullptr) : nlohmann::json(fault_)}};
  if (plan_) s["lens_state"] = plan_->lens_state;
  if (!end_reason_.empty()) s["reason"] = end_reason_;
  return s;
}

Status CalibrationEngine::prepare_devices() {
  if (!plate_) return fail(ErrorCode::BadInput, "this rig has no point-source plate: start flarerigd with --plate SPEC (or --sim)");
  if (auto s = camera_.open(); !s) return s;
  ExposureSettings e = base_;
  e.shutter_s = plan_->brackets_s.front();
  if (auto s = camera_.lock(e); !s) return s;
  if (auto s = plate_->open(); !s) return s;
  if (auto s = plate_->home(); !s) return s;
  positioned_ = false;
  lit_ = -1;
  return {};
}

Status CalibrationEngine::start(const CalibrationPlan& plan) {
  if (active()) return std::unexpected(illegal("start a calibration run", state_));
  if (auto open = load_open_session(catalog_); !open) return std::unexpected(open.error());
  else if (*open) return fail(ErrorCode::BadInput, fmt::format("capture session {} of this dataset is still open: finish or abort it first", (*open)->session_id));
  plan_ = plan;
  positions_ = plan_positions(plan);
  if (auto s = camera_.open(); !s) return s;
  auto current = camera_.settings();
  if (!current) return std::unexpected(current.error());
  auto info = camera_.info();
  if (!info) return std::unexpected(info.error());
  base_ = plan.settings.value_or(*current);
  plan_->settings = base_;
  lens_.enter_calibration_lab(plan.lens_state);
  if (auto s = prepare_devices(); !s) { lens_.leave_calibration_lab(); plan_.reset(); return s; }
  auto camera_id = catalog_.ensure_camera(info->model, info->serial);
  if (!camera_id) return std::unexpected(camera_id.error());

  std::vector<CalibrationPointXY> xy;
  for (const auto& p : positions_) xy.push_back({p.x_mm, p.y_mm});
  const std::string plan_json = calibration_plan_to_json(*plan_).dump();
  auto tx = Transaction::begin(catalog_.db());
  if (!tx) return std::unexpected(tx.error());
  auto session = catalog_.create_session("calibration", "PSF similarity calibration, lens state " + plan.lens_state + (plan.notes.empty() ? "" : ": " + plan.notes),
                                         plan_json, *camera_id, std::nullopt);
  if (!session) return std::unexpected(session.error());
  auto run = create_calibration_run(catalog_, *session, plan.lens_state, plan_json, xy);
  if (!run) return std::unexpected(run.error());
  session_id_ = *session;
  run_id_ = *run;
  cursor_ = {};
  pause_requested_ = false;
  fault_.clear();
  end_reason_.clear();
  last_frame_ = nullptr;
  result_ = nullptr;
  state_ = EngineState::Running;
  if (auto s = save(); !s) return s;
  if (auto e = catalog_.append_event(session_id_, "calibration_started", plan_json); !e) return std::unexpected(e.error());
  if (auto c = tx->commit(); !c) return c;
  emit({{"event", "state"}, {"state", to_string(state_)}, {"progress", progress()}});
  return {};
}

Status CalibrationEngine::restore() {
  auto open = load_open_calibration(catalog_);
  if (!open) return std::unexpected(open.error());
  if (!*open) return {};
  auto plan = calibration_plan_from_json(nlohmann::json::parse((*open)->plan_json, nullptr, false));
  if (!plan) return fail(plan.error().code, "calibration run " + std::to_string((*open)->id) + ": " + plan.error().message);
  auto cursor = calibration_cursor_from_json(nlohmann::json::parse((*open)->cursor_json, nullptr, false));
  if (!cursor) return std::unexpected(cursor.error());
  plan_ = *plan;
  positions_ = plan_positions(*plan_);
  base_ = plan_->settings.value_or(ExposureSettings{});
  cursor_ = *cursor;
  run_id_ = (*open)->id;
  session_id_ = (*open)->session_id;
  const std::string st = (*open)->state;
  state_ = st == "paused" ? EngineState::Paused : st == "suspended" ? EngineState::Suspended : EngineState::Running;
  lens_.enter_calibration_lab(plan_->lens_state);
  if (auto s = prepare_devices(); !s) suspend(s.error());
  (void)catalog_.append_event(session_id_, "calibration_restored", nlohmann::json{{"state", to_string(state_)}, {"cursor", calibration_cursor_to_json(cursor_)}}.dump());
  emit({{"event", "state"}, {"state", to_string(state_)}, {"progress", progress()}, {"restored", true}});
  return {};
}

Status CalibrationEngine::pause(bool immediate) {
  if (state_ != EngineState::Running) return std::unexpected(illegal("pause", state_));
  if (!immediate && cursor_.slot > 0) {
    pause_requested_ = true;  // at the end of this grid point
    emit({{"event", "pause_requested"}, {"progress", progress()}});
    return {};
  }
  state_ = EngineState::Paused;
  if (auto s = save(); !s) return s;
  (void)catalog_.append_event(session_id_, "paused", "{}");
  emit({{"event", "state"}, {"state", to_string(state_)}, {"progress", progress()}});
  return {};
}

Status CalibrationEngine::resume() {
  if (state_ == EngineState::Suspended) {
    camera_.close();
    if (plate_) plate_->close();
    if (auto s = prepare_devices(); !s) {
      fault_ = s.error().message;
      return fail(s.error().code, "still failing: " + s.error().message, s.error().retryable);
    }
    fault_.clear();
  } else if (state_ != EngineState::Paused) {
    return std::unexpected(illegal("resume", state_));
  }
  pause_requested_ = false;
  state_ = EngineState::Running;
  if (auto s = save(); !s) return s;
  (void)catalog_.append_event(session_id_, "resumed", "{}");
  emit({{"event", "state"}, {"state", to_string(state_)}, {"progress", progress()}});
  return {};
}

Status CalibrationEngine::abort(const std::string& reason) {
  if (!active()) return std::unexpected(illegal("abort", state_));
  if (reason.empty()) return fail(ErrorCode::BadInput, "an abort needs a reason (it is stored with the run)");
  const EngineState before = state_;
  state_ = EngineState::Aborted;  // what save() writes inside the abort's transaction
  if (auto s = commit_abort(catalog_, session_id_, reason, [&] { return save(); }); !s) {
    state_ = before;  // nothing was written: the session is still open
    return s;
  }
  end_reason_ = reason;
  if (plate_) (void)plate_->set_source(-1, 0);
  lens_.leave_calibration_lab();
  emit({{"event", "state"}, {"state", to_string(state_)}, {"reason", reason}, {"progress", progress()}});
  return {};
}

void CalibrationEngine::suspend(const Error& e) {
  fault_ = e.message;
  state_ = EngineState::Suspended;
  record_suspend(catalog_, session_id_, e, [&] { return save(); });
  emit({{"event", "state"}, {"state", to_string(state_)}, {"fault", fault_}, {"progress", progress()}});
}

Status CalibrationEngine::shoot_frame() {
  const auto& pos = positions_[static_cast<size_t>(cursor_.point)];
  if (!positioned_) {
    if (auto s = plate_->move_to(pos.x_mm, pos.y_mm); !s) return s;  // returns once the plate reports idle there
    std::this_thread::sleep_for(std::chrono::milliseconds(plan_->settle_ms));
    positioned_ = true;
  }
  const bool is_dark = plan_->dark && cursor_.slot == 0;
  const int exposure_idx = plan_->dark ? cursor_.slot - 1 : cursor_.slot;
  const int want_lit = is_dark ? 0 : 1;
  if (lit_ != want_lit) {
    if (auto s = is_dark ? plate_->set_source(-1, 0) : plate_->set_source(plan_->source, plan_->level); !s) return s;
    lit_ = want_lit;
  }
  ExposureSettings e = base_;
  e.shutter_s = is_dark ? plan_->brackets_s.back() : plan_->brackets_s[static_cast<size_t>(exposure_idx)];
  if (auto s = camera_.lock(e); !s) return s;
  const std::string stem = is_dark ? fmt::format("{}/frames/p{:03d}-dark", run_dir(), cursor_.point) : fmt::format("{}/frames/p{:03d}-e{}", run_dir(), cursor_.point, exposure_idx);
  // A frame shot before a crash but never committed was quarantined by reconcile: the name is free.
  auto shot = take_durable_shot(camera_, catalog_.root(), stem);
  if (!shot) return std::unexpected(shot.error());
  CaptureRow row;
  row.kind = is_dark ? "dark" : "psf";
  row.seq = cursor_.point;
  row.exposure = e;
  CalibrationCursor next = cursor_;
  if (++next.slot >= frames_per_point(*plan_)) { next.slot = 0; ++next.point; }
  auto point_id = calibration_point_id(catalog_, run_id_, cursor_.point);
  if (!point_id) return std::unexpected(point_id.error());
  auto id = commit_shot(catalog_, *shot, row, {}, [&](RowId capture_id) -> Status {
    if (auto s = link_calibration_frame(catalog_, capture_id, *point_id, exposure_idx); !s) return s;
    return save_calibration_state(catalog_, run_id_, "running", calibration_cursor_to_json(next).dump());
  });
  if (!id) return std::unexpected(id.error());
  last_frame_ = {{"capture_id", *id}, {"path", shot->relative_path}, {"kind", row.kind}, {"point", cursor_.point + 1}, {"exposure_s", e.shutter_s}};
  cursor_ = next;
  if (next.slot == 0) positioned_ = false;
  emit({{"event", "calibration_frame"}, {"frame", last_frame_}, {"progress", progress()}});
  return {};
}

void CalibrationEngine::finish() {
  emit({{"event", "calibration_analysing"}, {"progress", progress()}});
  if (plate_) (void)plate_->set_source(-1, 0);
  auto outcome = analyse_calibration_run(catalog_, run_id_, *plan_, run_dir());
  auto tx = Transaction::begin(catalog_.db());
  if (!tx) { suspend(tx.error()); return; }
  if (outcome) {
    result_ = {{"summary", outcome->summary}, {"homography_rms_px", outcome->homography_rms_px}, {"report_dir", outcome->report_dir}, {"frames", outcome->frames}};
  } else {
    // The frames are safe and catalogued; the analysis can be re-run offline (`flarerig psf analyze`).
    result_ = {{"error", outcome.error().message}, {"report_dir", run_dir()}};
  }
  (void)catalog_.append_event(session_id_, outcome ? "calibration_done" : "calibration_analysis_failed", result_.dump());
  (void)catalog_.end_session(session_id_, "done", "");
  state_ = EngineState::Done;
  (void)save();
  if (auto c = tx->commit(); !c) { suspend(c.error()); return; }
  lens_.leave_calibration_lab();
  emit({{"event", "calibration_done"}, {"result", result_}});
  emit({{"event", "state"}, {"state", to_string(state_)}, {"progress", progress()}});
}

void CalibrationEngine::step() {
  if (state_ != EngineState::Running) return;
  if (cursor_.point >= static_cast<int>(positions_.size())) { finish(); return; }
  if (auto s = shoot_frame(); !s) { suspend(s.error()); return; }
  if (cursor_.point >= static_cast<int>(positions_.size())) { finish(); return; }
  if (pause_requested_ && cursor_.slot == 0) {
    pause_requested_ = false;
    state_ = EngineState::Paused;
    (void)save();
    (void)catalog_.append_event(session_id_, "paused", "{}");
    emit({{"event", "state"}, {"state", to_string(state_)}, {"progress", progress()}});
  }
}

}  // namespace flarerig
