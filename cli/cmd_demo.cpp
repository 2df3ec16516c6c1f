// `flarerig demo`: a scripted capture on the sim rig — clean GT, degradations with shots, one bumped —
// written crash-safely, static-checked and catalogued; prints the pair table.
#include <cstdio>
#include <memory>

#include <nlohmann/json.hpp>

#include "cli/commands.h"
#include "compose/backends.h"
#include "daemon/catalog/catalog_location.h"
#include "daemon/engine/scripted_session.h"

namespace flarerig::cli {
namespace {

struct DemoArgs {
  std::string root, catalog;
  int scenes = 1;
  int shots = 2;
  std::vector<std::string> degradations{"oil", "dust", "fingerprint"};
  std::string faults = "bump@5";
  std::string size = "1024x683";
  std::uint64_t seed = 7;
  bool json = false;
};

int run_demo(const DemoArgs& a) {
  int w = 0, h = 0;
  if (std::sscanf(a.size.c_str(), "%dx%d", &w, &h) != 2 || w < 128 || h < 128)
    return report_error({ErrorCode::BadInput, "--size wants WxH (at least 128x128), got '" + a.size + "'", false});
  const CatalogLocation where{a.root, a.catalog};
  auto catalog = open_catalog(where);
  if (!catalog) return report_error(catalog.error());

  SimRigOptions so;
  so.width = w;
  so.height = h;
  so.seed = a.seed;
  so.faults = a.faults;
  so.plate = false;
  auto rig = make_sim_rig(so);
  if (!rig) return report_error(rig.error());
  ScriptedPlan plan;
  plan.scenes = a.scenes;
  plan.degradations = a.degradations;
  plan.shots_per_degradation = a.shots;
  plan.notes = "flarerig demo, faults: " + a.faults;

  if (!a.json) {
    std::printf("flarerig demo: sim rig, %d scene(s), degradations", a.scenes);
    for (const auto& d : a.degradations) std::printf(" %s", d.c_str());
    std::printf(", %d shot(s) each, faults '%s'\n\n", a.shots, a.faults.c_str());
    std::printf("%-5s %-6s %-12s %-54s %8s %8s %9s %5s  %s\n", "scene", "kind", "degradation", "file", "dx px", "dy px",
                "rot deg", "conf", "verdict");
  }
  auto result = run_scripted_session(*catalog, *rig, plan, [&](const ShotOutcome& s) {
    if (a.json) return;
    if (s.kind == "gt") {
      std::printf("%-5d %-6s %-12s %-54s %8s %8s %9s %5s  %s\n", s.scene + 1, "gt", "-", s.path.c_str(), "", "", "", "",
                  "ground truth");
    } else {
      std::printf("%-5d %-6s %-12s %-54s %+8.3f %+8.3f %+9.4f %5.2f  %s\n", s.scene + 1, "flare", s.degradation.c_str(),
                  s.path.c_str(), s.check.dx, s.check.dy, s.check.rotation_deg, s.check.confidence,
                  s.accepted ? "accepted" : ("REJECTED: " + s.check.reason).c_str());
    }
    std::fflush(stdout);
  });
  if (!result) return report_error(result.error());
  auto stats = catalog->stats();
  if (!stats) return report_error(stats.error());
  if (a.json) {
    nlohmann::json shots = nlohmann::json::array();
    for (const auto& s : result->shots)
      shots.push_back({{"scene", s.scene},
                       {"kind", s.kind},
                       {"degradation", s.degradation},
                       {"path", s.path},
                       {"capture_id", s.capture_id},
                       {"accepted", s.accepted},
                       {"dx", s.check.dx},
                       {"dy", s.check.dy},
                       {"rotation_deg", s.check.rotation_deg},
                       {"confidence", s.check.confidence},
                       {"reason", s.check.reason}});
    nlohmann::json j = {{"root", a.root},
                        {"catalogue", where.describe()},
                        {"session_id", result->session_id},
                        {"shots", shots},
                        {"pairs", {{"accepted", stats->pairs_accepted}, {"rejected", stats->pairs_rejected}}}};
    std::printf("%s\n", j.dump(2).c_str());
  } else {
    std::printf("\npairs: %lld accepted, %lld rejected\n", static_cast<long long>(stats->pairs_accepted),
                static_cast<long long>(stats->pairs_rejected));
    std::printf("dataset: %s (sessions/s%04lld/), catalogue %s\n", a.root.c_str(),
                static_cast<long long>(result->session_id), where.describe().c_str());
    // A concrete command for the first rejected pair (or the first pair): what the check saw.
    const ShotOutcome* gt = nullptr;
    const ShotOutcome* pick = nullptr;
    for (const auto& s : result->shots) {
      if (s.kind == "gt" && !gt) gt = &s;
      if (s.kind != "gt" && (!pick || (pick->accepted && !s.accepted))) pick = &s;
    }
    if (gt && pick)
      std::printf("look at a pair:\n  build/bin/flarerig check-static %s/%s %s/%s --overlay %s/check.png\n",
                  a.root.c_str(), gt->path.c_str(), a.root.c_str(), pick->path.c_str(), a.root.c_str());
  }
  return 0;
}

}  // namespace

void add_demo_command(CLI::App& app, Action& action) {
  auto a = std::make_shared<DemoArgs>();
  auto* d = app.add_subcommand("demo",
                               "Scripted capture on the simulated rig: GT, degradations, shots, one camera bump;\n"
                               "every shot written crash-safely, static-checked and catalogued");
  d->add_option("--root", a->root, "Dataset root to write (created if missing)")->required();
  d->add_option("--catalog", a->catalog,
                "Catalogue on the lab's PostgreSQL server (postgresql://...) instead of ROOT/catalog.sqlite: "
                "the rig's rows go straight into the shared catalogue (docs/lab.md)")
      ->envname("FLARERIG_CATALOG");
  d->add_option("--scenes", a->scenes, "Scenes")->capture_default_str()->check(CLI::Range(1, 50));
  d->add_option("--shots", a->shots, "Flare shots per degradation")->capture_default_str()->check(CLI::Range(1, 50));
  d->add_option("--degradations", a->degradations, "Degradation kinds in order (oil dust fingerprint scratch other)")
      ->check(CLI::IsMember({"oil", "dust", "fingerprint", "scratch", "other"}));
  d->add_option("--faults", a->faults,
                "Sim faults by shot number, e.g. bump@5,object@6,flicker@7 (shots count GTs too)")
      ->capture_default_str();
  d->add_option("--size", a->size, "Frame size WxH")->capture_default_str();
  d->add_option("--seed", a->seed, "Scene seed")->capture_default_str();
  d->add_flag("--json", a->json, "JSON output");
  d->callback([&action, a] { action = [a] { return run_demo(*a); }; });
}

}  // namespace flarerig::cli
