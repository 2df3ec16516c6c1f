// Sequential RANSAC for the layers, a residual vote for the labels, ECC per layer on its own pixels.
#include "daemon/analysis/layered_registration.h"

#include <algorithm>
#include <cmath>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

namespace flarerig {
namespace {

cv::Matx33d to_matx(const cv::Mat& m) {
  cv::Mat d;
  m.convertTo(d, CV_64F);
  cv::Matx33d out;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) out(r, c) = d.at<double>(r, c);
  return out;
}

cv::Point2d apply(const cv::Matx33d& h, cv::Point2d p) {
  const cv::Vec3d q = h * cv::Vec3d(p.x, p.y, 1);
  return {q[0] / q[2], q[1] / q[2]};
}

bool usable_at(const cv::Mat& mask, cv::Point2f p) {
  if (mask.empty()) return true;
  const int x = std::clamp(static_cast<int>(std::lround(p.x)), 0, mask.cols - 1),
            y = std::clamp(static_cast<int>(std::lround(p.y)), 0, mask.rows - 1);
  return mask.at<unsigned char>(y, x) != 0;
}

// Median distance between where two homographies send the points: a "layer" that agrees with one found
// already to within the RANSAC threshold is that layer's matches just beyond it, not a new depth.
double median_disagreement(const cv::Matx33d& a, const cv::Matx33d& b, const std::vector<cv::Point2f>& points) {
  std::vector<double> d;
  d.reserve(points.size());
  for (const auto& p : points) d.push_back(cv::norm(apply(a, p) - apply(b, p)));
  if (d.empty()) return 0;
  std::nth_element(d.begin(), d.begin() + static_cast<long>(d.size() / 2), d.end());
  return d[d.size() / 2];
}

// ECC (as register_view refines one homography) on the layer's own pixels; kept only when it stays near
// the feature answer at the layer's centroid (a diverged ECC jumps by pixels).
void refine_layer(const cv::Mat& ref, const cv::Mat& view, const cv::Mat& mask, ReducedLayer& layer,
                  const ViewRegistrationOptions& o) {
  const cv::Moments m = cv::moments(mask, true);
  if (m.m00 < 0.005 * static_cast<double>(mask.total())) return;  // too few pixels for a stable ECC
  cv::Mat warp;
  cv::Mat(layer.view_to_reference.inv()).convertTo(warp, CV_32F);
  try {
    const cv::TermCriteria stop(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, o.ecc_iterations, 1e-6);
    const double ecc = cv::findTransformECC(ref, view, warp, cv::MOTION_HOMOGRAPHY, stop, mask, 5);
    const cv::Matx33d refined = to_matx(warp).inv();
    const cv::Point2d c(m.m10 / m.m00, m.m01 / m.m00);
    if (cv::norm(apply(layer.view_to_reference, c) - apply(refined, c)) < 2.0 * std::max(1.0, o.ransac_px)) {
      layer.view_to_reference = refined;
      layer.ecc_refined = true;
      layer.ecc = ecc;
    }
  } catch (const cv::Exception&) {
    // did not converge: the feature homography stands
  }
}

double lower_quartile(const cv::Mat& m) {
  std::vector<float> v;
  v.reserve(m.total());
  for (int y = 0; y < m.rows; y += 2) {  // every other row and column: a quartile does not need them all
    const float* row = m.ptr<float>(y);
    for (int x = 0; x < m.cols; x += 2) v.push_back(row[x]);
  }
  if (v.empty()) return 0;
  std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 4), v.end());
  return v[v.size() / 4];
}

std::vector<cv::Matx33d> homographies(const ReducedLayers& r) {
  std::vector<cv::Matx33d> out;
  for (const auto& l : r.layers) out.push_back(l.view_to_reference);
  return out;
}

// Labels for the layers, dropping further layers that win too little of the frame (a plane of a few
// stray matches, a ghost's own motion) until every one left holds its share; one left: no labels.
void settle_labels(const cv::Mat& ref, const cv::Mat& view, ReducedLayers& r, const ViewRegistrationOptions& o) {
  while (r.layers.size() > 1) {
    r.labels = label_layers(ref, view, homographies(r), o);
    size_t smallest = 0;
    for (size_t j = 0; j < r.layers.size(); ++j) {
      r.layers[j].frame_fraction =
          cv::countNonZero(r.labels == static_cast<int>(j)) / static_cast<double>(r.labels.total());
      if (j > 0 && (smallest == 0 || r.layers[j].frame_fraction < r.layers[smallest].frame_fraction)) smallest = j;
    }
    if (r.layers[smallest].frame_fraction >= o.min_layer_fraction) return;
    r.layers.erase(r.layers.begin() + static_cast<long>(smallest));
  }
  r.labels.release();
  r.layers[0].frame_fraction = 1;
}

}  // namespace

cv::Mat label_layers(const cv::Mat& ref, const cv::Mat& view, const std::vector<cv::Matx33d>& hs,
                     const ViewRegistrationOptions& o) {
  const cv::Size size = ref.size(), box(o.layer_window_px, o.layer_window_px);
  const cv::Mat ones(view.size(), CV_8U, cv::Scalar(255));
  cv::Mat labels = cv::Mat::zeros(size, CV_8U), best;
  for (size_t j = 0; j < hs.size(); ++j) {
    cv::Mat warped, cover, diff, residual;
    cv::warpPerspective(view, warped, cv::Mat(hs[j]), size, cv::INTER_LINEAR, cv::BORDER_CONSTANT);
    cv::warpPerspective(ones, cover, cv::Mat(hs[j]), size, cv::INTER_NEAREST, cv::BORDER_CONSTANT);
    cv::absdiff(warped, ref, diff);
    diff.setTo(1.0, cover == 0);  // the tone is in [0, 1]: outside the view is as bad as it gets
    cv::boxFilter(diff, residual, CV_32F, box, cv::Point(-1, -1), true, cv::BORDER_REFLECT);
    if (j == 0) {
      // A further layer must beat the dominant one clearly: in flat regions every warp fits as well
      // (noise alone decides), and there the dominant layer is as right as any. Clearly = by a margin
      // relative to the dominant residual and, absolutely, by a part of the frame's noise level (the
      // residual where the dominant layer fits: its lower quartile; the square-root tone keeps shot
      // noise about level across brightness).
      const double noise = lower_quartile(residual);
      const cv::Mat relative = residual * (1.0 - o.layer_margin), absolute = residual - o.layer_noise_floor * noise;
      cv::min(relative, absolute, best);
      continue;
    }
    const cv::Mat wins = residual < best;
    labels.setTo(static_cast<int>(j), wins);
    residual.copyTo(best, wins);
  }
  cv::medianBlur(labels, labels, 5);
  return labels;
}

ReducedLayers fit_layers(const cv::Mat& ref, const cv::Mat& view, const std::vector<cv::Point2f>& pv,
                         const std::vector<cv::Point2f>& pr, const std::vector<unsigned char>& dominant_inliers,
                         const cv::Matx33d& dominant, const cv::Mat& ref_usable, const cv::Mat& view_usable,
                         const ViewRegistrationOptions& o) {
  ReducedLayers out;
  out.layers.push_back(
      {dominant, static_cast<int>(std::count(dominant_inliers.begin(), dominant_inliers.end(), 1)), false, 0, 1});
  std::vector<size_t> rest;
  for (size_t i = 0; i < pv.size() && i < dominant_inliers.size(); ++i)
    if (!dominant_inliers[i] && usable_at(ref_usable, pr[i]) && usable_at(view_usable, pv[i])) rest.push_back(i);
  // Every round takes at least min_inliers matches out, so it ends.
  while (static_cast<int>(out.layers.size()) < o.max_layers &&
         rest.size() >= static_cast<size_t>(std::max(4, o.min_inliers))) {
    std::vector<cv::Point2f> a, b;
    for (size_t i : rest) a.push_back(pv[i]), b.push_back(pr[i]);
    std::vector<unsigned char> in;
    const cv::Mat h = cv::findHomography(a, b, cv::RANSAC, o.ransac_px, in, 4000, 0.999);
    const int n = static_cast<int>(std::count(in.begin(), in.end(), 1));
    if (h.empty() || n < o.min_inliers) break;
    const cv::Matx33d hm = to_matx(h);
    std::vector<cv::Point2f> taken;
    std::vector<size_t> left;
    for (size_t k = 0; k < rest.size(); ++k) {
      if (in[k])
        taken.push_back(a[k]);
      else
        left.push_back(rest[k]);
    }
    rest = std::move(left);
    bool known = false;
    for (const auto& l : out.layers)
      known = known || median_disagreement(l.view_to_reference, hm, taken) < 2.0 * std::max(1.0, o.ransac_px);
    if (!known) out.layers.push_back({hm, n, false, 0, 0});
  }
  settle_labels(ref, view, out, o);
  if (out.layers.size() == 1) return out;
  // Each layer's homography refined on its own pixels (eroded: the labels' edges are a window wide),
  // then the labels again with the refined homographies.
  const cv::Mat inner =
      cv::getStructuringElement(cv::MORPH_RECT, cv::Size(2 * o.layer_window_px + 1, 2 * o.layer_window_px + 1));
  if (o.refine_ecc)
    for (size_t j = 0; j < out.layers.size(); ++j) {
      cv::Mat mask = out.labels == static_cast<int>(j);
      cv::erode(mask, mask, inner);
      if (!ref_usable.empty()) mask &= ref_usable;
      refine_layer(ref, view, mask, out.layers[j], o);
    }
  settle_labels(ref, view, out, o);
  return out;
}

}  // namespace flarerig
