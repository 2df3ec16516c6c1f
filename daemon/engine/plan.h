// A session plan (what the operator asked for) and the cursor (where the session stands in it); both
// round-trip through JSON because the catalogue stores them and the socket API carries them.
#pragma once
#include <string>

#include <nlohmann/json.hpp>

#include "daemon/analysis/static_check.h"
#include "drivers/core/error.h"
#include "drivers/core/frame.h"

namespace flarerig {

struct SessionPlan {
  std::string operator_name;
  std::string notes;
  int scenes = 1;
  int gt_shots = 1;          // N
  int degradations = 3;      // K per scene
  int shots = 2;             // M per degradation
  bool closing_gt = false;   // re-clean and re-shoot the GT at the end of each scene
  std::optional<ExposureSettings> settings;  // none: lock whatever the camera is set to
  StaticCheckOptions check;
};

Result<SessionPlan> plan_from_json(const nlohmann::json& j);
nlohmann::json plan_to_json(const SessionPlan& plan);

// Protocol phases of one scene, in order. Awaiting phases need the operator; the others shoot.
enum class Phase { Clean, Position, Gt, Degrade, Shoot, ClosingClean, ClosingGt, Done };
std::string to_string(Phase phase);
Result<Phase> phase_from_string(const std::string& s);
bool phase_needs_operator(Phase phase);

struct Cursor {
  Phase phase = Phase::Clean;
  int scene = 0;            // 0-based
  int gt_shot = 0;          // next GT shot index
  int degradation = 0;      // 0-based index within the scene
  int shot = 0;             // next shot index within the degradation
  int take = 1;             // take of the current shot (retakes count up)
  int gt_take = 0;          // how many GTs this scene has had (re-shot GTs count up)
  std::int64_t scene_id = 0, gt_capture_id = 0, degradation_id = 0;
  std::string degradation_kind;
  bool awaiting_decision = false;  // a rejected shot waits for retake / skip / regt
  std::string rejected_reason;
};

nlohmann::json cursor_to_json(const Cursor& c);
Result<Cursor> cursor_from_json(const nlohmann::json& j);

}  // namespace flarerig
