// Catalogue queries `flarerig synth` needs: the light sources of every accepted pair's GT (each one a
// scattering template of the catalog:ROOT source), the GT captures themselves (the catalog:ROOT
// backgrounds) and a calibration run's stored summary.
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
  int source_idx = 0;                                        // the GT's light_source.idx
  double x_px = 0, y_px = 0, area_px = 0, peak = 0;
  bool saturated = false;
  double dx_px = 0, dy_px = 0, rotation_deg = 0;  // the pair's static-check motion (flare relative to GT)
};

// One row per (accepted pair, light source of its GT), ordered by pair id then source idx.
Result<std::vector<PairLightSource>> accepted_pair_light_sources(Catalog& catalog);

// The ground-truth capture of one or more accepted pairs: a flare-free real scene, a background.
struct PairGroundTruth {
  RowId capture_id = 0;
  std::string path, sha256;  // path relative to the dataset root
  int pairs = 0;             // accepted pairs that share this GT (one background however many)
};

// Distinct GT captures (status ok) of accepted pairs, ordered by capture id.
Result<std::vector<PairGroundTruth>> accepted_pair_ground_truths(Catalog& catalog);

// A ghost of a stored ghost analysis (`flarerig ghosts analyze --capture` / `--pair`) explained by the
// centrosymmetric model: g = c + k (c - s) with the analysis' fitted centre c and the ghost's source s.
struct CatalogGhost {
  RowId capture_id = 0;
  std::string mode;          // "image": the ghosts are in the capture's frame; "pair": in flare - GT
  std::string path, sha256;  // the analysed capture (relative to the dataset root)
  RowId pair_id = 0;         // mode "pair": the pair, and its GT (subtracted)
  std::string gt_path, gt_sha256;
  double centre_x = 0, centre_y = 0;  // the fitted optical centre
  int source_idx = 0;
  double source_x = 0, source_y = 0;
  int ghost_idx = 0;
  double x_px = 0, y_px = 0, radius_px = 0, k = 0, line_distance_px = 0;
};

// Every explained ghost of every analysis with a fitted centre (point or line) of a capture of an
// accepted pair: image mode on its GT or flare frame, pair mode on the pair itself. Ordered by capture,
// source idx, ghost idx.
Result<std::vector<CatalogGhost>> accepted_pair_ghosts(Catalog& catalog);

// The run's summary_json parsed. Errors: NotFound (no such run, or a run not analysed yet).
Result<nlohmann::json> calibration_summary(Catalog& catalog, RowId run_id);

}  // namespace flarerig
