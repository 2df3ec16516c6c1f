// Catalogue queries `flarerig synth` needs: the light sources of every accepted pair's GT (each one a
// scattering template of the catalog:ROOT source) and a calibration run's stored summary.
#pragma once
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "daemon/catalog/catalog.h"

namespace flarerig {

struct PairLightSource {
  RowId pair_id = 0;
  std::string degradation;
  std::string gt_path, gt_sha256, flare_path, flare_sha256;  // paths relative to the dataset root
  int source_idx = 0;                                         // the GT's light_source.idx
  double x_px = 0, y_px = 0, area_px = 0, peak = 0;
  bool saturated = false;
};

// One row per (accepted pair, light source of its GT), ordered by pair id then source idx.
Result<std::vector<PairLightSource>> accepted_pair_light_sources(Catalog& catalog);

// The run's summary_json parsed. Errors: NotFound (no such run, or a run not analysed yet).
Result<nlohmann::json> calibration_summary(Catalog& catalog, RowId run_id);

}  // namespace flarerig
