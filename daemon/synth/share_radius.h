// How far apart two light sources may be and still share one scattering template in mrp (issue #19):
// from a calibration run's measured field similarity, from --share-radius, or the paper's default (no limit).
#pragma once
#include <filesystem>
#include <limits>
#include <string>

#include <nlohmann/json.hpp>

#include "daemon/catalog/catalog.h"

namespace flarerig::synth {

struct ShareRadius {
  // In reference pixels (template pixels = image pixels at --size 512; scaled by size/512 like the templates).
  double px = std::numeric_limits<double>::infinity();
  std::string from = "default";  // default | --share-radius | calibration
  nlohmann::json calibration;    // the run's field_similarity object and run id (calibration only)
  nlohmann::json to_json() const;
};

// Reads `summary["field_similarity"]` of a calibration run: {"threshold", "radius_px", "radius_mm",
// "shift_px_per_deg", "fitted_d_mm", "curve"}; radius_px null = similar over the whole measured field.
// Errors: BadInput (no field_similarity, or radius_px neither a positive number nor null).
Result<ShareRadius> share_radius_from_summary(const nlohmann::json& summary, RowId run_id);
// Opens ROOT's catalogue read-only and reads run `run_id`. Errors: NotFound, BadInput.
Result<ShareRadius> share_radius_from_calibration(const std::filesystem::path& root, RowId run_id);

}  // namespace flarerig::synth
