// Test helper: a small catalogued dataset made the way a user makes one — the scripted operator on the
// sim rig (384x256, 1 scene, GT + oil x2 + dust x2), with optional sim faults.
#pragma once
#include <filesystem>
#include <string>

#include "compose/backends.h"
#include "daemon/catalog/catalog_location.h"
#include "daemon/engine/scripted_session.h"
#include "daemon/optics/night_scene.h"

namespace flarerig {

// where.url set: the dataset's catalogue on that PostgreSQL server (daemon/catalog/catalog_location.h).
inline Status make_sim_dataset(const CatalogLocation& where, const std::string& faults) {
  auto cat = open_catalog(where);
  if (!cat) return std::unexpected(cat.error());
  SimRigOptions o;
  o.width = 384;
  o.height = 256;
  o.seed = optics::SceneOptions{}.seed;
  o.faults = faults;
  o.plate = false;
  auto rig = make_sim_rig(o);
  if (!rig) return std::unexpected(rig.error());
  ScriptedPlan plan;
  plan.degradations = {"oil", "dust"};
  plan.shots_per_degradation = 2;
  plan.operator_name = "ana";
  auto r = run_scripted_session(*cat, *rig, plan);
  if (!r) return std::unexpected(r.error());
  return {};
}

inline Status make_sim_dataset(const std::filesystem::path& root, const std::string& faults) {
  return make_sim_dataset(CatalogLocation{root, ""}, faults);
}

}  // namespace flarerig
