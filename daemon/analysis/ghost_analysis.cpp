// Light sources -> ghost candidates -> centrosymmetric fit, for a frame or a pair's flare layer.
#include "daemon/analysis/ghost_analysis.h"

#include <chrono>

#include "drivers/core/image_io.h"

namespace flarerig {
namespace {

std::vector<cv::Point2d> positions(const std::vector<LightSource>& sources) {
  std::vector<cv::Point2d> out;
  for (const auto& s : sources) out.push_back({s.x_px, s.y_px});
  return out;
}

GhostAnalysis analyse(const std::string& mode, const cv::Mat& source_lum, const cv::Mat& ghost_lum, GhostModelOptions model,
                      const GhostAnalysisOptions& o) {
  const auto t0 = std::chrono::steady_clock::now();
  GhostAnalysis a;
  a.mode = mode;
  a.size = ghost_lum.size();
  a.sources = detect_light_sources(source_lum, o.sources);
  a.candidates = find_ghost_candidates(ghost_lum, a.sources, o.candidates);
  a.fit = fit_ghost_model(positions(a.sources), a.candidates, a.size, model);
  a.elapsed_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return a;
}

}  // namespace

Result<GhostAnalysis> analyze_ghosts_image(const cv::Mat& linear, const GhostAnalysisOptions& o) {
  if (linear.empty()) return fail(ErrorCode::BadInput, "empty image");
  const cv::Mat lum = to_luminance(linear);
  GhostModelOptions model = o.model;
  model.require_shared_k = true;  // scene blobs on a source line by chance do not share a lens's ratios
  return analyse("image", lum, lum, model, o);
}

Result<GhostAnalysis> analyze_ghosts_pair(const cv::Mat& gt_linear, const cv::Mat& flare_linear, const GhostAnalysisOptions& o) {
  if (gt_linear.empty() || flare_linear.empty()) return fail(ErrorCode::BadInput, "empty image");
  if (gt_linear.size() != flare_linear.size())
    return fail(ErrorCode::BadInput, "the pair's frames differ in size (" + std::to_string(gt_linear.cols) + "x" + std::to_string(gt_linear.rows) +
                                         " and " + std::to_string(flare_linear.cols) + "x" + std::to_string(flare_linear.rows) + ")");
  const cv::Mat gt = to_luminance(gt_linear), flare = to_luminance(flare_linear);
  cv::Mat layer = cv::max(flare - gt, 0.0);
  return analyse("pair", flare, layer, o.model, o);
}

nlohmann::json to_json(const GhostAnalysis& a) {
  nlohmann::json sources = nlohmann::json::array();
  for (const auto& s : a.sources)
    sources.push_back({{"x", s.x_px}, {"y", s.y_px}, {"area_px", s.area_px}, {"peak", s.peak}, {"saturated", s.saturated}});
  std::vector<int> owner(a.candidates.size(), -1);
  for (size_t i = 0; i < a.fit.ghosts.size(); ++i) owner[static_cast<size_t>(a.fit.ghosts[i].candidate)] = static_cast<int>(i);
  nlohmann::json ghosts = nlohmann::json::array(), others = nlohmann::json::array();
  for (size_t j = 0; j < a.candidates.size(); ++j) {
    const auto& c = a.candidates[j];
    nlohmann::json g = {{"x", c.x_px}, {"y", c.y_px}, {"radius_px", c.radius_px}, {"energy", c.energy}, {"snr", c.snr}};
    if (owner[j] >= 0) {
      const auto& as = a.fit.ghosts[static_cast<size_t>(owner[j])];
      g["source"] = as.source;
      g["k"] = as.k;
      g["line_distance_px"] = as.line_distance_px;
      ghosts.push_back(g);
    } else {
      others.push_back(g);
    }
  }
  nlohmann::json centre = nullptr;
  if (a.fit.constraint != CentreConstraint::None) centre = {{"x", a.fit.centre.x}, {"y", a.fit.centre.y}};
  nlohmann::json j = {{"mode", a.mode}, {"width", a.size.width}, {"height", a.size.height}, {"light_sources", sources},
                      {"centre", centre}, {"centre_constraint", to_string(a.fit.constraint)},
                      {"centre_offset", a.fit.constraint == CentreConstraint::None
                                            ? nlohmann::json(nullptr)
                                            : nlohmann::json{{"x", a.fit.centre.x - (a.size.width - 1) / 2.0}, {"y", a.fit.centre.y - (a.size.height - 1) / 2.0}}},
                      {"centrosymmetry", a.fit.centrosymmetry}, {"rms_line_distance_px", a.fit.rms_line_distance_px},
                      {"ghosts", ghosts}, {"unexplained_candidates", others}, {"note", a.fit.note}, {"elapsed_ms", a.elapsed_ms}};
  if (a.fit.constraint == CentreConstraint::Line) j["centre_line_direction"] = {{"x", a.fit.line_direction.x}, {"y", a.fit.line_direction.y}};
  return j;
}

}  // namespace flarerig
