// Whole night frames with known ghosts for the ghost analysis's tests and bench: the sim's city scene
// (lit windows at 25-90 % of white, facade texture) with 1-6 sources, optionally two nearly collinear
// with the decentred optical centre, ghosts of three lens ratios at a chosen level of white, with and
// without a ghost-free GT; and one scorer for any generator's truth (recall, precision, centre error).
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "daemon/analysis/ghost_analysis.h"
#include "tests/support/independent_frames.h"

namespace flarerig::testing {

// The truth a scorer needs, from whichever generator made the frame.
struct KnownGhost {
  cv::Point2d at;
  int source = 0;  // index into KnownFrame::sources
  double k = 0;
  double radius_px = 0;
  double level = 0;     // fraction of white (the sim: mean luminance over the disc; the independent generator: peak)
  bool visible = true;  // wholly inside, clear of the sources and of other ghosts: what recall counts
};

struct KnownFrame {
  cv::Mat image, ghost_free;  // linear BGR; ghost_free empty without a GT
  cv::Point2d centre;
  std::vector<cv::Point2d> sources;
  std::vector<KnownGhost> ghosts;
};

struct SimGhostSceneSpec {
  std::uint64_t seed = 1;
  int sources = 4;
  bool near_collinear = false;  // sources 0 and 1 within ~1 degree of one line through the centre
  double ghost_level = 0.02;    // each family's mean level of white (x 0.6-1.6 per family, x the source's flux spread)
  cv::Point2d decentre{28, -21};
  bool textured = true;  // the city scene with lit windows and facade texture (false: facades without windows)
};

KnownFrame make_sim_ghost_scene(const SimGhostSceneSpec& spec);

// The independent generator's ghost frame (tests/support/independent_frames.h, RGB) as BGR with its
// truth; a ghost is visible when wholly inside, clear of every source and of every other ghost.
KnownFrame known_frame_of(const independent::GhostFrame& frame);

// An independent ghost frame like the sim's above: `sources` random sources (with near_collinear, two
// within ~1 degree of one line through the centre), a centre decentred by `decentre`.
independent::GhostFrameSpec independent_spec(std::uint64_t seed, int sources, bool near_collinear, double ghost_level,
                                             cv::Point2d decentre, bool with_gt = true);

struct GhostScore {
  int known_bright = 0, found_bright = 0;  // visible ghosts >= 1 % of white
  int known_faint = 0, found_faint = 0;    // 0.3-1 %
  int reported = 0, correct = 0;           // assigned ghosts, and those on a true ghost of their source
  bool point = false;                      // the centre was fitted to a point
  double centre_error_px = 0, centre_sigma_px = 0;
  bool weak = false;
  double ms = 0;
};

// `scale`: analysis pixels per truth pixel (a resized frame).
GhostScore score_ghosts(const KnownFrame& truth, const GhostAnalysis& analysis, double scale = 1.0);

}  // namespace flarerig::testing
