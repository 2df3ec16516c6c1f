// The script that answers the engine's prompts; everything else is the engine's.
#include "daemon/engine/scripted_session.h"

#include <fmt/format.h>

#include "daemon/engine/session_start.h"

namespace flarerig {

Result<ScriptedSessionResult> run_scripted_session(Catalog& catalog, Rig& rig, const ScriptedPlan& script,
                                                   const std::function<void(const ShotOutcome&)>& on_shot) {
  if (script.scenes < 1 || script.gt_shots < 1 || script.shots_per_degradation < 1 || script.degradations.empty())
    return fail(ErrorCode::BadInput,
                "a plan needs at least one scene, one GT shot, one degradation and one shot per degradation");
  ScriptedSessionResult result;
  int scene = 0;
  EngineCore core(catalog, [&](const nlohmann::json& e) {
    if (e.value("event", "") != "shot") return;
    const auto& s = e["shot"];
    ShotOutcome out;
    out.scene = scene;
    out.kind = s.value("kind", "") == "flare" ? "flare" : "gt";
    out.degradation = s.value("degradation", "");
    out.path = s.value("path", "");
    out.capture_id = s.value("capture_id", RowId{0});
    out.accepted = s.value("accepted", s.value("scene_unchanged", true));
    out.check.dx = s.value("dx", 0.0);
    out.check.dy = s.value("dy", 0.0);
    out.check.rotation_deg = s.value("rotation_deg", 0.0);
    out.check.confidence = s.value("confidence", 0.0);
    out.check.reason = s.value("reason", "");
    out.check.is_static = out.accepted;
    if (on_shot) on_shot(out);
    result.shots.push_back(std::move(out));
  });
  SessionPlan plan;
  plan.operator_name = script.operator_name;
  plan.notes = script.notes;
  plan.scenes = script.scenes;
  plan.gt_shots = script.gt_shots;
  plan.degradations = static_cast<int>(script.degradations.size());
  plan.shots = script.shots_per_degradation;
  plan.check = script.check;
  if (auto s = start_capture(core, catalog, rig, plan); !s) return std::unexpected(s.error());
  result.session_id = core.kind()->session_id();
  // Bounded: every answer or step advances the cursor, but a script must never spin forever.
  const int budget = 64 + 16 * plan.scenes * (plan.gt_shots + plan.degradations * (plan.shots * 4 + 2));
  for (int i = 0; i < budget && core.open(); ++i) {
    const auto st = core.status();
    const auto& cursor = st["cursor"];
    scene = cursor.value("scene", 0);
    switch (core.state()) {
      case EngineState::Running:
        core.step();
        continue;
      case EngineState::Suspended:
        if (auto s = core.resume(); !s) return std::unexpected(s.error());  // the sim's faults are transient
        continue;
      case EngineState::Paused:
        if (auto s = core.resume(); !s) return std::unexpected(s.error());
        continue;
      case EngineState::AwaitingOperator:
        break;
      default:
        continue;
    }
    const std::string prompt = st["prompt"].value("kind", "");
    Status answered;
    if (prompt == "degrade") {
      const auto idx = static_cast<size_t>(cursor.value("degradation", 0));
      answered = core.answer(
          "confirm", {{"degradation", script.degradations[idx]}, {"note", "scripted " + script.degradations[idx]}});
    } else if (prompt == "rejected" || prompt == "undetermined") {
      std::string answer = script.on_reject;
      if (answer == "retake" && cursor.value("take", 1) >= 2) answer = "skip";
      answered = core.answer(answer, nlohmann::json::object());
    } else {
      answered = core.answer("confirm", nlohmann::json::object());
    }
    if (!answered) return std::unexpected(answered.error());
  }
  if (core.state() != EngineState::Done)
    return fail(ErrorCode::Internal, "the scripted session did not finish (state " + to_string(core.state()) + ")");
  return result;
}

}  // namespace flarerig
