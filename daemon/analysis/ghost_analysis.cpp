// Light sources -> ghost candidates -> centrosymmetric fit, for a frame or a pair's flare layer.
#include "daemon/analysis/ghost_analysis.h"

#include <algorithm>
#include <chrono>

#include <opencv2/imgproc.hpp>

#include "daemon/analysis/noise_model.h"
#include "drivers/core/image_io.h"

namespace flarerig {
namespace {

// The sources that can make visible ghosts: ghosts are 1e-4..1e-3 of their source's flux, so a lit
// window (unclipped, a few hundred px of flux) has none; the clipped sources are the lamps.
std::vector<int> ghost_sources_of(const std::vector<LightSource>& sources, int cap) {
  std::vector<int> out;
  for (size_t i = 0; i < sources.size(); ++i)
    if (sources[i].saturated) out.push_back(static_cast<int>(i));
  if (out.empty())
    for (size_t i = 0; i < sources.size(); ++i) out.push_back(static_cast<int>(i));  // sorted brightest first
  if (static_cast<int>(out.size()) > cap) out.resize(static_cast<size_t>(cap));
  return out;
}

// The scene's small sharp blobs (lit windows, a few px to ~12 px across) are removed by a median over
// 11 x 11 px where fewer than half the pixels are lit; a defocused ghost 16 px or more across keeps its
// interior. On a square-root tone (8 bit: the median of OpenCV is 8-bit only for this size) scaled so
// that a quarter of white fills it: a ghost of 1 % of white on a 5 % facade is ~10 levels.
cv::Mat without_small_blobs(const cv::Mat& lum) {
  constexpr double kTop = 0.25;
  cv::Mat tone, eight, median, back;
  cv::sqrt(cv::max(lum, 0.0) * (1.0 / kTop), tone);
  tone.convertTo(eight, CV_8U, 255.0);
  cv::medianBlur(eight, median, 11);
  median.convertTo(back, CV_32F, 1.0 / 255.0);
  cv::multiply(back, back, back, kTop);
  return back;
}

GhostAnalysis analyse(const std::string& mode, const cv::Mat& source_lum, const cv::Mat& ghost_lum,
                      GhostModelOptions model, const GhostAnalysisOptions& o, bool reject_sharp_edged,
                      const cv::Mat& edge_lum = {}, const cv::Mat& detect = {}) {
  const auto t0 = std::chrono::steady_clock::now();
  GhostAnalysis a;
  a.mode = mode;
  a.size = ghost_lum.size();
  // Every bright blob: a city's lit windows can outnumber and outsize the lamps, so a capped list (the
  // detector keeps the largest) may hold no lamp at all.
  LightSourceOptions so = o.sources;
  so.max_sources = std::max(so.max_sources, 100000);
  a.sources = detect_light_sources(source_lum, so);
  a.ghost_sources = ghost_sources_of(a.sources, o.max_ghost_sources);
  // Candidates are cleared only around the lamps: a lit window is not a source to keep ghosts away from
  // (a ghost over a facade sits among them), it is a candidate the model or its edge sets aside.
  std::vector<LightSource> lamps;
  for (int i : a.ghost_sources) lamps.push_back(a.sources[static_cast<size_t>(i)]);
  a.candidates = find_ghost_candidates(ghost_lum, lamps, o.candidates, detect);
  if (!edge_lum.empty())
    for (auto& c : a.candidates)
      measure_edge_sharpness(edge_lum, c, o.candidates.max_sharp_blur_px);  // on the frame itself
  std::vector<cv::Point2d> positions;
  for (int i : a.ghost_sources)
    positions.push_back({a.sources[static_cast<size_t>(i)].x_px, a.sources[static_cast<size_t>(i)].y_px});
  if (!reject_sharp_edged)
    for (auto& c : a.candidates) c.sharp_edged = false;  // not a criterion here (a pair's layer): not reported as one
  std::vector<GhostCandidate> given;
  std::vector<int> index_of;
  for (size_t j = 0; j < a.candidates.size(); ++j) {
    if (reject_sharp_edged && a.candidates[j].sharp_edged) {
      ++a.scene_blobs;
      continue;
    }
    given.push_back(a.candidates[j]);
    index_of.push_back(static_cast<int>(j));
  }
  a.fit = fit_ghost_model(positions, given, a.size, model);
  for (auto& g : a.fit.ghosts) {
    g.candidate = index_of[static_cast<size_t>(g.candidate)];
    g.source = a.ghost_sources[static_cast<size_t>(g.source)];
  }
  a.elapsed_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return a;
}

// (flare - gt) / sqrt(var_gt(gt) + var_flare(flare)): the difference in units of its noise. Clipped pixels
// (either frame) get the noise of their level too: the layer there is the analysis' business, not noise.
cv::Mat noise_whitened_difference(const cv::Mat& gt, const cv::Mat& flare) {
  const SensorNoise ng = estimate_sensor_noise(gt), nf = estimate_sensor_noise(flare);
  // The variance of a frame with no measurable noise (a rendered, noise-free GT) is not zero: a floor at a
  // millionth of white squared keeps the quotient finite.
  constexpr double kFloor = 1e-12;
  cv::Mat out(gt.size(), CV_32FC1);
  for (int y = 0; y < gt.rows; ++y) {
    const float *g = gt.ptr<float>(y), *f = flare.ptr<float>(y);
    float* o = out.ptr<float>(y);
    for (int x = 0; x < gt.cols; ++x) {
      const double v = std::max(kFloor, ng.variance(g[x]) + nf.variance(f[x]));
      o[x] = static_cast<float>((f[x] - g[x]) / std::sqrt(v));
    }
  }
  return out;
}

}  // namespace

Result<GhostAnalysis> analyze_ghosts_image(const cv::Mat& linear, const GhostAnalysisOptions& o) {
  if (linear.empty()) return fail(ErrorCode::BadInput, "empty image");
  const cv::Mat lum = to_luminance(linear);
  if (!o.median_prefilter) return analyse("image", lum, lum, o.model, o, o.reject_sharp_edged);
  return analyse("image", lum, without_small_blobs(lum), o.model, o, o.reject_sharp_edged, lum);
}

Result<GhostAnalysis> analyze_ghosts_pair(const cv::Mat& gt_linear, const cv::Mat& flare_linear,
                                          const GhostAnalysisOptions& o) {
  if (gt_linear.empty() || flare_linear.empty()) return fail(ErrorCode::BadInput, "empty image");
  if (gt_linear.size() != flare_linear.size())
    return fail(ErrorCode::BadInput, "the pair's frames differ in size (" + std::to_string(gt_linear.cols) + "x" +
                                         std::to_string(gt_linear.rows) + " and " + std::to_string(flare_linear.cols) +
                                         "x" + std::to_string(flare_linear.rows) + ")");
  const cv::Mat gt = to_luminance(gt_linear), flare = to_luminance(flare_linear);
  cv::Mat layer = cv::max(flare - gt, 0.0);
  // The GT took the scene (windows and all) away: what is left is added light, so no blob is set aside
  // for its edge (the layer's clipped noise would also bias the edge measure). But not its noise: both
  // frames' shot noise stays, largest in the bright windows, and a blob search on the layer as it is
  // finds hundreds of noise "blobs" there. The search runs on the layer in units of its own noise
  // (flare - GT over the square root of var_GT(GT) + var_flare(flare), from each frame's noise model).
  cv::Mat detect;
  if (o.noise_whitened_pair) detect = noise_whitened_difference(gt, flare);
  return analyse("pair", flare, layer, o.model, o, false, {}, detect);
}

nlohmann::json to_json(const GhostAnalysis& a) {
  nlohmann::json sources = nlohmann::json::array();
  for (const auto& s : a.sources)
    sources.push_back(
        {{"x", s.x_px}, {"y", s.y_px}, {"area_px", s.area_px}, {"peak", s.peak}, {"saturated", s.saturated}});
  std::vector<int> owner(a.candidates.size(), -1);
  for (size_t i = 0; i < a.fit.ghosts.size(); ++i)
    owner[static_cast<size_t>(a.fit.ghosts[i].candidate)] = static_cast<int>(i);
  nlohmann::json ghosts = nlohmann::json::array(), others = nlohmann::json::array();
  for (size_t j = 0; j < a.candidates.size(); ++j) {
    const auto& c = a.candidates[j];
    nlohmann::json g = {{"x", c.x_px},
                        {"y", c.y_px},
                        {"radius_px", c.radius_px},
                        {"energy", c.energy},
                        {"snr", c.snr},
                        {"edge_sharpness", c.edge_sharpness},
                        {"sharp_edged", c.sharp_edged}};
    if (owner[j] >= 0) {
      const auto& as = a.fit.ghosts[static_cast<size_t>(owner[j])];
      g["source"] = as.source;
      g["k"] = as.k;
      g["line_distance_px"] = as.line_distance_px;
      g["family"] = as.family;
      g["residual_px"] = as.residual_px;
      ghosts.push_back(g);
    } else {
      others.push_back(g);
    }
  }
  nlohmann::json centre = nullptr;
  if (a.fit.constraint != CentreConstraint::None) centre = {{"x", a.fit.centre.x}, {"y", a.fit.centre.y}};
  nlohmann::json j = {{"mode", a.mode},
                      {"width", a.size.width},
                      {"height", a.size.height},
                      {"light_sources", sources},
                      {"centre", centre},
                      {"centre_constraint", to_string(a.fit.constraint)},
                      {"centre_offset", a.fit.constraint == CentreConstraint::None
                                            ? nlohmann::json(nullptr)
                                            : nlohmann::json{{"x", a.fit.centre.x - (a.size.width - 1) / 2.0},
                                                             {"y", a.fit.centre.y - (a.size.height - 1) / 2.0}}},
                      {"centrosymmetry", a.fit.centrosymmetry},
                      {"rms_line_distance_px", a.fit.rms_line_distance_px},
                      {"ghosts", ghosts},
                      {"unexplained_candidates", others},
                      {"note", a.fit.note},
                      {"elapsed_ms", a.elapsed_ms}};
  nlohmann::json families = nlohmann::json::array();
  for (const auto& f : a.fit.families)
    families.push_back({{"k", f.k}, {"sigma_k", f.sigma_k}, {"sources", f.sources}, {"ghosts", f.ghosts}});
  j["families"] = families;
  j["ghost_sources"] = a.ghost_sources;
  j["score"] = {{"candidates", a.candidates.size()},         {"scene_blobs", a.scene_blobs},
                {"considered", a.fit.candidates_considered}, {"explained", a.fit.explained},
                {"unexplained", a.fit.unexplained},          {"explained_fraction", a.fit.explained_fraction},
                {"rms_residual_px", a.fit.rms_residual_px},  {"weak", a.fit.weak}};
  if (a.fit.constraint == CentreConstraint::Point) {
    const auto& cv = a.fit.centre_covariance;
    j["centre_covariance_px2"] = {{cv(0, 0), cv(0, 1)}, {cv(1, 0), cv(1, 1)}};
    j["centre_sigma_px"] = a.fit.centre_sigma_px;
  } else {
    j["centre_covariance_px2"] = nullptr;
    j["centre_sigma_px"] = nullptr;
  }
  if (a.fit.constraint == CentreConstraint::Line)
    j["centre_line_direction"] = {{"x", a.fit.line_direction.x}, {"y", a.fit.line_direction.y}};
  return j;
}

}  // namespace flarerig
