// What the operator sees of a capture session: the pending prompt, the position in the plan, and at the
// end a summary counted from the catalogue (accepted / rejected with reasons, worst shift, bytes, next step).
#include <fmt/format.h>

#include "daemon/catalog/rejection_cause.h"
#include "daemon/engine/kinds/capture/capture_kind.h"

namespace flarerig {

nlohmann::json CaptureKind::progress_of(const Cursor& c) const {
  const int scene = std::min(c.scene + 1, plan_.scenes);
  const int deg = std::min(c.degradation + 1, plan_.degradations);
  const int shot = std::min(c.shot + 1, plan_.shots);
  if (c.phase == Phase::Done)
    return {{"scene", plan_.scenes},
            {"scenes", plan_.scenes},
            {"phase", "done"},
            {"line", fmt::format("all {} scene(s) done", plan_.scenes)}};
  return {{"scene", scene},
          {"scenes", plan_.scenes},
          {"degradation", deg},
          {"degradations", plan_.degradations},
          {"shot", shot},
          {"shots", plan_.shots},
          {"phase", to_string(c.phase)},
          {"line", fmt::format("scene {}/{} · degradation {}/{} · shot {}/{}", scene, plan_.scenes, deg,
                               plan_.degradations, shot, plan_.shots)}};
}

nlohmann::json CaptureKind::prompt(EngineState state, const std::string& fault) const {
  const int s = cursor_.scene + 1, d = cursor_.degradation + 1;
  if (state == EngineState::Suspended)
    return {{"kind", "fault"},
            {"text", "Device problem: " + fault + ". Fix it (cable, power, disk space), then resume."},
            {"options", {"resume", "abort"}}};
  if (state == EngineState::Paused)
    return {
        {"kind", "paused"},
        {"text",
         "Paused: nothing is being shot (a shot cut short by pause --now is shot again on resume). Resume when ready."},
        {"options", {"resume", "abort"}}};
  if (state != EngineState::AwaitingOperator) return nullptr;
  if (cursor_.awaiting_decision && cursor_.same_motion_rejects > 1)
    return {
        {"kind", "rejected"},
        {"text",
         fmt::format(
             "Shot {}/{} of degradation {} was rejected again with the same motion ({:+.2f}, {:+.2f}) px: the camera "
             "really moved, so a retake cannot pair with this GT. regt = re-clean and re-shoot the GT (the shots "
             "so far stay paired with the old one); skip = go on without this shot.",
             cursor_.shot + 1, plan_.shots, d, cursor_.last_reject_dx, cursor_.last_reject_dy)},
        {"options", {"regt", "skip", "retake"}},
        {"default", "regt"},
        {"camera_moved", true}};
  if (cursor_.awaiting_decision && cursor_.undetermined)
    return {
        {"kind", "undetermined"},
        {"text",
         fmt::format("Shot {}/{} of degradation {}: the static check could not tell whether the camera moved ({}). {}. "
                     "retake = shoot it again; skip = go on without it; regt = re-clean and re-shoot the GT.",
                     cursor_.shot + 1, plan_.shots, d, cursor_.rejected_reason,
                     cursor_.advice.empty() ? std::string("Retake it") : cursor_.advice)},
        {"options", {"retake", "skip", "regt"}},
        {"default", "retake"},
        {"advice", cursor_.advice}};
  if (cursor_.awaiting_decision)
    return {
        {"kind", "rejected"},
        {"text",
         fmt::format("Shot {}/{} of degradation {} was rejected: {}. retake = shoot it again; skip = go on without it; "
                     "regt = re-clean and re-shoot the GT (the camera moved: later shots need a new GT).",
                     cursor_.shot + 1, plan_.shots, d, cursor_.rejected_reason)},
        {"options", {"retake", "skip", "regt"}},
        {"default", "retake"}};
  switch (cursor_.phase) {
    case Phase::Clean:
      return {{"kind", "clean"},
              {"text", fmt::format("Scene {}/{}: wipe the lens protective glass clean with IPA, then confirm.", s,
                                   plan_.scenes)},
              {"options", {"confirm"}}};
    case Phase::Position:
      return {
          {"kind", "position"},
          {"text",
           fmt::format("Scene {}/{}: frame a light source so that it makes some flare, lock the tripod and keep still; "
                       "confirm to shoot the ground truth ({} shot(s)).",
                       s, plan_.scenes, plan_.gt_shots)},
          {"options", {"confirm"}}};
    case Phase::Degrade:
      if (cursor_.degradation_id != 0)
        return {{"kind", "degrade"},
                {"text", fmt::format("Scene {}: apply the {} degradation {} again (the GT was re-shot), then confirm.",
                                     s, cursor_.degradation_kind, d)},
                {"options", {"confirm"}},
                {"degradation", cursor_.degradation_kind},
                {"again", true}};
      return {{"kind", "degrade"},
              {"text",
               fmt::format(
                   "Scene {}: degradation {}/{}: smear oil, dust, a fingerprint or a scratch on the protective glass; "
                   "confirm with its kind and a note (confirm --degradation oil --note \"...\").",
                   s, d, plan_.degradations)},
              {"options", {"confirm"}}};
    case Phase::ClosingClean:
      return {{"kind", "closing_clean"},
              {"text",
               fmt::format(
                   "Scene {}: clean the glass again and confirm: a closing GT proves the scene itself stayed the same.",
                   s)},
              {"options", {"confirm"}}};
    default:
      return nullptr;
  }
}

nlohmann::json CaptureKind::summary() const {
  nlohmann::json out = {{"accepted", 0},
                        {"rejected", 0},
                        {"rejected_reasons", nlohmann::json::object()},
                        {"worst_accepted_shift_px", 0.0},
                        {"bytes", 0},
                        {"files", 0}};
  auto pairs = catalog_.db().prepare(
      "SELECT p.verdict, p.reason, sqrt(p.dx_px * p.dx_px + p.dy_px * p.dy_px) FROM pair p JOIN capture c ON c.id = "
      "p.flare_capture_id "
      "JOIN scene s ON s.id = c.scene_id WHERE s.session_id = ?1");
  if (pairs) {
    pairs->bind(1, session_id_);
    while (auto row = pairs->step()) {
      if (!*row) break;
      const std::string verdict = pairs->column_text(0);
      out[verdict] = out[verdict].get<int>() + 1;
      if (verdict == "rejected") {
        const std::string cause = rejection_cause(pairs->column_text(1));  // the cause, not the numbers
        out["rejected_reasons"][cause] = out["rejected_reasons"].value(cause, 0) + 1;
      } else {
        out["worst_accepted_shift_px"] =
            std::max(out["worst_accepted_shift_px"].get<double>(), pairs->column_double(2));
      }
    }
  }
  auto files = catalog_.db().prepare(
      "SELECT count(*), coalesce(sum(c.bytes), 0) FROM capture c JOIN scene s ON s.id = c.scene_id WHERE s.session_id "
      "= ?1");
  if (files) {
    files->bind(1, session_id_);
    if (auto row = files->step(); row && *row) {
      out["files"] = files->column_int(0);
      out["bytes"] = files->column_int(1);
    }
  }
  out["next"] = fmt::format("flarerig export --root {} --out EXPORT_DIR", catalog_.root().string());
  return out;
}

nlohmann::json CaptureKind::status() const {
  nlohmann::json j = {{"plan", plan_to_json(plan_)}, {"cursor", cursor_.to_json()}, {"last_shot", last_shot_}};
  // The noise model the static check weighs by: the camera's sensor calibration, or null (measured per frame).
  j["sensor_noise"] = sensor_noise_.measured
                          ? nlohmann::json{{"read_variance", sensor_noise_.read_variance}, {"gain", sensor_noise_.gain}}
                          : nlohmann::json(nullptr);
  if (cursor_.phase == Phase::Done) j["summary"] = summary();
  return j;
}

}  // namespace flarerig
