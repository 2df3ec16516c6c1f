// RANSAC + IRLS fit of the optical centre from ghosts on source-centre lines (see ghost_model.h).
#include "daemon/analysis/ghost_model.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <set>

namespace flarerig {
namespace {

double cross(cv::Point2d a, cv::Point2d b) { return a.x * b.y - a.y * b.x; }

// Intersection of the line p1-q1 with the line p2-q2; false when they are (nearly) parallel.
bool intersect(cv::Point2d p1, cv::Point2d q1, cv::Point2d p2, cv::Point2d q2, cv::Point2d& out) {
  const cv::Point2d d1 = q1 - p1, d2 = q2 - p2;
  const double den = cross(d1, d2);
  if (std::abs(den) < 0.02 * cv::norm(d1) * cv::norm(d2)) return false;  // within ~1 degree
  out = p1 + d1 * (cross(p2 - p1, d2) / den);
  return true;
}

struct Best {
  int source = -1;
  double distance = 0, k = 0;
};

Best best_source(cv::Point2d g, const std::vector<cv::Point2d>& sources, cv::Point2d c, const GhostModelOptions& o) {
  Best best;
  for (size_t i = 0; i < sources.size(); ++i) {
    if (cv::norm(sources[i] - c) < 1.0) continue;  // a source on the centre has no line
    const double k = ghost_ratio(g, sources[i], c);
    if (k < o.min_k || k > o.max_k || std::abs(k) < o.min_abs_k) continue;
    const double d = ghost_line_distance(g, sources[i], c);
    if (best.source < 0 || d < best.distance) best = {static_cast<int>(i), d, k};
  }
  return best;
}

std::vector<GhostAssignment> assign(const std::vector<cv::Point2d>& sources, const std::vector<GhostCandidate>& cands, cv::Point2d c,
                                    double tolerance, const GhostModelOptions& o) {
  std::vector<GhostAssignment> out;
  for (size_t j = 0; j < cands.size(); ++j) {
    const Best b = best_source({cands[j].x_px, cands[j].y_px}, sources, c, o);
    if (b.source >= 0 && b.distance <= tolerance) out.push_back({static_cast<int>(j), b.source, b.k, b.distance});
  }
  return out;
}

int distinct_sources(const std::vector<GhostAssignment>& a) {
  std::set<int> s;
  for (const auto& g : a) s.insert(g.source);
  return static_cast<int>(s.size());
}

// Truncated quadratic cost of a centre over every candidate, weighted by how clearly each stands out
// (hundreds of faint noise blobs must not outvote a few clear ghosts).
double centre_cost(const std::vector<cv::Point2d>& sources, const std::vector<GhostCandidate>& cands, cv::Point2d c, const GhostModelOptions& o) {
  const double t2 = o.line_tolerance_px * o.line_tolerance_px;
  double cost = 0;
  for (const auto& g : cands) {
    const Best b = best_source({g.x_px, g.y_px}, sources, c, o);
    cost += std::max(1.0, g.snr) * (b.source >= 0 ? std::min(b.distance * b.distance, t2) : t2);
  }
  return cost;
}

// Iteratively reweighted least squares: each ghost's distance from its source-centre line is linear in c
// once the factor |g - s| / |c - s| is taken from the previous iterate.
cv::Point2d refine_centre(const std::vector<cv::Point2d>& sources, const std::vector<GhostCandidate>& cands, cv::Point2d c, const GhostModelOptions& o) {
  for (int iter = 0; iter < 20; ++iter) {
    const auto inliers = assign(sources, cands, c, o.line_tolerance_px * (iter == 0 ? 1.5 : 1.0), o);
    if (distinct_sources(inliers) < 2) break;
    cv::Matx22d a = cv::Matx22d::zeros();
    cv::Vec2d b(0, 0);
    for (const auto& gi : inliers) {
      const cv::Point2d s = sources[static_cast<size_t>(gi.source)];
      const cv::Point2d u = cv::Point2d(cands[static_cast<size_t>(gi.candidate)].x_px, cands[static_cast<size_t>(gi.candidate)].y_px) - s;
      const double len = cv::norm(u), cs = cv::norm(c - s);
      if (len < 1e-9 || cs < 1e-9) continue;
      const cv::Vec2d n = cv::Vec2d(-u.y, u.x) * ((len / cs) / len);
      const double r = n.dot(cv::Vec2d(c.x - s.x, c.y - s.y));
      const double huber = 0.5 * o.line_tolerance_px;
      const double w = std::max(1.0, cands[static_cast<size_t>(gi.candidate)].snr) * (std::abs(r) <= huber ? 1.0 : huber / std::abs(r));
      a += w * n * n.t();
      b += w * n * n.dot(cv::Vec2d(s.x, s.y));
    }
    if (std::abs(cv::determinant(a)) < 1e-12 * std::pow(cv::trace(a), 2)) break;
    const cv::Vec2d next = a.inv() * b;
    const cv::Point2d moved(next[0], next[1]);
    const double step = cv::norm(moved - c);
    c = moved;
    if (step < 1e-4) break;
  }
  return c;
}

// Keeps the ghosts whose ratio k a ghost of another source shares: a lens's ghosts come in families.
std::vector<GhostAssignment> shared_k_only(const std::vector<GhostAssignment>& in, const GhostModelOptions& o) {
  std::vector<GhostAssignment> out;
  for (const auto& a : in) {
    bool shared = false;
    for (const auto& b : in)
      if (b.source != a.source && std::abs(b.k - a.k) <= o.k_tolerance * std::max(1.0, std::abs(a.k))) shared = true;
    if (shared) out.push_back(a);
  }
  return out;
}

GhostModelFit fit_single_source(cv::Point2d s, const std::vector<GhostCandidate>& cands, cv::Size image, const GhostModelOptions& o) {
  GhostModelFit fit;
  fit.note = "one light source: the optical centre is only known to lie on its ghost line";
  int best_count = 0;
  cv::Point2d best_dir;
  for (const auto& a : cands) {
    cv::Point2d d = cv::Point2d(a.x_px, a.y_px) - s;
    if (cv::norm(d) < 1) continue;
    d *= 1.0 / cv::norm(d);
    int count = 0;
    for (const auto& b : cands) count += std::abs(cross(d, cv::Point2d(b.x_px, b.y_px) - s)) <= o.line_tolerance_px ? 1 : 0;
    if (count > best_count) best_count = count, best_dir = d;
  }
  if (best_count < 2) {
    fit.note = "one light source and no two ghosts on a common line through it: no centre";
    return fit;
  }
  // Least-squares direction through s of the inliers (smallest eigenvector of their scatter).
  cv::Matx22d scatter = cv::Matx22d::zeros();
  for (const auto& b : cands) {
    const cv::Point2d u = cv::Point2d(b.x_px, b.y_px) - s;
    if (std::abs(cross(best_dir, u)) <= o.line_tolerance_px) scatter += cv::Matx22d(u.x * u.x, u.x * u.y, u.x * u.y, u.y * u.y);
  }
  cv::Mat values, vectors;
  cv::eigen(cv::Mat(scatter), values, vectors);
  const cv::Point2d dir(vectors.at<double>(0, 0), vectors.at<double>(0, 1));  // largest eigenvalue: along the line
  const cv::Point2d mid((image.width - 1) / 2.0, (image.height - 1) / 2.0);
  fit.constraint = CentreConstraint::Line;
  fit.line_direction = dir;
  fit.centre = s + dir * dir.dot(mid - s);
  const std::vector<cv::Point2d> one{s};
  fit.ghosts = assign(one, cands, fit.centre, o.line_tolerance_px, o);
  return fit;
}

}  // namespace

const char* to_string(CentreConstraint c) {
  switch (c) {
    case CentreConstraint::Point: return "point";
    case CentreConstraint::Line: return "line";
    default: return "none";
  }
}

double ghost_line_distance(cv::Point2d g, cv::Point2d s, cv::Point2d c) {
  const cv::Point2d d = s - c;
  const double len = cv::norm(d);
  return len > 0 ? std::abs(cross(g - c, d)) / len : cv::norm(g - c);
}

double ghost_ratio(cv::Point2d g, cv::Point2d s, cv::Point2d c) {
  const cv::Point2d d = s - c;
  const double len2 = d.dot(d);
  return len2 > 0 ? -(g - c).dot(d) / len2 : 0.0;
}

GhostModelFit fit_ghost_model(const std::vector<cv::Point2d>& sources, const std::vector<GhostCandidate>& cands, cv::Size image,
                              const GhostModelOptions& o) {
  GhostModelFit fit;
  if (sources.empty()) {
    fit.note = "no light source in the frame: nothing to assign ghosts to";
    return fit;
  }
  if (cands.empty()) {
    fit.note = "no ghost candidates";
    return fit;
  }
  if (sources.size() == 1) {
    fit = fit_single_source(sources[0], cands, image, o);
  } else {
    const cv::Point2d mid((image.width - 1) / 2.0, (image.height - 1) / 2.0);
    const double reach = o.max_decentre_fraction * std::hypot(image.width, image.height);
    std::mt19937_64 rng(o.seed);
    const int n = static_cast<int>(sources.size()), m = static_cast<int>(cands.size());
    const int strong = std::min(m, 30);  // candidates come strongest first
    std::uniform_int_distribution<int> pick_source(0, n - 1), pick_any(0, m - 1), pick_strong(0, strong - 1);
    std::bernoulli_distribution prefer_strong(0.85);
    cv::Point2d best = mid;
    double best_cost = centre_cost(sources, cands, mid, o);
    for (int it = 0; it < o.iterations; ++it) {
      const int i = pick_source(rng), j = pick_source(rng);
      const int a = prefer_strong(rng) ? pick_strong(rng) : pick_any(rng), b = prefer_strong(rng) ? pick_strong(rng) : pick_any(rng);
      if (i == j || a == b) continue;
      cv::Point2d c;
      if (!intersect(sources[i], {cands[a].x_px, cands[a].y_px}, sources[j], {cands[b].x_px, cands[b].y_px}, c)) continue;
      if (cv::norm(c - mid) > reach) continue;
      const double ka = ghost_ratio({cands[a].x_px, cands[a].y_px}, sources[i], c), kb = ghost_ratio({cands[b].x_px, cands[b].y_px}, sources[j], c);
      if (ka < o.min_k || ka > o.max_k || kb < o.min_k || kb > o.max_k || std::abs(ka) < o.min_abs_k || std::abs(kb) < o.min_abs_k) continue;
      const double cost = centre_cost(sources, cands, c, o);
      if (cost < best_cost) best_cost = cost, best = c;
    }
    cv::Point2d c = refine_centre(sources, cands, best, o);
    auto ghosts = assign(sources, cands, c, o.line_tolerance_px, o);
    if (o.require_shared_k) {
      ghosts = shared_k_only(ghosts, o);
      std::vector<GhostCandidate> kept;
      for (const auto& g : ghosts) kept.push_back(cands[static_cast<size_t>(g.candidate)]);
      if (distinct_sources(ghosts) >= 2) c = refine_centre(sources, kept, c, o);
      ghosts = shared_k_only(assign(sources, cands, c, o.line_tolerance_px, o), o);
    }
    if (distinct_sources(ghosts) < 2) {
      fit.note = "no ghosts of two or more sources on common source-centre lines: no centre";
      return fit;
    }
    fit.constraint = CentreConstraint::Point;
    fit.centre = c;
    fit.ghosts = std::move(ghosts);
  }
  double assigned = 0, total = 0, sq = 0;
  for (const auto& c : cands) total += c.energy;
  for (const auto& g : fit.ghosts) {
    assigned += cands[static_cast<size_t>(g.candidate)].energy;
    sq += g.line_distance_px * g.line_distance_px;
  }
  fit.centrosymmetry = total > 0 ? assigned / total : 0;
  fit.rms_line_distance_px = fit.ghosts.empty() ? 0 : std::sqrt(sq / static_cast<double>(fit.ghosts.size()));
  return fit;
}

}  // namespace flarerig
