// The joint centrosymmetric ghost model: a lens has a few surface pairs, each making one ghost family
// with its own ratio k for *every* source, so the ghost of family i of a source at s_j lies at
// g_ij = c + k_i (c - s_j). The optical centre c (fitted: real lenses are decentred by tens of px) and the
// shared ratios {k_i} are fitted together over all sources: hypotheses from pairs of (source, candidate)
// pairs, families extracted about each hypothesis, then least squares on c and every k_i with the
// assignments, re-assigned and iterated. The shared k fixes c along a line through nearly collinear
// sources, which two nearly parallel lines cannot. One source alone fixes only its line.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "daemon/analysis/ghost_candidates.h"

namespace flarerig {

struct GhostModelOptions {
  double line_tolerance_px =
      3;  // a ghost is within this of its predicted position (plus position_tolerance_of_radius x its radius)
  double position_tolerance_of_radius = 0.12;
  double min_k = -0.9, max_k = 4.0;  // ratios a ghost may have (|k| below min_abs_k is the source itself)
  double min_abs_k = 0.08;
  double max_decentre_fraction =
      0.15;                        // the centre is looked for within this fraction of the diagonal of the frame centre
  int hypothesis_candidates = 40;  // the strongest candidates pair up into hypotheses (exhaustively over source pairs)
  int iterations = 3000;           // further random line-intersection hypotheses among all candidates
  int max_families = 6;            // a lens's ghost families looked for
  std::uint64_t seed = 1;
  bool require_shared_k = true;  // a family needs ghosts of two or more sources (when there are two or more)
  double k_tolerance = 0.05;     // relative, for grouping ratios
  // When the fit is weak (`GhostModelFit::weak`): the centre's 1-sigma (largest axis) above this, ...
  double max_centre_sigma_px = 2.0;
  // ... or fewer ghosts than this, or a smaller share of the candidates' energy explained.
  int min_ghosts = 4;
  double min_explained_fraction = 0.3;
};

struct GhostAssignment {
  int candidate = 0;            // index into the candidates
  int source = 0;               // index into the sources
  double k = 0;                 // g = c + k (c - s), measured for this ghost
  double line_distance_px = 0;  // distance of the ghost from the line through its source and the centre
  int family = -1;              // index into GhostModelFit::families (-1: one-source line fit)
  double residual_px = 0;       // distance from the family's predicted position
};

struct GhostFamily {
  double k = 0;        // the family's shared ratio
  double sigma_k = 0;  // its 1-sigma from the fit
  int sources = 0;     // distinct sources with a ghost of this family
  int ghosts = 0;
};

enum class CentreConstraint { None, Line, Point };
const char* to_string(CentreConstraint c);

struct GhostModelFit {
  CentreConstraint constraint = CentreConstraint::None;
  cv::Point2d centre{0, 0};          // Point: fitted; Line: the point of the line nearest the frame centre
  cv::Point2d line_direction{0, 0};  // Line: the single source's ghost line
  cv::Matx22d centre_covariance = cv::Matx22d::zeros();  // Point: px^2, from the least squares (residual-scaled)
  double centre_sigma_px = 0;  // Point: sqrt of the covariance's largest eigenvalue; infinity otherwise
  std::vector<GhostFamily> families;
  std::vector<GhostAssignment> ghosts;
  int candidates_considered = 0;       // candidates the model was given (after the scene-blob filter)
  int explained = 0, unexplained = 0;  // of those
  double explained_fraction = 0;       // explained / considered
  double rms_line_distance_px = 0;
  double rms_residual_px = 0;  // from the families' predicted positions
  double centrosymmetry = 0;   // energy of the assigned ghosts / energy of every candidate, 0..1
  bool weak = true;            // distrust it: see `note`
  std::string note;            // why the fit is weak or absent, for people
};

// Line distance and k of a point g for a source s and centre c (k = -(g - c).(s - c) / |s - c|^2).
double ghost_line_distance(cv::Point2d g, cv::Point2d s, cv::Point2d c);
double ghost_ratio(cv::Point2d g, cv::Point2d s, cv::Point2d c);

GhostModelFit fit_ghost_model(const std::vector<cv::Point2d>& sources, const std::vector<GhostCandidate>& candidates,
                              cv::Size image, const GhostModelOptions& options = {});

}  // namespace flarerig
