// PSF field analysis: per-point metrics against the reference, the summary, heatmap and contact sheet.
#include "daemon/analysis/psf_field.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>
#include <opencv2/imgproc.hpp>

#include "daemon/analysis/psf_heatmap.h"

namespace flarerig {
namespace {

cv::Mat log_tile(const PsfPatch& p, int side) {
  cv::Mat tile(side, side, CV_8UC3, cv::Scalar(40, 40, 40));
  if (!p.ok) return tile;
  cv::Mat l;
  cv::log(p.psf + 1e-7, l);
  l = (l - std::log(1e-7)) / (std::log(1.0) - std::log(1e-7)) * 255.0;  // 1e-7 .. 1 -> 0 .. 255
  cv::Mat u8, big;
  l.convertTo(u8, CV_8U);
  cv::resize(u8, big, cv::Size(side, side), 0, 0, cv::INTER_NEAREST);
  cv::applyColorMap(big, tile, cv::COLORMAP_INFERNO);
  return tile;
}

}  // namespace

cv::Rect field_window(cv::Point2d expected, cv::Size frame, int max_radius) {
  const int reach = max_radius + 16;
  return cv::Rect(static_cast<int>(expected.x) - reach, static_cast<int>(expected.y) - reach, 2 * reach + 1,
                  2 * reach + 1) &
         cv::Rect(0, 0, frame.width, frame.height);
}

Result<FieldResult> analyze_psf_field(const std::vector<FieldPoint>& points, cv::Size frame, int max_radius,
                                      const cv::Mat& plate_mm_to_px, const FieldFitOptions& fit_options) {
  if (points.empty()) return fail(ErrorCode::BadInput, "no source positions to analyse");
  std::vector<PsfPatch> psfs;
  for (const auto& pt : points) {
    // Merge only the window the PSF can occupy: the rest of the frame cannot change the result. The
    // window is clipped by the frame only where the frame ends, so truncation is still seen.
    const int reach = max_radius + 16;
    const cv::Rect win = field_window(pt.expected, frame, max_radius);
    if (win.empty()) {
      psfs.push_back({});
      psfs.back().reason = "the position is outside the frame";
      continue;
    }
    const cv::Rect local = win - pt.offset;
    std::vector<BracketFrame> cut;
    for (const auto& b : pt.bracket) {
      if ((local & cv::Rect(0, 0, b.linear.cols, b.linear.rows)) != local)
        return fail(ErrorCode::BadInput, pt.offset == cv::Point(0, 0)
                                             ? "every frame of a field must have the same size"
                                             : "a cut-out bracket does not cover its analysis window");
      cut.push_back({b.linear(local).clone(), b.exposure_s});
    }
    if (!pt.dark_per_s.empty() && (local & cv::Rect(0, 0, pt.dark_per_s.cols, pt.dark_per_s.rows)) != local)
      return fail(ErrorCode::BadInput, "the dark frame does not cover the analysis window");
    auto hdr = merge_hdr(cut, pt.dark_per_s.empty() ? cv::Mat() : cv::Mat(pt.dark_per_s(local)));
    if (!hdr) return std::unexpected(hdr.error());
    // extract_psf judges truncation against the window; move the window edges that are inside the frame
    // out of reach by padding them (the padding holds no light).
    const int left = win.x > 0 ? reach : 0, top = win.y > 0 ? reach : 0;
    const int right = win.br().x < frame.width ? reach : 0, bottom = win.br().y < frame.height ? reach : 0;
    cv::copyMakeBorder(hdr->radiance, hdr->radiance, top, bottom, left, right, cv::BORDER_CONSTANT, 0);
    cv::copyMakeBorder(hdr->unresolved, hdr->unresolved, top, bottom, left, right, cv::BORDER_CONSTANT, 0);
    const cv::Point2d origin(win.x - left, win.y - top);
    PsfPatch p = extract_psf(*hdr, pt.expected - origin, max_radius);
    p.centroid += origin;
    psfs.push_back(p);
  }
  // Reference: the usable, untruncated PSF nearest the frame centre.
  const cv::Point2d c((frame.width - 1) / 2.0, (frame.height - 1) / 2.0);
  int ref = -1;
  for (size_t i = 0; i < psfs.size(); ++i) {
    if (!psfs[i].ok || psfs[i].truncated || psfs[i].overlapping) continue;
    if (ref < 0 || cv::norm(points[i].expected - c) < cv::norm(points[static_cast<size_t>(ref)].expected - c))
      ref = static_cast<int>(i);
  }
  if (ref < 0) return fail(ErrorCode::BadInput, "no usable PSF in the field (every patch is empty or truncated)");
  FieldResult out;
  nlohmann::json list = nlohmann::json::array();
  std::vector<double> scores;
  size_t scored = 0;  // comparable points, the reference included
  int worst = -1;
  std::vector<PsfSimilarity> sims;
  for (size_t i = 0; i < psfs.size(); ++i) {
    const auto& p = psfs[i];
    const PsfSimilarity s = compare_psfs(psfs[static_cast<size_t>(ref)], p);
    sims.push_back(s);
    nlohmann::json j = {{"x_px", points[i].expected.x},
                        {"y_px", points[i].expected.y},
                        {"ok", p.ok},
                        {"truncated", p.truncated},
                        {"clipped", p.clipped},
                        {"overlapping", p.overlapping},
                        {"reason", !p.reason.empty() ? p.reason : s.reason},
                        {"comparable", s.comparable}};
    if (p.ok)
      j.update({{"centroid_x", p.centroid.x},
                {"centroid_y", p.centroid.y},
                {"radius", p.radius},
                {"ee50", p.ee50},
                {"ee80", p.ee80},
                {"ee95", p.ee95},
                {"streak_deg", p.streak_deg},
                {"streak_coherence", p.streak_coherence}});
    if (s.comparable) {
      j.update({{"log_ncc", s.log_ncc},
                {"spectrum", s.spectrum},
                {"ee80_ratio", s.ee80_ratio},
                {"streak_angle_diff_deg",
                 s.streak_defined ? nlohmann::json(s.streak_angle_diff_deg) : nlohmann::json(nullptr)}});
      ++scored;
      // The reference against itself scores 1 by construction: it is not evidence, so min / median /
      // worst are over the other points.
      if (static_cast<int>(i) != ref) {
        scores.push_back(s.log_ncc);
        if (worst < 0 || s.log_ncc < sims[static_cast<size_t>(worst)].log_ncc) worst = static_cast<int>(i);
      }
    }
    j["reference"] = static_cast<int>(i) == ref;
    list.push_back(j);
  }
  std::vector<double> sorted = scores;
  std::sort(sorted.begin(), sorted.end());
  // Pairwise: every comparable pair, not only against the centre (the reference could be the odd one).
  std::vector<double> pairwise;
  std::vector<std::pair<double, double>>
      pairs_by_distance;  // every pair's separation and score: the field fit's samples
  for (size_t i = 0; i < psfs.size(); ++i)
    for (size_t k = i + 1; k < psfs.size(); ++k)
      if (const PsfSimilarity s = compare_psfs(psfs[i], psfs[k]); s.comparable) {
        pairwise.push_back(s.log_ncc);
        pairs_by_distance.emplace_back(cv::norm(points[i].expected - points[k].expected), s.log_ncc);
      }
  std::sort(pairwise.begin(), pairwise.end());
  // Similarity against distance from the reference: the curve, its fit, the threshold radius.
  std::vector<std::pair<double, double>> by_distance;
  for (size_t i = 0; i < psfs.size(); ++i)
    if (sims[i].comparable && static_cast<int>(i) != ref)
      by_distance.emplace_back(cv::norm(points[i].expected - points[static_cast<size_t>(ref)].expected),
                               sims[i].log_ncc);
  out.fit = fit_field_similarity(by_distance, frame.width, fit_options, std::move(pairs_by_distance));
  auto or_null = [](const std::vector<double>& v, size_t i) {
    return v.empty() ? nlohmann::json(nullptr) : nlohmann::json(v[i]);
  };
  out.report = {
      {"reference",
       {{"x_px", points[static_cast<size_t>(ref)].expected.x}, {"y_px", points[static_cast<size_t>(ref)].expected.y}}},
      {"points", list},
      {"summary",
       {{"scored", scored},
        {"flagged", psfs.size() - scored},
        {"min_log_ncc", sorted.empty() ? nlohmann::json(nullptr) : nlohmann::json(sorted.front())},
        {"median_log_ncc", sorted.empty() ? nlohmann::json(nullptr) : nlohmann::json(sorted[sorted.size() / 2])},
        {"pairs", pairwise.size()},
        {"pairwise_min_log_ncc", or_null(pairwise, 0)},
        {"pairwise_median_log_ncc", or_null(pairwise, pairwise.size() / 2)},
        {"worst_point", worst < 0 ? nlohmann::json(nullptr) : list[static_cast<size_t>(worst)]},
        {"field_similarity", out.fit.to_json()}}}};
  out.report["field_similarity"] = out.fit.to_json();
  out.field_curve = render_field_curve(out.fit);

  // Heatmap: colours scaled to the scores, each point labelled (psf_heatmap.h).
  std::vector<HeatmapPoint> marks;
  for (size_t i = 0; i < points.size(); ++i) {
    const bool is_ref = static_cast<int>(i) == ref;
    // Four decimals: a lens that keeps its PSF scores 0.999x everywhere and three would all read 1.000.
    const std::string label = is_ref                ? "reference"
                              : sims[i].comparable  ? fmt::format("{:.4f}", sims[i].log_ncc)
                              : psfs[i].truncated   ? "border"
                              : psfs[i].overlapping ? "overlap"
                                                    : "n/a";
    marks.push_back({points[i].expected, sims[i].comparable ? std::optional<double>(sims[i].log_ncc) : std::nullopt,
                     label, is_ref});
  }
  std::optional<HeatmapRadius> circle;
  if (out.fit.radius_px)
    circle = HeatmapRadius{points[static_cast<size_t>(ref)].expected, *out.fit.radius_px, out.fit.threshold,
                           out.fit.radius_is_bound};
  out.heatmap = render_similarity_heatmap(marks, frame, plate_mm_to_px, circle).image;

  // Contact sheet: PSFs in field order (rows by y, then x), log-scaled 1e-7 .. 1.
  std::vector<size_t> order(points.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::sort(order.begin(), order.end(), [&](size_t a, size_t b) {
    const auto& pa = points[a].expected;
    const auto& pb = points[b].expected;
    return std::abs(pa.y - pb.y) > 20 ? pa.y < pb.y : pa.x < pb.x;
  });
  const int side = 128, cols = std::max(1, static_cast<int>(std::ceil(std::sqrt(static_cast<double>(points.size()) *
                                                                                frame.width / frame.height))));
  const int rows = static_cast<int>((points.size() + static_cast<size_t>(cols) - 1) / static_cast<size_t>(cols));
  out.contact_sheet = cv::Mat(rows * (side + 18), cols * side, CV_8UC3, cv::Scalar(0, 0, 0));
  for (size_t k = 0; k < order.size(); ++k) {
    const size_t i = order[k];
    const int r = static_cast<int>(k) / cols, cc = static_cast<int>(k) % cols;
    log_tile(psfs[i], side).copyTo(out.contact_sheet(cv::Rect(cc * side, r * (side + 18), side, side)));
    const std::string label = fmt::format("({:.0f},{:.0f}) {}", points[i].expected.x, points[i].expected.y,
                                          static_cast<int>(i) == ref ? std::string("reference")
                                          : sims[i].comparable       ? fmt::format("{:.4f}", sims[i].log_ncc)
                                          : psfs[i].truncated        ? "border"
                                          : psfs[i].overlapping      ? "overlap"
                                                                     : "n/a");
    cv::putText(out.contact_sheet, label, {cc * side + 3, r * (side + 18) + side + 13}, cv::FONT_HERSHEY_SIMPLEX, 0.35,
                cv::Scalar(220, 220, 220), 1, cv::LINE_AA);
  }
  return out;
}

}  // namespace flarerig
