// What the operator sees: the pending prompt, the position in the plan, the state.
#include <fmt/format.h>

#include "daemon/engine/engine.h"

namespace flarerig {

nlohmann::json CaptureEngine::progress() const {
  if (!plan_) return nullptr;
  const int scene = std::min(cursor_.scene + 1, plan_->scenes);
  const int deg = std::min(cursor_.degradation + 1, plan_->degradations);
  const int shot = std::min(cursor_.shot + 1, plan_->shots);
  if (cursor_.phase == Phase::Done)
    return {{"scene", plan_->scenes}, {"scenes", plan_->scenes}, {"phase", "done"}, {"line", fmt::format("all {} scene(s) done", plan_->scenes)}};
  return {{"scene", scene}, {"scenes", plan_->scenes}, {"degradation", deg}, {"degradations", plan_->degradations},
          {"shot", shot}, {"shots", plan_->shots}, {"phase", to_string(cursor_.phase)},
          {"line", fmt::format("scene {}/{} · degradation {}/{} · shot {}/{}", scene, plan_->scenes, deg, plan_->degradations, shot,
                               plan_->shots)}};
}

nlohmann::json CaptureEngine::prompt() const {
  if (!plan_) return nullptr;
  const int s = cursor_.scene + 1, d = cursor_.degradation + 1;
  if (state_ == EngineState::Suspended)
    return {{"kind", "fault"}, {"text", "Device problem: " + fault_ + ". Fix it (cable, power, disk space), then resume."}, {"options", {"resume", "abort"}}};
  if (state_ == EngineState::Paused) return {{"kind", "paused"}, {"text", "Paused. Resume when ready."}, {"options", {"resume", "abort"}}};
  if (state_ != EngineState::AwaitingOperator) return nullptr;
  if (cursor_.awaiting_decision)
    return {{"kind", "rejected"},
            {"text", fmt::format("Shot {}/{} of degradation {} was rejected: {}. retake = shoot it again; skip = go on without it; "
                                 "regt = re-clean and re-shoot the GT (the camera moved: later shots need a new GT).",
                                 cursor_.shot + 1, plan_->shots, d, cursor_.rejected_reason)},
            {"options", {"retake", "skip", "regt"}}};
  switch (cursor_.phase) {
    case Phase::Clean:
      return {{"kind", "clean"},
              {"text", fmt::format("Scene {}/{}: wipe the lens protective glass clean with IPA, then confirm.", s, plan_->scenes)},
              {"options", {"confirm"}}};
    case Phase::Position:
      return {{"kind", "position"},
              {"text", fmt::format("Scene {}/{}: frame a light source so that it makes some flare, lock the tripod and keep still; "
                                   "confirm to shoot the ground truth ({} shot(s)).", s, plan_->scenes, plan_->gt_shots)},
              {"options", {"confirm"}}};
    case Phase::Degrade:
      if (cursor_.degradation_id != 0)
        return {{"kind", "degrade"},
                {"text", fmt::format("Scene {}: apply the {} degradation {} again (the GT was re-shot), then confirm.", s,
                                     cursor_.degradation_kind, d)},
                {"options", {"confirm"}}};
      return {{"kind", "degrade"},
              {"text", fmt::format("Scene {}: degradation {}/{}: smear oil, dust, a fingerprint or a scratch on the protective glass; "
                                   "confirm with its kind and a note (confirm --degradation oil --note \"...\").", s, d, plan_->degradations)},
              {"options", {"confirm"}}};
    case Phase::ClosingClean:
      return {{"kind", "closing_clean"},
              {"text", fmt::format("Scene {}: clean the glass again and confirm: a closing GT proves the scene itself stayed the same.", s)},
              {"options", {"confirm"}}};
    default: return nullptr;
  }
}

nlohmann::json CaptureEngine::status() const {
  nlohmann::json j = {{"state", to_string(state_)}, {"session_id", session_id_ ? nlohmann::json(session_id_) : nlohmann::json(nullptr)},
                      {"prompt", prompt()}, {"progress", progress()}, {"pause_requested", pause_requested_},
                      {"last_shot", last_shot_}};
  if (plan_) {
    j["plan"] = plan_to_json(*plan_);
    j["cursor"] = cursor_to_json(cursor_);
  }
  if (!fault_.empty()) j["fault"] = fault_;
  if (!end_reason_.empty()) j["reason"] = end_reason_;
  return j;
}

}  // namespace flarerig
