// A scripted (non-interactive) capture session: a script answers the real engine's prompts (clean,
// position, degrade with the next kind of the list, closing clean; a rejected shot is skipped, retaken
// or answered with a new GT as the plan says). The shots, checks, rows and crash safety are the engine's
// own: `flarerig demo` and the tests run exactly what flarerigd runs.
#pragma once
#include <functional>
#include <string>
#include <vector>

#include "daemon/analysis/static_check.h"
#include "daemon/engine/rig.h"
#include "daemon/catalog/catalog.h"

namespace flarerig {

struct ScriptedPlan {
  std::string operator_name = "demo";
  std::string notes;
  int scenes = 1;
  std::vector<std::string> degradations{"oil", "dust", "fingerprint"};
  int gt_shots = 1;
  int shots_per_degradation = 2;
  std::string on_reject = "skip";  // skip | retake (then skip after 2 takes) | regt
  StaticCheckOptions check;
};

struct ShotOutcome {
  int scene = 0;
  std::string kind;         // gt | flare
  std::string degradation;  // empty for gt
  std::string path;         // relative to the root
  RowId capture_id = 0;
  bool accepted = true;
  StaticCheckResult check;  // flare shots only: dx, dy, rotation, confidence, reason
};

struct ScriptedSessionResult {
  RowId session_id = 0;
  std::vector<ShotOutcome> shots;
};

Result<ScriptedSessionResult> run_scripted_session(Catalog& catalog, Rig& rig, const ScriptedPlan& plan,
                                                   const std::function<void(const ShotOutcome&)>& on_shot = {});

}  // namespace flarerig
