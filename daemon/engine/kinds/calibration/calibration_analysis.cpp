#include "daemon/engine/kinds/calibration/calibration_analysis.h"

#include <cmath>
#include <fstream>
#include <map>

#include <fmt/format.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>

#include "daemon/analysis/light_sources.h"
#include "daemon/analysis/psf_field.h"
#include "daemon/analysis/psf_field_input.h"
#include "daemon/catalog/calibration_store.h"
#include "drivers/core/image_io.h"

namespace flarerig {

Result<CalibrationOutcome> analyse_calibration_run(Catalog& catalog, RowId run_id, const CalibrationPlan& plan,
                                                   const std::string& report_dir) {
  auto frames = calibration_frames(catalog, run_id);
  if (!frames) return std::unexpected(frames.error());
  const auto positions = plan_positions(plan);
  std::map<int, std::vector<const CalibrationFrameRef*>> by_point;
  for (const auto& f : *frames) by_point[f.point_idx].push_back(&f);

  // One point at a time: decode its frames, find the source in the shortest exposure, keep only the
  // window the analysis reads (a 7x5 grid of 6-frame brackets at full size would not fit in memory).
  std::vector<FieldPoint> field;
  std::vector<int> field_idx;
  std::vector<cv::Point2f> plate_pts, px_pts;
  cv::Size frame_size;
  nlohmann::json unseen = nlohmann::json::array();
  for (int idx = 0; idx < static_cast<int>(positions.size()); ++idx) {
    const auto it = by_point.find(idx);
    if (it == by_point.end()) continue;
    std::vector<BracketFrame> bracket;
    cv::Mat dark;
    for (const auto* f : it->second) {
      auto img = load_linear_image(catalog.root() / f->path);
      if (!img) return fail(img.error().code, "calibration frame " + f->path + ": " + img.error().message);
      cv::Mat lum = to_luminance(img->linear);
      if (frame_size.empty()) frame_size = lum.size();
      if (lum.size() != frame_size)
        return fail(ErrorCode::BadInput, "calibration frame " + f->path + " has a different size from the others");
      if (f->exposure_idx < 0)
        dark = dark_rate(lum, f->shutter_s);
      else
        bracket.push_back({lum, f->shutter_s});
    }
    if (bracket.empty()) continue;
    const auto& where = positions[static_cast<size_t>(idx)];
    auto pt = make_field_point(std::move(bracket), dark, std::nullopt, plan.max_radius);
    if (!pt) return fail(pt.error().code, fmt::format("calibration point {}: {}", idx + 1, pt.error().message));
    if (!*pt) {
      unseen.push_back({{"idx", idx}, {"plate_x_mm", where.x_mm}, {"plate_y_mm", where.y_mm}});
      continue;
    }
    plate_pts.emplace_back(static_cast<float>(where.x_mm), static_cast<float>(where.y_mm));
    px_pts.emplace_back(static_cast<float>((*pt)->expected.x), static_cast<float>((*pt)->expected.y));
    field.push_back(std::move(**pt));
    field_idx.push_back(idx);
  }
  if (field.empty())
    return fail(ErrorCode::BadInput,
                "no point source was seen in any calibration frame: is the LED in the field of view, is the bracket "
                "long enough?");

  CalibrationOutcome out;
  const PlateHomography fit = fit_plate_homography(plate_pts, px_pts);
  out.homography_rms_px = fit.rms_px;
  const nlohmann::json homography = fit.to_json()["matrix"];
  // Similarity against field distance needs the optics: focal length and f-number as the camera reported
  // them with the frames, the pixel pitch from the plan (or a 36 mm wide sensor, said so in the report).
  FieldFitOptions fo;
  fo.threshold = plan.similarity_threshold;
  if (!frames->empty() && frames->front().focal_length_mm > 0) fo.focal_length_mm = frames->front().focal_length_mm;
  if (!frames->empty() && frames->front().aperture_f > 0) fo.f_number = frames->front().aperture_f;
  if (plan.pixel_pitch_um > 0) fo.pixel_pitch_mm = plan.pixel_pitch_um / 1000.0;
  auto r = analyze_psf_field(field, frame_size, plan.max_radius, fit.matrix, fo);  // the heatmap gets plate-mm axes
  if (!r) return std::unexpected(r.error());
  // Per-point rows in plan order; points never seen get a reason, not a score.
  nlohmann::json points = nlohmann::json::array();
  for (int idx = 0; idx < static_cast<int>(positions.size()); ++idx) {
    const auto at = std::find(field_idx.begin(), field_idx.end(), idx);
    nlohmann::json p = at == field_idx.end()
                           ? nlohmann::json{{"ok", false}, {"reason", "no point source seen in the shortest exposure"}}
                           : r->report["points"][static_cast<size_t>(at - field_idx.begin())];
    p["idx"] = idx;
    p["plate_x_mm"] = positions[static_cast<size_t>(idx)].x_mm;
    p["plate_y_mm"] = positions[static_cast<size_t>(idx)].y_mm;
    points.push_back(std::move(p));
  }
  r->report["points"] = points;
  r->report["summary"]["unseen"] = unseen.size();
  r->report["homography_plate_mm_to_px"] = {
      {"matrix", homography}, {"rms_px", out.homography_rms_px}, {"points", plate_pts.size()}};
  r->report["run"] = {
      {"calibration_run_id", run_id}, {"plan", calibration_plan_to_json(plan)}, {"frames", frames->size()}};

  const auto dir = catalog.root() / report_dir;
  std::filesystem::create_directories(dir);
  {
    std::ofstream f(dir / "similarity.json.tmp");
    f << r->report.dump(2) << "\n";
    if (!f) return fail(ErrorCode::Io, "cannot write " + (dir / "similarity.json").string());
  }
  std::filesystem::rename(dir / "similarity.json.tmp", dir / "similarity.json");
  if (!cv::imwrite((dir / "heatmap.png").string(), r->heatmap) ||
      !cv::imwrite((dir / "contact_sheet.png").string(), r->contact_sheet) ||
      !cv::imwrite((dir / "field_curve.png").string(), r->field_curve))
    return fail(ErrorCode::Io, "cannot write the heatmap / contact sheet / field curve into " + dir.string());
  out.points = points;
  out.homography = homography;
  out.summary = r->report["summary"];
  out.report_dir = report_dir;
  out.frames = static_cast<int>(frames->size());
  return out;
}

Status store_calibration_outcome(Catalog& catalog, RowId run_id, const CalibrationOutcome& o) {
  return store_calibration_results(catalog, run_id, o.points, o.homography, o.homography_rms_px, o.summary,
                                   o.report_dir);
}

}  // namespace flarerig
