// The capture kind's shooting steps: the shot is durable on disk before its step exists, and its row,
// pair, event and the advanced cursor commit in one transaction (a crash leaves the step to be shot again).
#include <fmt/format.h>

#include "daemon/capture/shot_recorder.h"
#include "daemon/engine/capture_kind.h"
#include "drivers/core/image_io.h"

namespace flarerig {
namespace {

std::string take_suffix(int take) { return take > 1 ? fmt::format("-t{}", take) : ""; }

}  // namespace

std::string CaptureKind::scene_dir(const Cursor& c) const { return fmt::format("sessions/s{:04d}/scene-{:02d}", session_id_, c.scene + 1); }

Result<Step> CaptureKind::work() {
  switch (cursor_.phase) {
    case Phase::Gt: return shoot_gt();
    case Phase::Shoot: return shoot_flare();
    case Phase::ClosingGt: return shoot_closing_gt();
    default: return fail(ErrorCode::Internal, "the capture session has nothing to shoot in phase " + to_string(cursor_.phase));
  }
}

Result<Step> CaptureKind::shoot_gt() {
  if (!settings_checked_)
    if (auto s = prepare_devices(); !s) return std::unexpected(s.error());  // lock + read back before every GT series
  const Cursor c = cursor_;
  const std::string stem = fmt::format("{}/gt-{:02d}{}", scene_dir(c), c.gt_shot + 1, c.gt_take > 1 ? fmt::format("-v{}", c.gt_take) : "");
  auto taken = take_durable_shot(camera_, catalog_.root(), stem);
  if (!taken) return std::unexpected(taken.error());
  auto shot = std::make_shared<DurableShot>(std::move(*taken));
  auto sources = detect_light_sources(to_luminance(shot->frame.linear));
  auto shown = std::make_shared<nlohmann::json>();
  Step s;
  s.shot = true;
  s.write = [this, c, shot, sources, shown](Catalog& cat, Step& st) -> Status {
    CaptureRow row;
    row.scene_id = c.scene_id;
    row.kind = "gt";
    row.seq = c.gt_shot;
    row.take = std::max(1, c.gt_take);
    auto id = insert_shot_rows(cat, *shot, row, sources);
    if (!id) return std::unexpected(id.error());
    const Cursor next = after_gt_shot(plan_, c, *id);
    st.cursor = cursor_to_json(next);
    st.activity = activity_of(next);
    st.boundary = next.phase != Phase::Gt;
    *shown = {{"kind", "gt"}, {"path", shot->relative_path}, {"capture_id", *id}, {"light_sources", sources.size()}};
    st.log.emplace_back("shot", nlohmann::json{{"capture_id", *id}, {"kind", "gt"}, {"path", shot->relative_path}});
    st.announce.push_back({{"event", "shot"}, {"shot", *shown}, {"progress", progress_of(next)}});
    return {};
  };
  s.adopt = [this, c, shot, shown](const nlohmann::json& committed) {
    cursor_ = *cursor_from_json(committed);
    if (c.gt_shot == 0) {
      gt_linear_ = shot->frame.linear;
      gt_exposure_ = shot->frame.metadata.exposure;
    }
    last_shot_ = *shown;
  };
  return s;
}

Result<Step> CaptureKind::shoot_flare() {
  const Cursor c = cursor_;
  const std::string stem = fmt::format("{}/flare-d{:02d}-{}-{:02d}{}", scene_dir(c), c.degradation + 1, c.degradation_kind, c.shot + 1, take_suffix(c.take));
  auto taken = take_durable_shot(camera_, catalog_.root(), stem);
  if (!taken) return std::unexpected(taken.error());
  auto shot = std::make_shared<DurableShot>(std::move(*taken));
  auto check = check_static(gt_linear_, shot->frame.linear, plan_.check, &gt_exposure_, &shot->frame.metadata.exposure);
  StaticCheckResult result;
  if (check) {
    result = *check;
  } else {
    result.is_static = false;  // an unreadable or all-dark frame is kept and rejected, never paired as good
    result.reason = "static check failed: " + check.error().message;
  }
  auto sources = detect_light_sources(to_luminance(shot->frame.linear));
  auto shown = std::make_shared<nlohmann::json>();
  Step s;
  s.shot = true;
  s.write = [this, c, shot, sources, result, shown](Catalog& cat, Step& st) -> Status {
    CaptureRow row;
    row.scene_id = c.scene_id;
    row.degradation_id = c.degradation_id;
    row.kind = "flare";
    row.seq = c.shot;
    row.take = c.take;
    row.status = result.is_static ? "ok" : "rejected";
    auto id = insert_shot_rows(cat, *shot, row, sources);
    if (!id) return std::unexpected(id.error());
    PairRow pair{c.gt_capture_id, *id, result.dx, result.dy, result.rotation_deg, std::clamp(result.confidence, 0.0, 1.0),
                 result.scene_change, result.settings_match, result.is_static ? "accepted" : "rejected", result.reason, ""};
    auto p = cat.insert_pair(pair);
    if (!p) return std::unexpected(p.error());
    const Cursor next = after_flare_shot(plan_, c, result.is_static, result.reason, result.dx, result.dy);
    st.cursor = cursor_to_json(next);
    st.activity = activity_of(next);
    st.boundary = result.is_static && next.phase != Phase::Shoot;
    *shown = {{"kind", "flare"}, {"path", shot->relative_path}, {"capture_id", *id}, {"pair_id", *p}, {"degradation", c.degradation_kind},
              {"accepted", result.is_static}, {"dx", result.dx}, {"dy", result.dy}, {"rotation_deg", result.rotation_deg},
              {"confidence", result.confidence}, {"scene_change", result.scene_change}, {"reason", result.reason},
              {"same_motion_again", next.same_motion_rejects > 1}};
    st.log.emplace_back("shot", nlohmann::json{{"capture_id", *id}, {"pair_id", *p}, {"kind", "flare"}, {"verdict", pair.verdict}, {"reason", pair.reason}});
    st.announce.push_back({{"event", "shot"}, {"shot", *shown}, {"progress", progress_of(next)}});
    return {};
  };
  s.adopt = [this, shown](const nlohmann::json& committed) {
    cursor_ = *cursor_from_json(committed);
    last_shot_ = *shown;
  };
  return s;
}

Result<Step> CaptureKind::shoot_closing_gt() {
  const Cursor c = cursor_;
  auto taken = take_durable_shot(camera_, catalog_.root(), fmt::format("{}/gt-closing{}", scene_dir(c), take_suffix(c.take)));
  if (!taken) return std::unexpected(taken.error());
  auto shot = std::make_shared<DurableShot>(std::move(*taken));
  auto check = check_static(gt_linear_, shot->frame.linear, plan_.check, &gt_exposure_, &shot->frame.metadata.exposure);
  const bool same = check && check->is_static;
  auto sources = detect_light_sources(to_luminance(shot->frame.linear));
  auto verdict = std::make_shared<nlohmann::json>(nlohmann::json{
      {"kind", "closing_gt"}, {"path", shot->relative_path}, {"scene_unchanged", same}, {"reason", check ? check->reason : check.error().message}});
  if (check) {
    (*verdict)["dx"] = check->dx;
    (*verdict)["dy"] = check->dy;
    (*verdict)["scene_change"] = check->scene_change;
  }
  Step s;
  s.shot = true;
  s.boundary = true;
  const Cursor next = after_closing_gt(plan_, c);
  s.cursor = cursor_to_json(next);
  s.activity = activity_of(next);
  s.write = [this, c, shot, sources, same, verdict, next](Catalog& cat, Step& st) -> Status {
    CaptureRow row;
    row.scene_id = c.scene_id;
    row.kind = "gt";
    row.seq = plan_.gt_shots;  // after the opening series
    row.take = c.take;
    row.status = same ? "ok" : "rejected";
    auto id = insert_shot_rows(cat, *shot, row, sources);
    if (!id) return std::unexpected(id.error());
    (*verdict)["capture_id"] = *id;
    st.log.emplace_back("closing_gt", *verdict);
    st.announce.push_back({{"event", "shot"}, {"shot", *verdict}, {"progress", progress_of(next)}});
    return {};
  };
  s.adopt = [this, verdict](const nlohmann::json& committed) {
    cursor_ = *cursor_from_json(committed);
    last_shot_ = *verdict;
  };
  return s;
}

}  // namespace flarerig
