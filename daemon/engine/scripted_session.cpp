// The scripted session loop; each shot goes through take_durable_shot + one commit_shot transaction.
#include "daemon/capture/scripted_session.h"

#include <fmt/format.h>

#include <nlohmann/json.hpp>

#include "daemon/capture/shot_recorder.h"
#include "drivers/core/image_io.h"

namespace flarerig {

Result<ScriptedSessionResult> run_scripted_session(Catalog& catalog, Camera& camera, LensOperator& lens, const ScriptedPlan& plan,
                                                   const std::function<void(const ShotOutcome&)>& on_shot) {
  if (plan.scenes < 1 || plan.gt_shots < 1 || plan.shots_per_degradation < 1)
    return fail(ErrorCode::BadInput, "a plan needs at least one scene, one GT shot and one shot per degradation");
  if (auto s = camera.open(); !s) return std::unexpected(s.error());
  auto info = camera.info();
  if (!info) return std::unexpected(info.error());
  auto settings = camera.settings();
  if (!settings) return std::unexpected(settings.error());
  if (auto s = camera.lock(*settings); !s) return std::unexpected(s.error());
  auto locked = camera.settings();
  if (!locked) return std::unexpected(locked.error());
  if (!(*locked == *settings))
    return fail(ErrorCode::Protocol, "camera did not keep the locked settings: " + describe_settings_difference(*settings, *locked));

  auto camera_id = catalog.ensure_camera(info->model, info->serial);
  if (!camera_id) return std::unexpected(camera_id.error());
  nlohmann::json plan_json = {{"scenes", plan.scenes}, {"degradations", plan.degradations}, {"gt_shots", plan.gt_shots},
                              {"shots", plan.shots_per_degradation}, {"mode", "scripted"}};
  auto session = catalog.create_session(plan.operator_name, plan.notes, plan_json.dump(), *camera_id, std::nullopt);
  if (!session) return std::unexpected(session.error());
  ScriptedSessionResult result;
  result.session_id = *session;
  const std::string session_dir = fmt::format("sessions/s{:04d}", *session);

  for (int sc = 0; sc < plan.scenes; ++sc) {
    lens.start_scene(sc);
    lens.clean_lens();
    auto scene = catalog.add_scene(*session, sc, fmt::format("scene {}", sc + 1));
    if (!scene) return std::unexpected(scene.error());
    const std::string scene_dir = fmt::format("{}/scene-{:02d}", session_dir, sc + 1);
    // Ground truth: clean protective glass.
    Frame gt_frame;
    RowId gt_id = 0;
    std::vector<LightSource> gt_sources;
    for (int g = 0; g < plan.gt_shots; ++g) {
      auto shot = take_durable_shot(camera, catalog.root(), fmt::format("{}/gt-{:02d}", scene_dir, g + 1));
      if (!shot) return std::unexpected(shot.error());
      auto sources = detect_light_sources(to_luminance(shot->frame.linear));
      CaptureRow row;
      row.scene_id = *scene;
      row.kind = "gt";
      row.seq = g;
      auto id = commit_shot(catalog, *shot, row, sources);
      if (!id) return std::unexpected(id.error());
      if (g == 0) { gt_frame = shot->frame; gt_id = *id; gt_sources = sources; }
      ShotOutcome out{sc, "gt", "", shot->relative_path, *id, true, {}};
      if (on_shot) on_shot(out);
      result.shots.push_back(out);
    }
    for (size_t d = 0; d < plan.degradations.size(); ++d) {
      const std::string& kind = plan.degradations[d];
      lens.apply_degradation(kind, static_cast<int>(d));
      auto deg = catalog.add_degradation(*scene, static_cast<int>(d), kind, "scripted " + kind);
      if (!deg) return std::unexpected(deg.error());
      for (int k = 0; k < plan.shots_per_degradation; ++k) {
        auto shot = take_durable_shot(camera, catalog.root(),
                                      fmt::format("{}/flare-d{:02d}-{}-{:02d}", scene_dir, d + 1, kind, k + 1));
        if (!shot) return std::unexpected(shot.error());
        auto check = check_static(gt_frame.linear, shot->frame.linear, plan.check, &gt_frame.metadata.exposure,
                                  &shot->frame.metadata.exposure);
        if (!check) return std::unexpected(check.error());
        CaptureRow row;
        row.scene_id = *scene;
        row.degradation_id = *deg;
        row.kind = "flare";
        row.seq = k;
        row.status = check->is_static ? "ok" : "rejected";
        auto sources = detect_light_sources(to_luminance(shot->frame.linear));
        auto id = commit_shot(catalog, *shot, row, sources, [&](RowId capture_id) -> Status {
          PairRow pair{gt_id, capture_id, check->dx, check->dy, check->rotation_deg, check->confidence, check->scene_change,
                       check->settings_match, check->is_static ? "accepted" : "rejected", check->reason, ""};
          auto p = catalog.insert_pair(pair);
          if (!p) return std::unexpected(p.error());
          nlohmann::json ev = {{"capture_id", capture_id}, {"pair_id", *p}, {"verdict", pair.verdict}, {"reason", pair.reason}};
          auto e = catalog.append_event(*session, "shot", ev.dump());
          if (!e) return std::unexpected(e.error());
          return {};
        });
        if (!id) return std::unexpected(id.error());
        ShotOutcome out{sc, "flare", kind, shot->relative_path, *id, check->is_static, *check};
        if (on_shot) on_shot(out);
        result.shots.push_back(out);
      }
    }
  }
  if (auto s = catalog.end_session(*session, "done", ""); !s) return std::unexpected(s.error());
  return result;
}

}  // namespace flarerig
