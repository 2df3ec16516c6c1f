// The centrosymmetric ghost model: a ghost of a source at s lies at g = c + k (c - s) for an optical
// centre c (fitted: real lenses are decentred by tens of px) and a lens's own ratio k. The fit picks c
// by RANSAC over pairs of (source, candidate) lines, refines it by iteratively reweighted least squares
// on every ghost's distance from its source-centre line, and assigns each candidate to at most one source.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "daemon/analysis/ghost_candidates.h"

namespace flarerig {

struct GhostModelOptions {
  double line_tolerance_px = 3;        // a ghost is on its source-centre line within this distance
  double min_k = -0.9, max_k = 4.0;    // ratios a ghost may have (|k| below min_abs_k is the source itself)
  double min_abs_k = 0.08;
  double max_decentre_fraction = 0.15; // the centre is looked for within this fraction of the diagonal of the frame centre
  int iterations = 6000;               // RANSAC hypotheses
  std::uint64_t seed = 1;
  bool require_shared_k = false;       // keep only ghosts whose k another source's ghost shares (for whole frames)
  double k_tolerance = 0.05;           // relative, for require_shared_k
};

struct GhostAssignment {
  int candidate = 0;           // index into the candidates
  int source = 0;              // index into the sources
  double k = 0;                // g = c + k (c - s)
  double line_distance_px = 0; // distance of the ghost from the line through its source and the centre
};

enum class CentreConstraint { None, Line, Point };
const char* to_string(CentreConstraint c);

struct GhostModelFit {
  CentreConstraint constraint = CentreConstraint::None;
  cv::Point2d centre{0, 0};               // Point: fitted; Line: the point of the line nearest the frame centre
  cv::Point2d line_direction{0, 0};       // Line: the single source's ghost line
  std::vector<GhostAssignment> ghosts;
  double rms_line_distance_px = 0;
  double centrosymmetry = 0;  // energy of the assigned ghosts / energy of every candidate, 0..1
  std::string note;           // why the fit is weak or absent, for people
};

// Line distance and k of a point g for a source s and centre c (k = -(g - c).(s - c) / |s - c|^2).
double ghost_line_distance(cv::Point2d g, cv::Point2d s, cv::Point2d c);
double ghost_ratio(cv::Point2d g, cv::Point2d s, cv::Point2d c);

GhostModelFit fit_ghost_model(const std::vector<cv::Point2d>& sources, const std::vector<GhostCandidate>& candidates, cv::Size image,
                              const GhostModelOptions& options = {});

}  // namespace flarerig
