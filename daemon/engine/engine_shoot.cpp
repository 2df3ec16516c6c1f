// The shooting steps: every shot is durable on disk before its row exists, and the row, its pair, its
// event and the advanced cursor commit in one transaction (a crash leaves the step to be shot again).
#include <fmt/format.h>

#include "daemon/capture/shot_recorder.h"
#include "daemon/catalog/progress.h"
#include "daemon/engine/engine.h"
#include "drivers/core/image_io.h"

namespace flarerig {
namespace {

std::string take_suffix(int take) { return take > 1 ? fmt::format("-t{}", take) : ""; }

}  // namespace

void CaptureEngine::step() {
  if (state_ != EngineState::Running || !plan_) return;
  switch (cursor_.phase) {
    case Phase::Gt: shoot_gt(); break;
    case Phase::Shoot: shoot_flare(); break;
    case Phase::ClosingGt: shoot_closing_gt(); break;
    default:
      state_ = EngineState::AwaitingOperator;  // an operator phase: nothing to shoot
      (void)save();
  }
}

void CaptureEngine::next_scene_or_done(Cursor& c) {
  const int scene = c.scene + 1;
  c = Cursor{};
  c.scene = scene;
  if (scene >= plan_->scenes) c.phase = Phase::Done;
}

void CaptureEngine::after_series() {
  // cursor_ has just advanced past the last shot of a series; decide what comes next.
  Cursor c = cursor_;
  if (c.phase == Phase::Shoot && c.shot >= plan_->shots) {
    c.degradation += 1;
    c.shot = 0;
    c.take = 1;
    c.degradation_id = 0;
    c.degradation_kind.clear();
    c.phase = c.degradation < plan_->degradations ? Phase::Degrade : plan_->closing_gt ? Phase::ClosingClean : Phase::Done;
    if (c.phase == Phase::Done) next_scene_or_done(c);
  }
  cursor_ = c;
  if (c.phase == Phase::Done) {
    auto tx = Transaction::begin(catalog_.db());
    state_ = EngineState::Done;
    (void)catalog_.end_session(session_id_, "done", "");
    (void)save();
    (void)catalog_.append_event(session_id_, "session_done", "{}");
    if (tx) (void)tx->commit();
    emit({{"event", "state"}, {"state", "done"}, {"progress", progress()}});
    return;
  }
  state_ = phase_needs_operator(c.phase) ? EngineState::AwaitingOperator : EngineState::Running;
  if (pause_requested_) {
    pause_requested_ = false;
    paused_from_ = state_;
    state_ = EngineState::Paused;
  }
  (void)save();
  emit({{"event", "state"}, {"state", to_string(state_)}, {"prompt", prompt()}, {"progress", progress()}});
}

void CaptureEngine::shoot_gt() {
  const std::string stem = fmt::format("{}/gt-{:02d}{}", scene_dir(), cursor_.gt_shot + 1, cursor_.gt_take > 1 ? fmt::format("-v{}", cursor_.gt_take) : "");
  auto shot = take_durable_shot(camera_, catalog_.root(), stem);
  if (!shot) { suspend(shot.error()); return; }
  auto sources = detect_light_sources(to_luminance(shot->frame.linear));
  Cursor next = cursor_;
  next.gt_shot += 1;
  const bool series_done = next.gt_shot >= plan_->gt_shots;
  if (series_done) next.phase = Phase::Degrade;
  CaptureRow row;
  row.scene_id = cursor_.scene_id;
  row.kind = "gt";
  row.seq = cursor_.gt_shot;
  row.take = std::max(1, cursor_.gt_take);
  RowId id = 0;
  auto committed = commit_shot(catalog_, *shot, row, sources, [&](RowId capture_id) -> Status {
    id = capture_id;
    if (cursor_.gt_shot == 0) next.gt_capture_id = capture_id;  // the first GT of a series is the reference
    if (auto s = save_as(next, series_done ? EngineState::AwaitingOperator : EngineState::Running); !s) return s;
    auto e = catalog_.append_event(session_id_, "shot", nlohmann::json{{"capture_id", capture_id}, {"kind", "gt"}, {"path", shot->relative_path}}.dump());
    if (!e) return std::unexpected(e.error());
    return {};
  });
  if (!committed) { suspend(committed.error()); return; }
  if (cursor_.gt_shot == 0) {
    gt_linear_ = shot->frame.linear;
    gt_exposure_ = shot->frame.metadata.exposure;
  }
  cursor_ = next;
  last_shot_ = {{"kind", "gt"}, {"path", shot->relative_path}, {"capture_id", id}, {"light_sources", sources.size()}};
  emit({{"event", "shot"}, {"shot", last_shot_}, {"progress", progress()}});
  if (series_done) {
    // If a regt interrupted a degradation, its shots continue with the new GT after re-applying it.
    after_series();
  }
}

void CaptureEngine::shoot_flare() {
  const std::string stem = fmt::format("{}/flare-d{:02d}-{}-{:02d}{}", scene_dir(), cursor_.degradation + 1, cursor_.degradation_kind,
                                       cursor_.shot + 1, take_suffix(cursor_.take));
  auto shot = take_durable_shot(camera_, catalog_.root(), stem);
  if (!shot) { suspend(shot.error()); return; }
  auto check = check_static(gt_linear_, shot->frame.linear, plan_->check, &gt_exposure_, &shot->frame.metadata.exposure);
  StaticCheckResult result;
  if (check) {
    result = *check;
  } else {
    result.is_static = false;  // an unreadable or all-dark frame is kept and rejected, never paired as good
    result.reason = "static check failed: " + check.error().message;
  }
  auto sources = detect_light_sources(to_luminance(shot->frame.linear));
  Cursor next = cursor_;
  if (result.is_static) {
    next.shot += 1;
    next.take = 1;
  } else {
    next.awaiting_decision = true;
    next.rejected_reason = result.reason;
  }
  CaptureRow row;
  row.scene_id = cursor_.scene_id;
  row.degradation_id = cursor_.degradation_id;
  row.kind = "flare";
  row.seq = cursor_.shot;
  row.take = cursor_.take;
  row.status = result.is_static ? "ok" : "rejected";
  RowId id = 0, pair_id = 0;
  auto committed = commit_shot(catalog_, *shot, row, sources, [&](RowId capture_id) -> Status {
    id = capture_id;
    PairRow pair{cursor_.gt_capture_id, capture_id, result.dx, result.dy, result.rotation_deg, std::clamp(result.confidence, 0.0, 1.0),
                 result.scene_change, result.settings_match, result.is_static ? "accepted" : "rejected", result.reason, ""};
    auto p = catalog_.insert_pair(pair);
    if (!p) return std::unexpected(p.error());
    pair_id = *p;
    const bool more_in_series = result.is_static ? next.shot < plan_->shots : true;
    if (auto s = save_as(next, more_in_series && result.is_static ? EngineState::Running : EngineState::AwaitingOperator); !s) return s;
    auto e = catalog_.append_event(session_id_, "shot", nlohmann::json{{"capture_id", capture_id}, {"pair_id", *p}, {"kind", "flare"},
                                                                       {"verdict", pair.verdict}, {"reason", pair.reason}}.dump());
    if (!e) return std::unexpected(e.error());
    return {};
  });
  if (!committed) { suspend(committed.error()); return; }
  cursor_ = next;
  last_shot_ = {{"kind", "flare"}, {"path", shot->relative_path}, {"capture_id", id}, {"pair_id", pair_id},
                {"degradation", cursor_.degradation_kind}, {"accepted", result.is_static}, {"dx", result.dx}, {"dy", result.dy},
                {"rotation_deg", result.rotation_deg}, {"confidence", result.confidence}, {"scene_change", result.scene_change},
                {"reason", result.reason}};
  emit({{"event", "shot"}, {"shot", last_shot_}, {"progress", progress()}});
  if (!result.is_static) {
    state_ = EngineState::AwaitingOperator;
    emit({{"event", "state"}, {"state", to_string(state_)}, {"prompt", prompt()}, {"progress", progress()}});
    return;
  }
  if (cursor_.shot >= plan_->shots) after_series();
}

void CaptureEngine::shoot_closing_gt() {
  const std::string stem = fmt::format("{}/gt-closing{}", scene_dir(), take_suffix(cursor_.take));
  auto shot = take_durable_shot(camera_, catalog_.root(), stem);
  if (!shot) { suspend(shot.error()); return; }
  auto check = check_static(gt_linear_, shot->frame.linear, plan_->check, &gt_exposure_, &shot->frame.metadata.exposure);
  const bool same = check && check->is_static;
  auto sources = detect_light_sources(to_luminance(shot->frame.linear));
  Cursor next = cursor_;
  next_scene_or_done(next);
  CaptureRow row;
  row.scene_id = cursor_.scene_id;
  row.kind = "gt";
  row.seq = plan_->gt_shots;  // after the opening series
  row.take = cursor_.take;
  row.status = same ? "ok" : "rejected";
  nlohmann::json verdict = {{"kind", "closing_gt"}, {"path", shot->relative_path}, {"scene_unchanged", same},
                            {"reason", check ? check->reason : check.error().message}};
  if (check) { verdict["dx"] = check->dx; verdict["dy"] = check->dy; verdict["scene_change"] = check->scene_change; }
  auto committed = commit_shot(catalog_, *shot, row, sources, [&](RowId capture_id) -> Status {
    verdict["capture_id"] = capture_id;
    if (auto s = save_as(next, next.phase == Phase::Done ? EngineState::Done : EngineState::AwaitingOperator); !s) return s;
    auto e = catalog_.append_event(session_id_, "closing_gt", verdict.dump());
    if (!e) return std::unexpected(e.error());
    return {};
  });
  if (!committed) { suspend(committed.error()); return; }
  last_shot_ = verdict;
  emit({{"event", "shot"}, {"shot", last_shot_}, {"progress", progress()}});
  cursor_ = next;
  cursor_.phase = next.phase;
  if (cursor_.phase == Phase::Done) {
    Cursor done = cursor_;
    cursor_ = done;
    state_ = EngineState::Done;
    (void)catalog_.end_session(session_id_, "done", "");
    (void)save();
    (void)catalog_.append_event(session_id_, "session_done", "{}");
    emit({{"event", "state"}, {"state", "done"}, {"progress", progress()}});
    return;
  }
  state_ = EngineState::AwaitingOperator;
  (void)save();
  emit({{"event", "state"}, {"state", to_string(state_)}, {"prompt", prompt()}, {"progress", progress()}});
}

}  // namespace flarerig
