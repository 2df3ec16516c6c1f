// What a synth run holds between items: the background source, the template sources, the files found
// unreadable (each skipped once, deterministically: the next file in name order stands in).
#pragma once
#include <memory>
#include <set>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "daemon/synth/compose.h"
#include "daemon/synth/share_radius.h"
#include "daemon/synth/synth_run.h"

namespace flarerig::synth {

struct MadePair {
  ComposedPair composed;
  Transfer transfer;
  nlohmann::json meta;
  PairPlan plan;
};

class SynthContext {
 public:
  static Result<std::unique_ptr<SynthContext>> open(const SynthOptions& options);
  // Plans and composes item k; unreadable files met on the way are appended to `report.skipped`.
  Result<MadePair> make_pair(size_t item, SynthReport& report);
  // Same, with the variant replaced (the preview shows every variant on one background).
  Result<MadePair> make_pair(size_t item, Variant variant, SynthReport& report);
  nlohmann::json describe_run() const;
  std::vector<std::string> warnings() const;  // the template sources' (templates.h), each once
  const ShareRadius& share_radius() const { return share_; }
  double decode_seconds() const { return decode_seconds_; }
  double compose_seconds() const { return compose_seconds_; }
  double template_seconds() const {
    return template_seconds_;
  }  // fetching templates: file decode (folder, catalog) or rendering (sim)

 private:
  SynthContext() = default;
  Result<std::pair<size_t, Background>> background(size_t index, SynthReport& report);
  Result<std::pair<size_t, ScatteringPtr>> scattering(size_t index, SynthReport& report);
  Result<std::pair<size_t, ReflectivePtr>> reflective(size_t index, SynthReport& report);
  void skip(const std::string& file, const std::string& reason, SynthReport& report);

  SynthOptions options_;
  ShareRadius share_;
  std::unique_ptr<BackgroundSource> backgrounds_;
  std::unique_ptr<TemplateSource> scattering_source_, reflective_source_;
  std::set<size_t> bad_backgrounds_, bad_scattering_, bad_reflective_;
  std::set<std::string> skipped_;
  double decode_seconds_ = 0, compose_seconds_ = 0, template_seconds_ = 0;
};

}  // namespace flarerig::synth
