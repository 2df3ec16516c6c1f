// The joint fit of the optical centre and the lens's shared ghost ratios (see ghost_model.h).
#include "daemon/analysis/ghost_model.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <set>
#include <unordered_map>
#include <unordered_set>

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

struct Member {
  int source = 0, candidate = 0;
};

struct Family {
  double k = 0;
  std::vector<Member> members;
  double support = 0;
};

// The candidates, their weights and tolerances, and a grid for "the nearest candidate to a point".
class CandidateIndex {
 public:
  CandidateIndex(const std::vector<GhostCandidate>& cands, const GhostModelOptions& o) : o_(o) {
    for (const auto& c : cands) {
      at_.push_back({c.x_px, c.y_px});
      weight_.push_back(
          std::clamp(c.snr, 1.0, 50.0));  // hundreds of faint noise blobs must not outvote a few clear ghosts
      tolerance_.push_back(o.line_tolerance_px + o.position_tolerance_of_radius * c.radius_px);
      radius_.push_back(c.radius_px);
      max_tolerance_ = std::max(max_tolerance_, tolerance_.back());
    }
    for (size_t i = 0; i < at_.size(); ++i) cells_[key(at_[i])].push_back(static_cast<int>(i));
  }
  size_t size() const { return at_.size(); }
  cv::Point2d at(int i) const { return at_[static_cast<size_t>(i)]; }
  double weight(int i) const { return weight_[static_cast<size_t>(i)]; }
  double tolerance(int i) const { return tolerance_[static_cast<size_t>(i)]; }
  double radius(int i) const { return radius_[static_cast<size_t>(i)]; }
  // The nearest candidate within its tolerance of p that `used` does not hold; -1 if none.
  int nearest(cv::Point2d p, const std::vector<char>& used) const {
    int best = -1;
    double best_d = std::numeric_limits<double>::max();
    const int reach = static_cast<int>(std::ceil(max_tolerance_ / kCell));
    const long cx = cell(p.x), cy = cell(p.y);
    for (long y = cy - reach; y <= cy + reach; ++y)
      for (long x = cx - reach; x <= cx + reach; ++x) {
        auto it = cells_.find(x * 1000003L + y);
        if (it == cells_.end()) continue;
        for (int i : it->second) {
          if (used[static_cast<size_t>(i)]) continue;
          const double d = cv::norm(at_[static_cast<size_t>(i)] - p);
          if (d <= tolerance_[static_cast<size_t>(i)] && d < best_d) best_d = d, best = i;
        }
      }
    return best;
  }

 private:
  static constexpr double kCell = 16;
  static long cell(double v) { return static_cast<long>(std::floor(v / kCell)); }
  static long key(cv::Point2d p) { return cell(p.x) * 1000003L + cell(p.y); }
  const GhostModelOptions& o_;
  std::vector<cv::Point2d> at_;
  std::vector<double> weight_, tolerance_, radius_;
  double max_tolerance_ = 0;
  std::unordered_map<long, std::vector<int>> cells_;
};

bool k_allowed(double k, const GhostModelOptions& o) {
  return k >= o.min_k && k <= o.max_k && std::abs(k) >= o.min_abs_k;
}

int distinct_sources(const std::vector<Member>& members) {
  std::set<int> s;
  for (const auto& m : members) s.insert(m.source);
  return static_cast<int>(s.size());
}

// The members of a family of ratio k about c: for each source, the nearest free candidate to its
// predicted ghost.
Family members_of(double k, cv::Point2d c, const std::vector<cv::Point2d>& sources, const CandidateIndex& idx,
                  std::vector<char>& used) {
  Family f;
  f.k = k;
  for (size_t j = 0; j < sources.size(); ++j) {
    if (cv::norm(sources[j] - c) < 10) continue;  // a source on the centre has its ghosts on itself
    const int m = idx.nearest(c + k * (c - sources[j]), used);
    if (m < 0) continue;
    used[static_cast<size_t>(m)] = 1;  // one candidate is one source's ghost
    f.members.push_back({static_cast<int>(j), m});
    f.support += idx.weight(m);
  }
  for (const auto& m : f.members)
    used[static_cast<size_t>(m.candidate)] = 0;  // the caller decides whether the family is kept
  return f;
}

// One surface pair defocuses every source's ghost alike: a family's ghosts are of one size. Members more
// than 3x off the family's median radius are something else on the line (a source's glare, a window).
Family same_size(const Family& f, const CandidateIndex& idx) {
  if (f.members.size() < 2) return f;
  std::vector<double> r;
  for (const auto& m : f.members) r.push_back(idx.radius(m.candidate));
  std::nth_element(r.begin(), r.begin() + static_cast<long>(r.size() / 2), r.end());
  const double median = r[r.size() / 2];
  Family out;
  out.k = f.k;
  for (const auto& m : f.members) {
    const double ratio = idx.radius(m.candidate) / median;
    if (ratio > 3.0 || ratio < 1.0 / 3.0) continue;
    out.members.push_back(m);
    out.support += idx.weight(m.candidate);
  }
  return out;
}

double mean_k(const Family& f, cv::Point2d c, const std::vector<cv::Point2d>& sources, const CandidateIndex& idx) {
  double num = 0, den = 0;
  for (const auto& m : f.members) {
    const cv::Point2d d = sources[static_cast<size_t>(m.source)] - c;
    num += -(idx.at(m.candidate) - c).dot(d) * idx.weight(m.candidate);
    den += d.dot(d) * idx.weight(m.candidate);
  }
  return den > 0 ? num / den : f.k;
}

// The lens's families about a centre: ratios seeded by every (source, candidate) pair on a
// source-centre line, the best-supported family taken first, until none is shared by enough sources.
std::vector<Family> families_about(cv::Point2d c, const std::vector<cv::Point2d>& sources, const CandidateIndex& idx,
                                   const GhostModelOptions& o) {
  std::vector<double> seeds;
  for (size_t j = 0; j < sources.size(); ++j) {
    if (cv::norm(sources[j] - c) < 10) continue;
    for (int m = 0; m < static_cast<int>(idx.size()); ++m) {
      if (ghost_line_distance(idx.at(m), sources[j], c) > idx.tolerance(m)) continue;
      const double k = ghost_ratio(idx.at(m), sources[j], c);
      if (k_allowed(k, o)) seeds.push_back(k);
    }
  }
  std::sort(seeds.begin(), seeds.end());
  const int need = (o.require_shared_k && sources.size() >= 2) ? 2 : 1;
  std::vector<char> used(idx.size(), 0);
  std::vector<Family> out;
  while (static_cast<int>(out.size()) < o.max_families) {
    Family best;
    double last = std::numeric_limits<double>::lowest();
    for (double k : seeds) {
      if (std::abs(k - last) < 1e-3) continue;
      last = k;
      bool known = false;  // a lens's families are distinct ratios
      for (const auto& f : out) known = known || std::abs(f.k - k) <= o.k_tolerance * std::max(1.0, std::abs(k));
      if (known) continue;
      Family f = members_of(k, c, sources, idx, used);
      if (distinct_sources(f.members) < need) continue;
      f = members_of(mean_k(f, c, sources, idx), c, sources, idx, used);
      f = same_size(f, idx);
      if (distinct_sources(f.members) < need) continue;
      if (f.support > best.support) best = std::move(f);
    }
    if (best.members.empty()) break;
    for (const auto& m : best.members) used[static_cast<size_t>(m.candidate)] = 1;
    out.push_back(std::move(best));
  }
  return out;
}

double support_of(const std::vector<Family>& fs) {
  double s = 0;
  for (const auto& f : fs) s += f.support;
  return s;
}

struct JointSolution {
  cv::Point2d c;
  std::vector<double> k, sigma_k;
  cv::Matx22d covariance = cv::Matx22d::zeros();
  bool determined = false;
};

// Weighted Gauss-Newton on c and every k_i: residual g - c - k_i (c - s_j) for every member.
JointSolution solve_joint(cv::Point2d c, const std::vector<Family>& fs, const std::vector<cv::Point2d>& sources,
                          const CandidateIndex& idx) {
  JointSolution out;
  out.c = c;
  for (const auto& f : fs) out.k.push_back(f.k);
  const int nf = static_cast<int>(fs.size()), p = 2 + nf;
  int rows = 0;
  for (const auto& f : fs) rows += 2 * static_cast<int>(f.members.size());
  if (nf == 0 || rows < p) return out;
  cv::Mat h, hinv;
  double chi2 = 0;
  for (int iter = 0; iter < 8; ++iter) {
    h = cv::Mat::zeros(p, p, CV_64F);
    cv::Mat g = cv::Mat::zeros(p, 1, CV_64F);
    chi2 = 0;
    for (int i = 0; i < nf; ++i)
      for (const auto& m : fs[static_cast<size_t>(i)].members) {
        const cv::Point2d s = sources[static_cast<size_t>(m.source)], q = idx.at(m.candidate);
        const double k = out.k[static_cast<size_t>(i)], w = idx.weight(m.candidate);
        const cv::Point2d r = q - out.c - k * (out.c - s);
        chi2 += w * r.dot(r);
        // d(prediction)/d(cx, cy, k_i): (1 + k) I and (c - s).
        for (int axis = 0; axis < 2; ++axis) {
          double jrow[3] = {axis == 0 ? 1 + k : 0, axis == 1 ? 1 + k : 0, axis == 0 ? out.c.x - s.x : out.c.y - s.y};
          const int col[3] = {0, 1, 2 + i};
          const double res = axis == 0 ? r.x : r.y;
          for (int a = 0; a < 3; ++a) {
            g.at<double>(col[a]) += w * jrow[a] * res;
            for (int b = 0; b < 3; ++b) h.at<double>(col[a], col[b]) += w * jrow[a] * jrow[b];
          }
        }
      }
    if (cv::invert(h, hinv, cv::DECOMP_SVD) <= 0) return out;
    cv::SVD svd(h, cv::SVD::NO_UV);
    if (svd.w.at<double>(p - 1) < 1e-9 * svd.w.at<double>(0)) return out;  // not determined (one source's line)
    const cv::Mat step = hinv * g;
    out.c += cv::Point2d(step.at<double>(0), step.at<double>(1));
    for (int i = 0; i < nf; ++i) out.k[static_cast<size_t>(i)] += step.at<double>(2 + i);
    if (cv::norm(step) < 1e-7) break;
  }
  // Recompute chi2 at the solution; the covariance is the residual-scaled inverse normal matrix.
  double wsum = 0;
  chi2 = 0;
  for (int i = 0; i < nf; ++i)
    for (const auto& m : fs[static_cast<size_t>(i)].members) {
      const cv::Point2d s = sources[static_cast<size_t>(m.source)];
      const cv::Point2d r = idx.at(m.candidate) - out.c - out.k[static_cast<size_t>(i)] * (out.c - s);
      chi2 += idx.weight(m.candidate) * r.dot(r);
      wsum += idx.weight(m.candidate);
    }
  const int dof = rows - p;
  // Too few members to measure the scatter: assume the centroid scatter of a faint ghost, 1 px rms.
  const double scale = dof >= 2 ? chi2 / dof : wsum / std::max(1, rows / 2);
  out.covariance =
      cv::Matx22d(hinv.at<double>(0, 0), hinv.at<double>(0, 1), hinv.at<double>(1, 0), hinv.at<double>(1, 1)) * scale;
  for (int i = 0; i < nf; ++i) out.sigma_k.push_back(std::sqrt(std::max(0.0, hinv.at<double>(2 + i, 2 + i) * scale)));
  out.determined = true;
  return out;
}

std::vector<GhostAssignment> assign_line(const std::vector<cv::Point2d>& sources,
                                         const std::vector<GhostCandidate>& cands, cv::Point2d c, double tolerance,
                                         const GhostModelOptions& o) {
  std::vector<GhostAssignment> out;
  for (size_t j = 0; j < cands.size(); ++j) {
    const cv::Point2d g(cands[j].x_px, cands[j].y_px);
    int best = -1;
    double best_d = 0, best_k = 0;
    for (size_t i = 0; i < sources.size(); ++i) {
      if (cv::norm(sources[i] - c) < 1.0) continue;
      const double k = ghost_ratio(g, sources[i], c), d = ghost_line_distance(g, sources[i], c);
      if (!k_allowed(k, o)) continue;
      if (best < 0 || d < best_d) best = static_cast<int>(i), best_d = d, best_k = k;
    }
    if (best >= 0 && best_d <= tolerance) out.push_back({static_cast<int>(j), best, best_k, best_d, -1, best_d});
  }
  return out;
}

GhostModelFit fit_single_source(cv::Point2d s, const std::vector<GhostCandidate>& cands, cv::Size image,
                                const GhostModelOptions& o) {
  GhostModelFit fit;
  fit.note =
      "one light source: the optical centre is only known to lie on its ghost line, and the ratios k only up to where "
      "on it";
  double best_count = 0;
  cv::Point2d best_dir;
  for (const auto& a : cands) {
    cv::Point2d d = cv::Point2d(a.x_px, a.y_px) - s;
    if (cv::norm(d) < 1) continue;
    d *= 1.0 / cv::norm(d);
    double count = 0;
    for (const auto& b : cands)
      count +=
          std::abs(cross(d, cv::Point2d(b.x_px, b.y_px) - s)) <= o.line_tolerance_px ? std::clamp(b.snr, 1.0, 50.0) : 0;
    if (count > best_count) best_count = count, best_dir = d;
  }
  int on_line = 0;
  for (const auto& b : cands)
    on_line += std::abs(cross(best_dir, cv::Point2d(b.x_px, b.y_px) - s)) <= o.line_tolerance_px ? 1 : 0;
  if (on_line < 2) {
    fit.note = "one light source and no two ghosts on a common line through it: no centre";
    return fit;
  }
  // Least-squares direction through s of the inliers (largest eigenvector of their scatter).
  cv::Matx22d scatter = cv::Matx22d::zeros();
  for (const auto& b : cands) {
    const cv::Point2d u = cv::Point2d(b.x_px, b.y_px) - s;
    if (std::abs(cross(best_dir, u)) <= o.line_tolerance_px)
      scatter += cv::Matx22d(u.x * u.x, u.x * u.y, u.x * u.y, u.y * u.y);
  }
  cv::Mat values, vectors;
  cv::eigen(cv::Mat(scatter), values, vectors);
  const cv::Point2d dir(vectors.at<double>(0, 0), vectors.at<double>(0, 1));  // largest eigenvalue: along the line
  const cv::Point2d mid((image.width - 1) / 2.0, (image.height - 1) / 2.0);
  fit.constraint = CentreConstraint::Line;
  fit.line_direction = dir;
  fit.centre = s + dir * dir.dot(mid - s);
  const std::vector<cv::Point2d> one{s};
  fit.ghosts = assign_line(one, cands, fit.centre, o.line_tolerance_px, o);
  return fit;
}

// Every centre hypothesis: pairs of (source, candidate) pairs of two sources among the strongest
// candidates, taken as one family (same k: g_p - g_q = -k (s_a - s_b), which needs no line
// intersection) and, at random among all candidates, as two lines crossing at c.
std::vector<cv::Point2d> hypotheses(const std::vector<cv::Point2d>& sources, const CandidateIndex& idx, cv::Size image,
                                    const GhostModelOptions& o) {
  const cv::Point2d mid((image.width - 1) / 2.0, (image.height - 1) / 2.0);
  const double reach = o.max_decentre_fraction * std::hypot(image.width, image.height);
  std::vector<cv::Point2d> out{mid};
  std::unordered_set<long> seen;
  auto add = [&](cv::Point2d c) {
    if (!(cv::norm(c - mid) <= reach)) return;
    const long key = std::lround(c.x * 2) * 1000003L + std::lround(c.y * 2);  // half a pixel apart: the same hypothesis
    if (seen.insert(key).second) out.push_back(c);
  };
  const int n = static_cast<int>(sources.size()), m = static_cast<int>(idx.size());
  const int strong = std::min(m, o.hypothesis_candidates);  // candidates come strongest first
  for (int a = 0; a < n; ++a)
    for (int b = 0; b < n; ++b) {
      if (a == b) continue;
      const cv::Point2d ds = sources[static_cast<size_t>(a)] - sources[static_cast<size_t>(b)];
      const double ds2 = ds.dot(ds);
      if (ds2 < 1) continue;
      for (int p = 0; p < strong; ++p)
        for (int q = 0; q < strong; ++q) {
          if (p == q) continue;
          const cv::Point2d dg = idx.at(p) - idx.at(q);
          const double k = -dg.dot(ds) / ds2;
          if (!k_allowed(k, o)) continue;
          if (std::abs(cross(dg, ds)) / std::sqrt(ds2) > idx.tolerance(p) + idx.tolerance(q)) continue;
          add((idx.at(p) + idx.at(q) + k * (sources[static_cast<size_t>(a)] + sources[static_cast<size_t>(b)])) *
              (0.5 / (1 + k)));
        }
    }
  std::mt19937_64 rng(o.seed);
  std::uniform_int_distribution<int> pick_source(0, n - 1), pick_any(0, m - 1), pick_strong(0, strong - 1);
  std::bernoulli_distribution prefer_strong(0.7);
  for (int it = 0; it < o.iterations; ++it) {
    const int i = pick_source(rng), j = pick_source(rng);
    const int a = prefer_strong(rng) ? pick_strong(rng) : pick_any(rng),
              b = prefer_strong(rng) ? pick_strong(rng) : pick_any(rng);
    if (i == j || a == b) continue;
    cv::Point2d c;
    if (!intersect(sources[static_cast<size_t>(i)], idx.at(a), sources[static_cast<size_t>(j)], idx.at(b), c)) continue;
    if (!k_allowed(ghost_ratio(idx.at(a), sources[static_cast<size_t>(i)], c), o) ||
        !k_allowed(ghost_ratio(idx.at(b), sources[static_cast<size_t>(j)], c), o))
      continue;
    add(c);
  }
  return out;
}

void finish_scores(GhostModelFit& fit, const std::vector<GhostCandidate>& cands, const GhostModelOptions& o) {
  double assigned = 0, total = 0, sq = 0, rs = 0;
  for (const auto& c : cands) total += c.energy;
  for (const auto& g : fit.ghosts) {
    assigned += cands[static_cast<size_t>(g.candidate)].energy;
    sq += g.line_distance_px * g.line_distance_px;
    rs += g.residual_px * g.residual_px;
  }
  fit.centrosymmetry = total > 0 ? assigned / total : 0;
  fit.rms_line_distance_px = fit.ghosts.empty() ? 0 : std::sqrt(sq / static_cast<double>(fit.ghosts.size()));
  fit.rms_residual_px = fit.ghosts.empty() ? 0 : std::sqrt(rs / static_cast<double>(fit.ghosts.size()));
  fit.candidates_considered = static_cast<int>(cands.size());
  fit.explained = static_cast<int>(fit.ghosts.size());
  fit.unexplained = fit.candidates_considered - fit.explained;
  fit.explained_fraction = cands.empty() ? 0 : static_cast<double>(fit.explained) / static_cast<double>(cands.size());
  std::vector<std::string> why;
  if (fit.constraint == CentreConstraint::Point) {
    char buf[160];
    if (fit.centre_sigma_px > o.max_centre_sigma_px) {
      std::snprintf(buf, sizeof buf, "the centre is weakly constrained (1-sigma %.1f px)", fit.centre_sigma_px);
      why.push_back(buf);
    }
    if (fit.explained < o.min_ghosts) {
      std::snprintf(buf, sizeof buf, "only %d ghost(s) explained", fit.explained);
      why.push_back(buf);
    }
    if (fit.centrosymmetry < o.min_explained_fraction) {
      std::snprintf(buf, sizeof buf, "the model explains only %d of %d candidates (%.0f %% of their energy)",
                    fit.explained, fit.candidates_considered, 100 * fit.centrosymmetry);
      why.push_back(buf);
    }
  }
  fit.weak = fit.constraint != CentreConstraint::Point || !why.empty();
  for (const auto& w : why) fit.note += (fit.note.empty() ? "" : "; ") + w;
}

}  // namespace

const char* to_string(CentreConstraint c) {
  switch (c) {
    case CentreConstraint::Point:
      return "point";
    case CentreConstraint::Line:
      return "line";
    default:
      return "none";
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

GhostModelFit fit_ghost_model(const std::vector<cv::Point2d>& sources, const std::vector<GhostCandidate>& cands,
                              cv::Size image, const GhostModelOptions& o) {
  GhostModelFit fit;
  fit.centre_sigma_px = std::numeric_limits<double>::infinity();
  if (sources.empty()) {
    fit.note = "no light source in the frame: nothing to assign ghosts to";
    finish_scores(fit, cands, o);
    return fit;
  }
  if (cands.empty()) {
    fit.note = "no ghost candidates";
    finish_scores(fit, cands, o);
    return fit;
  }
  if (sources.size() == 1) {
    fit = fit_single_source(sources[0], cands, image, o);
    fit.centre_sigma_px = std::numeric_limits<double>::infinity();
    finish_scores(fit, cands, o);
    return fit;
  }
  const CandidateIndex idx(cands, o);
  cv::Point2d c;
  std::vector<Family> families;
  double best = -1;
  for (const cv::Point2d& h : hypotheses(sources, idx, image, o)) {
    auto fs = families_about(h, sources, idx, o);
    const double s = support_of(fs);
    if (s > best) best = s, c = h, families = std::move(fs);
  }
  // Least squares on c and every k with the assignments, then assign again about the new c.
  JointSolution sol;
  for (int round = 0; round < 6 && !families.empty(); ++round) {
    sol = solve_joint(c, families, sources, idx);
    if (!sol.determined) break;
    const double moved = cv::norm(sol.c - c);
    c = sol.c;
    auto again = families_about(c, sources, idx, o);
    if (support_of(again) + 1e-9 < support_of(families) && round > 0) break;
    families = std::move(again);
    if (moved < 1e-3) break;
  }
  if (!families.empty()) sol = solve_joint(c, families, sources, idx);
  if (families.empty() || !sol.determined) {
    fit.note = families.empty() ? "no ghost family shared by two or more sources: no centre"
                                : "the ghost families do not determine the centre";
    finish_scores(fit, cands, o);
    return fit;
  }
  fit.constraint = CentreConstraint::Point;
  fit.centre = sol.c;
  fit.centre_covariance = sol.covariance;
  cv::Mat ev;
  cv::eigen(cv::Mat(sol.covariance), ev);
  fit.centre_sigma_px = std::sqrt(std::max(0.0, ev.at<double>(0)));
  for (size_t i = 0; i < families.size(); ++i) {
    GhostFamily f;
    f.k = sol.k[i];
    f.sigma_k = sol.sigma_k[i];
    f.sources = distinct_sources(families[i].members);
    f.ghosts = static_cast<int>(families[i].members.size());
    fit.families.push_back(f);
    for (const auto& m : families[i].members) {
      const cv::Point2d s = sources[static_cast<size_t>(m.source)], g = idx.at(m.candidate);
      fit.ghosts.push_back({m.candidate, m.source, ghost_ratio(g, s, fit.centre), ghost_line_distance(g, s, fit.centre),
                            static_cast<int>(i), cv::norm(g - (fit.centre + f.k * (fit.centre - s)))});
    }
  }
  // Families in order of k, their ghosts in candidate order (strongest first).
  std::vector<int> order(fit.families.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = static_cast<int>(i);
  std::sort(order.begin(), order.end(), [&](int a, int b) {
    return fit.families[static_cast<size_t>(a)].k < fit.families[static_cast<size_t>(b)].k;
  });
  std::vector<int> rank(order.size());
  std::vector<GhostFamily> sorted;
  for (size_t r = 0; r < order.size(); ++r)
    rank[static_cast<size_t>(order[r])] = static_cast<int>(r),
    sorted.push_back(fit.families[static_cast<size_t>(order[r])]);
  fit.families = sorted;
  for (auto& g : fit.ghosts) g.family = rank[static_cast<size_t>(g.family)];
  std::sort(fit.ghosts.begin(), fit.ghosts.end(),
            [](const GhostAssignment& a, const GhostAssignment& b) { return a.candidate < b.candidate; });
  finish_scores(fit, cands, o);
  return fit;
}

}  // namespace flarerig
