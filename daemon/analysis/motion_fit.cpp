// IRLS motion fit over tiles and its covariance: the uncertainty the static-check verdict rests on.
#include "daemon/analysis/motion_fit.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace flarerig {
namespace {

double median_of(std::vector<double> v) {
  if (v.empty()) return 0;
  std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

// Two-sided 95 % Student-t quantile over the normal one: widens a scatter-based error for few tiles.
double student_widening(int dof) {
  static const double t975[] = {0, 12.71, 4.30, 3.18, 2.78, 2.57, 2.45, 2.36, 2.31, 2.26, 2.23,
                                2.20, 2.18, 2.16, 2.14, 2.13, 2.12, 2.11, 2.10, 2.09, 2.09};
  if (dof <= 0) return std::numeric_limits<double>::infinity();
  return (dof <= 20 ? t975[dof] : 1.96 + 2.5 / dof) / 1.96;
}

}  // namespace

MotionFit fit_motion(const std::vector<TileShift>& tiles, cv::Point2d c, bool with_rotation) {
  MotionFit m;
  const size_t n = tiles.size();
  const int params = with_rotation ? 3 : 2;
  std::vector<double> robust(n, 1.0), res(n, 0.0);
  auto design = [&](size_t i, double w, cv::Mat& A, cv::Mat& rhs) {
    const double px = tiles[i].centre.x - c.x, py = tiles[i].centre.y - c.y;
    cv::Mat rx = (cv::Mat_<double>(1, 3) << w, 0, -w * py), ry = (cv::Mat_<double>(1, 3) << 0, w, w * px);
    A.push_back(rx.colRange(0, params));
    A.push_back(ry.colRange(0, params));
    rhs.push_back(w * tiles[i].shift.x);
    rhs.push_back(w * tiles[i].shift.y);
  };
  auto solve = [&]() -> bool {
    cv::Mat A(0, params, CV_64F), rhs(0, 1, CV_64F);
    for (size_t i = 0; i < n; ++i)
      if (const double w = std::sqrt(tiles[i].weight * robust[i]); w > 0) design(i, w, A, rhs);
    if (A.rows < A.cols + (with_rotation ? 1 : 0)) return false;
    cv::Mat x;
    cv::solve(A, rhs, x, cv::DECOMP_SVD);
    m.tx = x.at<double>(0);
    m.ty = x.at<double>(1);
    m.theta = with_rotation ? x.at<double>(2) : 0;
    for (size_t i = 0; i < n; ++i) {
      const double px = tiles[i].centre.x - c.x, py = tiles[i].centre.y - c.y;
      res[i] = std::hypot(tiles[i].shift.x - (m.tx - m.theta * py), tiles[i].shift.y - (m.ty + m.theta * px));
    }
    return true;
  };
  std::vector<double> ws;
  for (const auto& t : tiles) ws.push_back(t.weight);
  const double w_median = median_of(ws);
  {
    std::vector<double> xs, ys;
    for (const auto& t : tiles) { xs.push_back(t.shift.x); ys.push_back(t.shift.y); }
    m.tx = median_of(xs);
    m.ty = median_of(ys);
    for (size_t i = 0; i < n; ++i) res[i] = std::hypot(tiles[i].shift.x - m.tx, tiles[i].shift.y - m.ty);
  }
  for (int iter = 0; iter < 10; ++iter) {
    // Scale: median of precision-normalised residuals, never below what a 0.004 px tile would give.
    std::vector<double> z;
    for (size_t i = 0; i < n; ++i) z.push_back(res[i] * std::sqrt(tiles[i].weight));
    const double scale = std::max(1.4826 * median_of(z), 0.004 * std::sqrt(w_median));
    const double cut = 4.685 * scale;
    std::vector<double> before = robust;
    for (size_t i = 0; i < n; ++i) {
      const double u = z[i] / cut;
      robust[i] = u < 1 ? (1 - u * u) * (1 - u * u) : 0.0;
    }
    if (!solve()) break;
    double change = 0;
    for (size_t i = 0; i < n; ++i) change = std::max(change, std::abs(robust[i] - before[i]));
    if (change < 1e-3) break;
  }
  // What the fit rests on: tiles that kept their robust weight and carry real weight.
  const double w_min = 0.1 * w_median;
  double sum2 = 0, sum_w = 0;
  int carrying = 0;
  for (size_t i = 0; i < n; ++i) {
    const double w = tiles[i].weight * robust[i];
    sum2 += w * res[i] * res[i];
    sum_w += w;
    if (robust[i] > 0) ++carrying;
    const bool used = robust[i] > 0.5 && tiles[i].weight >= w_min;
    m.inlier.push_back(used);
    if (used) ++m.inliers;
  }
  m.residual = sum_w > 0 ? std::sqrt(sum2 / sum_w) : 0;

  // Covariance: s^2 (A^T W A)^-1 with s^2 the unit-weight variance from the scatter (2 residual
  // components per tile), floored by the 0.004 px a tile of median weight reaches on exact shifts.
  const double inf = std::numeric_limits<double>::infinity();
  m.sigma_tx = m.sigma_ty = m.sigma_theta = m.sigma_translation = inf;
  const int dof = 2 * carrying - params;
  if (dof <= 0) return m;
  cv::Mat A(0, params, CV_64F), rhs(0, 1, CV_64F);
  for (size_t i = 0; i < n; ++i)
    if (const double w = std::sqrt(tiles[i].weight * robust[i]); w > 0) design(i, w, A, rhs);
  double s2 = 0;
  for (size_t i = 0; i < n; ++i) s2 += tiles[i].weight * robust[i] * res[i] * res[i];
  s2 /= dof;
  s2 = std::max(s2, 0.004 * 0.004 * w_median);
  cv::Mat normal = A.t() * A, cov;
  if (cv::invert(normal, cov, cv::DECOMP_SVD) == 0) return m;
  cov *= s2 * std::pow(student_widening(dof), 2);
  m.sigma_tx = std::sqrt(cov.at<double>(0, 0));
  m.sigma_ty = std::sqrt(cov.at<double>(1, 1));
  if (with_rotation) m.sigma_theta = std::sqrt(cov.at<double>(2, 2));
  else m.sigma_theta = inf;
  const double a = cov.at<double>(0, 0), b = cov.at<double>(0, 1), d = cov.at<double>(1, 1);
  m.sigma_translation = std::sqrt(0.5 * (a + d) + std::sqrt(0.25 * (a - d) * (a - d) + b * b));
  return m;
}

}  // namespace flarerig
