#include "daemon/engine/calibration_analysis.h"

#include <cmath>
#include <fstream>
#include <map>

#include <fmt/format.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>

#include "daemon/analysis/light_sources.h"
#include "daemon/analysis/psf_field.h"
#include "daemon/catalog/calibration_store.h"
#include "drivers/core/image_io.h"

namespace flarerig {

Result<CalibrationOutcome> analyse_calibration_run(Catalog& catalog, RowId run_id, const CalibrationPlan& plan, const std::string& report_dir) {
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
    FieldPoint pt;
    std::vector<BracketFrame> full;
    cv::Mat dark;
    for (const auto* f : it->second) {
      auto img = load_linear_image(catalog.root() / f->path);
      if (!img) return fail(img.error().code, "calibration frame " + f->path + ": " + img.error().message);
      cv::Mat lum = to_luminance(img->linear);
      if (frame_size.empty()) frame_size = lum.size();
      if (lum.size() != frame_size) return fail(ErrorCode::BadInput, "calibration frame " + f->path + " has a different size from the others");
      if (f->exposure_idx < 0) dark = lum / f->shutter_s;
      else full.push_back({lum, f->shutter_s});
    }
    if (full.empty()) continue;
    std::sort(full.begin(), full.end(), [](const auto& a, const auto& b) { return a.exposure_s < b.exposure_s; });
    auto sources = detect_light_sources(full.front().linear);
    if (sources.empty()) {
      unseen.push_back({{"idx", idx}, {"plate_x_mm", positions[static_cast<size_t>(idx)].x_mm}, {"plate_y_mm", positions[static_cast<size_t>(idx)].y_mm}});
      continue;
    }
    pt.expected = {sources[0].x_px, sources[0].y_px};
    const cv::Rect win = field_window(pt.expected, frame_size, plan.max_radius);
    pt.offset = win.tl();
    for (auto& b : full) pt.bracket.push_back({b.linear(win).clone(), b.exposure_s});
    if (!dark.empty()) pt.dark_per_s = dark(win).clone();
    plate_pts.emplace_back(static_cast<float>(positions[static_cast<size_t>(idx)].x_mm), static_cast<float>(positions[static_cast<size_t>(idx)].y_mm));
    px_pts.emplace_back(static_cast<float>(pt.expected.x), static_cast<float>(pt.expected.y));
    field.push_back(std::move(pt));
    field_idx.push_back(idx);
  }
  if (field.empty()) return fail(ErrorCode::BadInput, "no point source was seen in any calibration frame: is the LED in the field of view, is the bracket long enough?");

  CalibrationOutcome out;
  cv::Mat H;
  if (plate_pts.size() >= 4) H = cv::findHomography(plate_pts, px_pts);
  nlohmann::json homography = nullptr;
  if (!H.empty()) {
    std::vector<cv::Point2f> proj;
    cv::perspectiveTransform(plate_pts, proj, H);
    double ss = 0;
    for (size_t k = 0; k < proj.size(); ++k) ss += std::pow(cv::norm(proj[k] - px_pts[k]), 2);
    out.homography_rms_px = std::sqrt(ss / static_cast<double>(proj.size()));
    homography = nlohmann::json::array();
    for (int k = 0; k < 9; ++k) homography.push_back(H.at<double>(k / 3, k % 3));
  }
  auto r = analyze_psf_field(field, frame_size, plan.max_radius);
  if (!r) return std::unexpected(r.error());
  // Per-point rows in plan order; points never seen get a reason, not a score.
  nlohmann::json points = nlohmann::json::array();
  for (int idx = 0; idx < static_cast<int>(positions.size()); ++idx) {
    const auto at = std::find(field_idx.begin(), field_idx.end(), idx);
    nlohmann::json p = at == field_idx.end() ? nlohmann::json{{"ok", false}, {"reason", "no point source seen in the shortest exposure"}}
                                             : r->report["points"][static_cast<size_t>(at - field_idx.begin())];
    p["idx"] = idx;
    p["plate_x_mm"] = positions[static_cast<size_t>(idx)].x_mm;
    p["plate_y_mm"] = positions[static_cast<size_t>(idx)].y_mm;
    points.push_back(std::move(p));
  }
  r->report["points"] = points;
  r->report["summary"]["unseen"] = unseen.size();
  r->report["homography_plate_mm_to_px"] = {{"matrix", homography}, {"rms_px", out.homography_rms_px}, {"points", plate_pts.size()}};
  r->report["run"] = {{"calibration_run_id", run_id}, {"plan", calibration_plan_to_json(plan)}, {"frames", frames->size()}};

  const auto dir = catalog.root() / report_dir;
  std::filesystem::create_directories(dir);
  {
    std::ofstream f(dir / "similarity.json.tmp");
    f << r->report.dump(2) << "\n";
    if (!f) return fail(ErrorCode::Io, "cannot write " + (dir / "similarity.json").string());
  }
  std::filesystem::rename(dir / "similarity.json.tmp", dir / "similarity.json");
  if (!cv::imwrite((dir / "heatmap.png").string(), r->heatmap) || !cv::imwrite((dir / "contact_sheet.png").string(), r->contact_sheet))
    return fail(ErrorCode::Io, "cannot write the heatmap / contact sheet into " + dir.string());
  out.points = points;
  out.homography = homography;
  out.summary = r->report["summary"];
  out.report_dir = report_dir;
  out.frames = static_cast<int>(frames->size());
  return out;
}

Status store_calibration_outcome(Catalog& catalog, RowId run_id, const CalibrationOutcome& o) {
  return store_calibration_results(catalog, run_id, o.points, o.homography, o.homography_rms_px, o.summary, o.report_dir);
}

}  // namespace flarerig
