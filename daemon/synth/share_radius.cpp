#include "daemon/synth/share_radius.h"
#include "daemon/catalog/catalog_location.h"

#include <algorithm>
#include <cmath>

#include "daemon/catalog/synth_queries.h"

namespace flarerig::synth {

nlohmann::json ShareRadius::to_json() const {
  nlohmann::json j = {{"share_radius_px", std::isfinite(px) ? nlohmann::json(px) : nlohmann::json(nullptr)},
                      {"from", from}};
  if (!calibration.is_null()) j["calibration"] = calibration;
  return j;
}

Result<ShareRadius> share_radius_from_summary(const nlohmann::json& summary, RowId run_id) {
  const std::string run = "calibration run " + std::to_string(run_id);
  if (!summary.is_object() || !summary.contains("field_similarity") || !summary["field_similarity"].is_object())
    return fail(ErrorCode::BadInput,
                run +
                    " has no field_similarity in its summary (analysed before the field-similarity curve existed: "
                    "re-analyse it with `flarerig calibrate --reanalyse " +
                    std::to_string(run_id) + "`), or give --share-radius PX");
  const nlohmann::json& f = summary["field_similarity"];
  ShareRadius r;
  r.from = "calibration";
  r.calibration = {{"run", run_id}, {"field_similarity", f}};
  if (!f.contains("radius_px") || f["radius_px"].is_null()) return r;  // similar everywhere it was measured
  if (!f["radius_px"].is_number() || !(f["radius_px"].get<double>() > 0))
    return fail(ErrorCode::BadInput,
                run + ": field_similarity.radius_px is " + f["radius_px"].dump() + ", not a positive number of pixels");
  r.px = f["radius_px"].get<double>();
  // A bound (no point measured the crossing: the radius is below radius_px): the fit's crossing when it is
  // nearer, so that sources sharing a template are no farther apart than the calibration supports.
  if (f.value("radius_is_bound", false) && f.contains("fit_radius_px") && f["fit_radius_px"].is_number() &&
      f["fit_radius_px"].get<double>() > 0)
    r.px = std::min(r.px, f["fit_radius_px"].get<double>());
  return r;
}

Result<ShareRadius> share_radius_from_calibration(const std::filesystem::path& root, RowId run_id) {
  if (!std::filesystem::exists(root / Catalog::kFileName))
    return fail(ErrorCode::NotFound, "no catalogue at " + root.string() + " to read --calibration " +
                                         std::to_string(run_id) + " from (give --root DIR)");
  auto catalog = open_catalog_read_only(rig_catalog_at(root));
  if (!catalog) return std::unexpected(catalog.error());
  auto summary = calibration_summary(*catalog, run_id);
  if (!summary) return std::unexpected(summary.error());
  return share_radius_from_summary(*summary, run_id);
}

}  // namespace flarerig::synth
