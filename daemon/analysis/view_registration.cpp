// ORB + RANSAC homography, ECC refinement; both on a reduced copy, scaled back to full resolution.
#include "daemon/analysis/view_registration.h"

#include "daemon/analysis/layered_registration.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <opencv2/calib3d.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

namespace flarerig {
namespace {

// Full-resolution -> reduced pixel coordinates as cv::resize samples them: x_r = (x + 0.5) s - 0.5.
cv::Matx33d scale_matrix(double s) { return {s, 0, 0.5 * s - 0.5, 0, s, 0.5 * s - 0.5, 0, 0, 1}; }

cv::Matx33d to_matx(const cv::Mat& m) {
  cv::Mat d;
  m.convertTo(d, CV_64F);
  cv::Matx33d out;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) out(r, c) = d.at<double>(r, c);
  return out;
}

cv::Mat to_u8(const cv::Mat& tone) {
  cv::Mat u8;
  tone.convertTo(u8, CV_8U, 255.0);
  return u8;
}

// Light sources, their glare and clipped cores do not move like the scene's structure would under a
// sub-pixel warp (and a ghost passing over one changes it): ECC ignores them.
cv::Mat ecc_mask(const cv::Mat& tone) {
  cv::Mat bright = tone > 0.85;
  const int r = std::max(3, tone.cols / 100);
  cv::dilate(bright, bright, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * r + 1, 2 * r + 1)));
  cv::Mat mask;
  cv::bitwise_not(bright, mask);
  return mask;
}

}  // namespace

cv::Mat registration_image(const cv::Mat& luminance, double scale) {
  cv::Mat reduced = luminance;
  if (scale < 1) cv::resize(luminance, reduced, cv::Size(), scale, scale, cv::INTER_AREA);
  cv::Mat clipped;
  cv::min(cv::max(reduced, 0.0), 1.0, clipped);
  cv::Mat tone;
  cv::sqrt(clipped, tone);
  return tone;
}

Result<ViewRegistration> register_view(const cv::Mat& reference_luminance, const cv::Mat& view_luminance,
                                       const std::string& view_name, const ViewRegistrationOptions& o) {
  if (reference_luminance.size() != view_luminance.size())
    return fail(ErrorCode::BadInput, "view '" + view_name + "' is " + std::to_string(view_luminance.cols) + "x" +
                                         std::to_string(view_luminance.rows) + ", the reference " +
                                         std::to_string(reference_luminance.cols) + "x" +
                                         std::to_string(reference_luminance.rows));
  const double scale =
      std::min(1.0, static_cast<double>(o.max_side) / std::max(reference_luminance.cols, reference_luminance.rows));
  const cv::Mat ref = registration_image(reference_luminance, scale), view = registration_image(view_luminance, scale);

  // Features on a lightly smoothed copy: night noise otherwise makes ORB's corners of its own.
  cv::Mat ref8, view8;
  cv::GaussianBlur(to_u8(ref), ref8, cv::Size(), 1.0);
  cv::GaussianBlur(to_u8(view), view8, cv::Size(), 1.0);
  auto orb = cv::ORB::create(o.features);
  std::vector<cv::KeyPoint> kr, kv;
  cv::Mat dr, dv;
  orb->detectAndCompute(ref8, cv::noArray(), kr, dr);
  orb->detectAndCompute(view8, cv::noArray(), kv, dv);
  if (kr.size() < 8 || kv.size() < 8)
    return fail(ErrorCode::BadInput, "view '" + view_name + "' cannot be registered: too little structure (" +
                                         std::to_string(kv.size()) + " features in the view, " +
                                         std::to_string(kr.size()) + " in the reference)");
  cv::BFMatcher matcher(cv::NORM_HAMMING);
  std::vector<std::vector<cv::DMatch>> knn;
  matcher.knnMatch(dv, dr, knn, 2);
  std::vector<cv::Point2f> pv, pr;
  for (const auto& m : knn)
    if (m.size() == 2 && m[0].distance < 0.8f * m[1].distance) {
      pv.push_back(kv[static_cast<size_t>(m[0].queryIdx)].pt);
      pr.push_back(kr[static_cast<size_t>(m[0].trainIdx)].pt);
    }
  if (pv.size() < static_cast<size_t>(o.min_inliers))
    return fail(ErrorCode::BadInput, "view '" + view_name + "' cannot be registered: " + std::to_string(pv.size()) +
                                         " distinctive feature matches with the reference (at least " +
                                         std::to_string(o.min_inliers) + " needed)");
  std::vector<unsigned char> inlier;
  cv::Mat h = cv::findHomography(pv, pr, cv::RANSAC, o.ransac_px, inlier, 4000, 0.999);
  ViewRegistration out;
  out.inliers = static_cast<int>(std::count(inlier.begin(), inlier.end(), 1));
  if (h.empty() || out.inliers < o.min_inliers)
    return fail(ErrorCode::BadInput, "view '" + view_name + "' cannot be registered: only " +
                                         std::to_string(out.inliers) +
                                         " feature matches agree on one homography (at least " +
                                         std::to_string(o.min_inliers) + " needed; did the scene or the view change?)");
  cv::Matx33d reduced_h = to_matx(h);
  const cv::Matx33d to_full = scale_matrix(scale).inv(), to_reduced = scale_matrix(scale);
  const cv::Vec3d c(view_luminance.cols / 2.0, view_luminance.rows / 2.0, 1);
  auto shift_of = [&c](const cv::Matx33d& full) {
    const cv::Vec3d m = full * c;
    return cv::Point2d(m[0] / m[2] - c[0], m[1] / m[2] - c[1]);
  };

  if (o.max_layers > 1) {
    // Near layers: a homography each. One layer found: on to the single-homography path below, exactly
    // as with max_layers = 1.
    ReducedLayers layered = fit_layers(ref, view, pv, pr, inlier, reduced_h, ecc_mask(ref), ecc_mask(view), o);
    if (layered.layers.size() > 1) {
      for (const auto& l : layered.layers) {
        RegistrationLayer full;
        full.view_to_reference = to_full * l.view_to_reference * to_reduced;
        full.inliers = l.inliers;
        full.ecc_refined = l.ecc_refined;
        full.frame_fraction = l.frame_fraction;
        full.centre_shift = shift_of(full.view_to_reference);
        out.layers.push_back(full);
      }
      if (scale < 1)
        cv::resize(layered.labels, out.labels, view_luminance.size(), 0, 0, cv::INTER_NEAREST);
      else
        out.labels = layered.labels;
      out.view_to_reference = out.layers[0].view_to_reference;
      out.inliers = out.layers[0].inliers;
      out.ecc_refined = out.layers[0].ecc_refined;
      out.ecc = layered.layers[0].ecc;
      out.centre_shift = out.layers[0].centre_shift;
      return out;
    }
  }

  if (o.refine_ecc) {
    // ECC's warp maps template (reference) coordinates into the input (view): the inverse of ours.
    cv::Mat warp;
    cv::Mat(reduced_h.inv()).convertTo(warp, CV_32F);
    try {
      const cv::TermCriteria stop(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, o.ecc_iterations, 1e-6);
      out.ecc = cv::findTransformECC(ref, view, warp, cv::MOTION_HOMOGRAPHY, stop, ecc_mask(ref), 5);
      // Keep ECC only when it stays near the feature answer (a diverged ECC jumps by pixels).
      const cv::Matx33d refined = to_matx(warp).inv();
      const cv::Vec3d c0(ref.cols / 2.0, ref.rows / 2.0, 1);
      const cv::Vec3d a = reduced_h * c0, b = refined * c0;
      if (std::hypot(a[0] / a[2] - b[0] / b[2], a[1] / a[2] - b[1] / b[2]) < 2.0 * std::max(1.0, o.ransac_px)) {
        reduced_h = refined;
        out.ecc_refined = true;
      }
    } catch (const cv::Exception&) {
      out.ecc_refined = false;  // did not converge: the feature homography stands
    }
  }
  out.view_to_reference = to_full * reduced_h * to_reduced;
  out.centre_shift = shift_of(out.view_to_reference);
  return out;
}

cv::Mat warp_to_reference(const cv::Mat& view, const ViewRegistration& r, cv::Size size, int interpolation) {
  cv::Mat out;
  cv::warpPerspective(view, out, cv::Mat(r.view_to_reference), size, interpolation, cv::BORDER_CONSTANT);
  if (r.layers.empty() || r.labels.empty()) return out;
  for (size_t j = 1; j < r.layers.size(); ++j) {
    cv::Mat layer;
    cv::warpPerspective(view, layer, cv::Mat(r.layers[j].view_to_reference), size, interpolation, cv::BORDER_CONSTANT);
    layer.copyTo(out, r.labels == static_cast<int>(j));
  }
  return out;
}

cv::Point2d reference_to_view(const ViewRegistration& r, cv::Point2d p) {
  cv::Matx33d h = r.view_to_reference;
  if (!r.layers.empty() && !r.labels.empty()) {
    const int x = std::clamp(static_cast<int>(std::lround(p.x)), 0, r.labels.cols - 1);
    const int y = std::clamp(static_cast<int>(std::lround(p.y)), 0, r.labels.rows - 1);
    h = r.layers[std::min<size_t>(r.labels.at<unsigned char>(y, x), r.layers.size() - 1)].view_to_reference;
  }
  const cv::Vec3d q = h.inv() * cv::Vec3d(p.x, p.y, 1);
  return {q[0] / q[2], q[1] / q[2]};
}

}  // namespace flarerig
