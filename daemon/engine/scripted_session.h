// A scripted (non-interactive) capture session: clean -> GT -> for each degradation: degrade -> shots,
// every flare shot static-checked against its GT and catalogued as a pair. The capture daemon replaces the
// script with an operator; the shot path, the check and the catalogue rows are the same.
#pragma once
#include <functional>
#include <string>
#include <vector>

#include "daemon/analysis/static_check.h"
#include "daemon/catalog/catalog.h"
#include "drivers/camera.h"
#include "drivers/lens_operator.h"

namespace flarerig {

// What the operator does to the lens between shots (the sim world implements it for the demo).

struct ScriptedPlan {
  std::string operator_name = "demo";
  std::string notes;
  int scenes = 1;
  std::vector<std::string> degradations{"oil", "dust", "fingerprint"};
  int gt_shots = 1;
  int shots_per_degradation = 2;
  StaticCheckOptions check;
};

struct ShotOutcome {
  int scene = 0;
  std::string kind;         // gt | flare
  std::string degradation;  // empty for gt
  std::string path;         // relative to the root
  RowId capture_id = 0;
  bool accepted = true;
  StaticCheckResult check;  // flare shots only
};

struct ScriptedSessionResult {
  RowId session_id = 0;
  std::vector<ShotOutcome> shots;
};

Result<ScriptedSessionResult> run_scripted_session(Catalog& catalog, Camera& camera, LensOperator& lens, const ScriptedPlan& plan,
                                                   const std::function<void(const ShotOutcome&)>& on_shot = {});

}  // namespace flarerig
