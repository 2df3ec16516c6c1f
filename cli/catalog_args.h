// The pair filter options shared by `catalog pairs`, `export` and `eval`.
#pragma once
#include <CLI/CLI.hpp>

#include "daemon/catalog/queries.h"

namespace flarerig::cli {

struct PairFilterArgs {
  std::string degradation, operator_name, camera, since, until, verdict = "accepted", sort = "id";
  std::int64_t session = 0, scene = 0;
  double min_shift = -1, max_shift = -1, min_confidence = -1;
  int min_sources = -1, max_sources = -1, limit = 0;
  bool desc = false;

  Result<PairFilter> to_filter() const {
    PairFilter f;
    if (!degradation.empty()) f.degradation = degradation;
    if (!operator_name.empty()) f.operator_name = operator_name;
    if (!camera.empty()) f.camera = camera;
    if (!since.empty()) f.since = since;
    if (!until.empty()) f.until = until;
    if (session) f.session = session;
    if (scene) f.scene = scene;
    if (min_shift >= 0) f.min_shift_px = min_shift;
    if (max_shift >= 0) f.max_shift_px = max_shift;
    if (min_confidence >= 0) f.min_confidence = min_confidence;
    if (min_sources >= 0) f.min_light_sources = min_sources;
    if (max_sources >= 0) f.max_light_sources = max_sources;
    f.verdict = verdict;
    f.sort = sort;
    f.descending = desc;
    f.limit = limit;
    return f;
  }
};

inline void add_pair_filter_options(CLI::App* cmd, PairFilterArgs& a) {
  cmd->add_option("--degradation", a.degradation, "oil, dust, fingerprint, scratch or other")
      ->check(CLI::IsMember({"oil", "dust", "fingerprint", "scratch", "other"}));
  cmd->add_option("--session", a.session, "Session id");
  cmd->add_option("--scene", a.scene, "Scene id");
  cmd->add_option("--operator", a.operator_name, "Operator name");
  cmd->add_option("--camera", a.camera, "Camera model or serial");
  cmd->add_option("--since", a.since, "Flare shots captured at or after (ISO 8601, e.g. 2026-12-01)");
  cmd->add_option("--until", a.until, "Flare shots captured before (ISO 8601)");
  cmd->add_option("--verdict", a.verdict, "accepted (default), rejected or all")
      ->check(CLI::IsMember({"accepted", "rejected", "all"}));
  cmd->add_option("--min-shift", a.min_shift, "Only pairs with |shift| >= PX (the ones that moved)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--max-shift", a.max_shift, "Only pairs with |shift| <= PX")->check(CLI::NonNegativeNumber);
  cmd->add_option("--min-confidence", a.min_confidence, "Only pairs with confidence >= C");
  cmd->add_option("--min-sources", a.min_sources, "GT has at least N light sources");
  cmd->add_option("--max-sources", a.max_sources, "GT has at most N light sources");
  cmd->add_option("--sort", a.sort, "id, shift, confidence, captured_at or light_sources")
      ->check(CLI::IsMember({"id", "shift", "confidence", "captured_at", "light_sources"}));
  cmd->add_flag("--desc", a.desc, "Sort descending");
  cmd->add_option("--limit", a.limit, "At most N pairs");
}

}  // namespace flarerig::cli
