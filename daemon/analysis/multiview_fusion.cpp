// Two passes: a plain robust stack of the registered views (the ghosts move against the scene, so the
// reference minus it is the reference's ghost layer) fits the lens model; the model predicts every
// view's ghosts, which are masked for the second, final stack.
#include "daemon/analysis/multiview_fusion.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "daemon/analysis/light_sources.h"
#include "daemon/analysis/robust_stack.h"
#include "drivers/core/image_io.h"

namespace flarerig {
namespace {

std::string describe(const ExposureSettings& s) {
  char buf[160];
  std::snprintf(buf, sizeof buf, "ISO %d, %.6g s, f/%.3g, %.4g mm, WB %s", s.iso, s.shutter_s, s.aperture_f,
                s.focal_length_mm, s.white_balance.c_str());
  return buf;
}

// Ratios of the assigned ghosts, grouped by k (within 5 %): one ratio per ghost of the lens, its disc
// the median radius measured for it (one member measured on a larger scale -- the ghost with its
// source's glare -- must not widen the mask of every view).
std::vector<GhostRatio> lens_ratios(const GhostAnalysis& a) {
  std::vector<GhostRatio> found;
  for (const auto& g : a.fit.ghosts) found.push_back({g.k, a.candidates[static_cast<size_t>(g.candidate)].radius_px});
  std::sort(found.begin(), found.end(), [](const GhostRatio& x, const GhostRatio& y) { return x.k < y.k; });
  std::vector<GhostRatio> out;
  std::vector<double> ks, radii;
  auto median = [](std::vector<double>& v) {
    std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
    return v[v.size() / 2];
  };
  auto close_group = [&] {
    if (ks.empty()) return;
    out.back().k = median(ks);
    out.back().radius_px = median(radii);
    ks.clear();
    radii.clear();
  };
  for (const auto& r : found) {
    if (out.empty() || ks.empty() || std::abs(r.k - ks.front()) > 0.05 * std::abs(ks.front()) + 0.02) {
      close_group();
      out.push_back(r);
    }
    ks.push_back(r.k);
    radii.push_back(r.radius_px);
  }
  close_group();
  return out;
}

std::vector<PredictedGhost> predict_ghosts(const GhostLensModel& lens, const std::vector<cv::Point2d>& sources,
                                           cv::Size size) {
  std::vector<PredictedGhost> out;
  const cv::Rect2d frame(0, 0, size.width, size.height);
  for (const auto& s : sources)
    for (const auto& r : lens.ratios) {
      const cv::Point2d g = lens.centre + r.k * (lens.centre - s);
      // Kept when its disc reaches into the frame (a ghost touching the edge is still masked).
      if (g.x + r.radius_px < 0 || g.y + r.radius_px < 0 || g.x - r.radius_px > frame.width ||
          g.y - r.radius_px > frame.height)
        continue;
      out.push_back({g, r.radius_px, r.k});
    }
  return out;
}

cv::Mat ghost_mask(cv::Size size, const std::vector<PredictedGhost>& ghosts, const MultiviewFusionOptions& o) {
  cv::Mat mask = cv::Mat::zeros(size, CV_8U);
  for (const auto& g : ghosts) {
    const double r = o.mask_radius_factor * g.radius_px + o.mask_margin_px;
    constexpr int kShift = 4;  // sub-pixel centres for cv::circle
    cv::circle(mask, cv::Point(static_cast<int>(std::lround(g.at.x * 16)), static_cast<int>(std::lround(g.at.y * 16))),
               static_cast<int>(std::lround(r * 16)), cv::Scalar(255), cv::FILLED, cv::LINE_8, kShift);
  }
  return mask;
}

std::vector<cv::Point2d> positions(const std::vector<LightSource>& sources) {
  std::vector<cv::Point2d> out;
  for (const auto& s : sources) out.push_back({s.x_px, s.y_px});
  return out;
}

}  // namespace

const char* to_string(FusionEstimator e) { return e == FusionEstimator::Median ? "median" : "trimmed-mean"; }

Result<MultiviewFusion> fuse_views(const std::vector<FusionView>& views, int reference,
                                   const MultiviewFusionOptions& o) {
  const auto start = std::chrono::steady_clock::now();
  if (views.size() < 3)
    return fail(ErrorCode::BadInput, "fusion needs at least 3 views of the scene, got " + std::to_string(views.size()));
  if (reference < 0 || reference >= static_cast<int>(views.size()))
    return fail(ErrorCode::BadInput, "reference view " + std::to_string(reference) + " is not one of the " +
                                         std::to_string(views.size()) + " views (they are numbered from 0)");
  const FusionView& ref = views[static_cast<size_t>(reference)];
  for (const auto& v : views) {
    if (v.linear.empty() || v.linear.depth() != CV_32F || (v.linear.channels() != 1 && v.linear.channels() != 3))
      return fail(ErrorCode::BadInput, "view '" + v.name + "' is not a linear float image (1 or 3 channels)");
    if (v.linear.size() != ref.linear.size() || v.linear.channels() != ref.linear.channels())
      return fail(ErrorCode::BadInput, "view '" + v.name + "' is " + std::to_string(v.linear.cols) + "x" +
                                           std::to_string(v.linear.rows) + "x" + std::to_string(v.linear.channels()) +
                                           ", the reference '" + ref.name + "' " + std::to_string(ref.linear.cols) +
                                           "x" + std::to_string(ref.linear.rows) + "x" +
                                           std::to_string(ref.linear.channels()));
    if (v.settings && ref.settings && !(*v.settings == *ref.settings))
      return fail(ErrorCode::BadInput, "view '" + v.name + "' was shot at " + describe(*v.settings) +
                                           ", the reference '" + ref.name + "' at " + describe(*ref.settings) +
                                           ": the exposure settings must not change within a sequence");
  }
  const cv::Size size = ref.linear.size();
  std::vector<cv::Mat> lum(views.size());
  for (size_t i = 0; i < views.size(); ++i) lum[i] = to_luminance(views[i].linear);
  const std::vector<LightSource> ref_sources =
      detect_light_sources(lum[static_cast<size_t>(reference)], o.analysis.sources);
  if (ref_sources.empty())
    return fail(ErrorCode::BadInput, "no light source in the reference view '" + ref.name +
                                         "': there are no ghosts to predict (and none to remove)");

  MultiviewFusion out;
  out.reference = reference;
  out.estimator = o.estimator;
  out.max_layers = std::max(1, o.registration.max_layers);
  out.views.resize(views.size());
  std::vector<cv::Mat> warped(views.size()), valid(views.size());
  const cv::Mat ones(size, CV_8U, cv::Scalar(255));
  for (size_t i = 0; i < views.size(); ++i) {
    out.views[i].name = views[i].name;
    if (static_cast<int>(i) == reference) {
      warped[i] = views[i].linear;
      valid[i] = ones;
      continue;
    }
    auto reg = register_view(lum[static_cast<size_t>(reference)], lum[i], views[i].name, o.registration);
    if (!reg) return std::unexpected(reg.error());
    out.views[i].registration = *reg;
    // Per layer when registered so (a near scene): each pixel by its layer's homography.
    warped[i] = warp_to_reference(views[i].linear, *reg, size, cv::INTER_LANCZOS4);
    valid[i] = warp_to_reference(ones, *reg, size, cv::INTER_NEAREST);
    // Lanczos reads 4 px around: the band next to the view's edge mixes in the zero border.
    cv::erode(valid[i], valid[i], cv::getStructuringElement(cv::MORPH_RECT, cv::Size(9, 9)));
  }
  const RobustStackOptions stack_options{o.estimator == FusionEstimator::TrimmedMean, o.trim_fraction};

  // The lens model: given, or fitted on the reference's ghost layer (reference minus the plain stack).
  RobustStack plain;
  if (!o.lens || o.unsupported_from_plain_stack) plain = robust_stack(warped, valid, ref.linear, stack_options);
  if (o.lens) {
    out.lens = *o.lens;
    out.lens_source = "given";
  } else {
    // Only ratios two sources share: the ghost layer also holds noise and registration residue on a
    // source line by chance, and every spurious ratio masks a disc in every view (support goes).
    GhostAnalysisOptions fit_options = o.analysis;
    fit_options.model.require_shared_k = true;
    // The "GT" here is a robust stack of warped views, not a frame: its noise varies with how many views
    // cover a pixel (fewest at the edges), which one frame's noise model does not describe.
    fit_options.noise_whitened_pair = false;
    auto a = analyze_ghosts_pair(plain.estimate, ref.linear, fit_options);
    if (!a) return std::unexpected(a.error());
    out.note = a->fit.note;
    if (a->fit.constraint == CentreConstraint::None || a->fit.ghosts.empty()) {
      out.lens_source = "none";
      if (out.note.empty())
        out.note =
            "no ghosts found on the reference's ghost layer: nothing is masked, the robust stack alone removes what "
            "moves";
    } else {
      out.lens = {a->fit.centre, lens_ratios(*a)};
      out.lens_source = a->fit.constraint == CentreConstraint::Point ? "fitted (point)" : "fitted (line)";
      if (a->fit.constraint == CentreConstraint::Line && out.note.empty())
        out.note =
            "one source with ghosts: the centre is only known on its ghost line, the other views' ghosts are predicted "
            "approximately";
    }
  }

  // Every view's ghosts, predicted in its own coordinates and masked in the reference's.
  std::vector<cv::Mat> usable(views.size());
  for (size_t i = 0; i < views.size(); ++i) {
    std::vector<cv::Point2d> sources;
    if (static_cast<int>(i) == reference) {
      sources = positions(ref_sources);
    } else {
      for (const auto& s : ref_sources)
        sources.push_back(reference_to_view(out.views[i].registration, {s.x_px, s.y_px}));
      for (const auto& p : positions(detect_light_sources(lum[i], o.analysis.sources)))
        sources.push_back(p);  // sources outside the reference
    }
    out.views[i].ghosts = predict_ghosts(out.lens, sources, size);
    cv::Mat mask = ghost_mask(size, out.views[i].ghosts, o);
    if (static_cast<int>(i) != reference)
      mask = warp_to_reference(mask, out.views[i].registration, size, cv::INTER_NEAREST);
    else
      out.reference_mask = mask;
    out.views[i].masked_fraction = cv::countNonZero(mask) / static_cast<double>(size.area());
    usable[i] = valid[i] & ~mask;
  }

  RobustStack fused = robust_stack(warped, usable, ref.linear, stack_options);
  if (o.unsupported_from_plain_stack) plain.estimate.copyTo(fused.estimate, fused.support == 0);
  if (!o.fuse_everywhere) {
    cv::Mat keep = ~out.reference_mask;
    ref.linear.copyTo(fused.estimate, keep);
  }
  out.fused = fused.estimate;
  out.support = fused.support;
  out.unsupported_pixels = size.area() - cv::countNonZero(out.support);
  out.mean_support = cv::mean(out.support)[0];
  out.elapsed_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  return out;
}

namespace {

// Per layer of a view registered per layer (one entry, the homography above, otherwise).
nlohmann::json layer_fits(const ViewRegistration& r) {
  nlohmann::json out = nlohmann::json::array();
  if (r.layers.empty()) {
    out.push_back({{"shift_px", {r.centre_shift.x, r.centre_shift.y}},
                   {"feature_inliers", r.inliers},
                   {"ecc_refined", r.ecc_refined},
                   {"frame_fraction", 1.0}});
    return out;
  }
  for (const auto& l : r.layers) {
    const auto& h = l.view_to_reference;
    out.push_back({{"shift_px", {l.centre_shift.x, l.centre_shift.y}},
                   {"feature_inliers", l.inliers},
                   {"ecc_refined", l.ecc_refined},
                   {"frame_fraction", l.frame_fraction},
                   {"homography", {h(0, 0), h(0, 1), h(0, 2), h(1, 0), h(1, 1), h(1, 2), h(2, 0), h(2, 1), h(2, 2)}}});
  }
  return out;
}

}  // namespace

nlohmann::json to_json(const MultiviewFusion& f) {
  nlohmann::json views = nlohmann::json::array();
  for (size_t i = 0; i < f.views.size(); ++i) {
    const auto& v = f.views[i];
    nlohmann::json ghosts = nlohmann::json::array();
    for (const auto& g : v.ghosts)
      ghosts.push_back({{"x", g.at.x}, {"y", g.at.y}, {"radius_px", g.radius_px}, {"k", g.k}});
    const auto& h = v.registration.view_to_reference;
    views.push_back({{"index", i},
                     {"name", v.name},
                     {"reference", static_cast<int>(i) == f.reference},
                     {"homography", {h(0, 0), h(0, 1), h(0, 2), h(1, 0), h(1, 1), h(1, 2), h(2, 0), h(2, 1), h(2, 2)}},
                     {"shift_px", {v.registration.centre_shift.x, v.registration.centre_shift.y}},
                     {"feature_inliers", v.registration.inliers},
                     {"layers", v.registration.layer_count()},
                     {"layer_fits", layer_fits(v.registration)},
                     {"ecc", v.registration.ecc},
                     {"ecc_refined", v.registration.ecc_refined},
                     {"masked_fraction", v.masked_fraction},
                     {"ghosts", ghosts}});
  }
  nlohmann::json ratios = nlohmann::json::array();
  for (const auto& r : f.lens.ratios) ratios.push_back({{"k", r.k}, {"radius_px", r.radius_px}});
  const long pixels = static_cast<long>(f.support.total());
  return {
      {"reference", f.reference},
      {"estimator", to_string(f.estimator)},
      {"max_layers", f.max_layers},
      {"lens",
       {{"source", f.lens_source},
        {"centre", {f.lens.centre.x, f.lens.centre.y}},
        {"ratios", ratios},
        {"note", f.note}}},
      {"views", views},
      {"mean_support", f.mean_support},
      {"unsupported_pixels", f.unsupported_pixels},
      {"unsupported_fraction", pixels ? static_cast<double>(f.unsupported_pixels) / static_cast<double>(pixels) : 0.0},
      {"elapsed_ms", f.elapsed_ms}};
}

}  // namespace flarerig
