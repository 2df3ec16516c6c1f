// Where the sim's ghosts land in a view: the truth the ghost analysis is measured against, for a single
// frame (a decentred lens) and for every view of a multi-view sequence.
#pragma once
#include <vector>

#include <opencv2/core.hpp>

#include "daemon/optics/night_scene.h"

namespace flarerig::sim {

struct GhostTruth {
  int source = 0;  // index into the sources it was computed from
  int spec = 0;    // index into the world's ghost specs
  double k = 0;
  cv::Point2d at;  // ghost centre in the image
  double radius_px = 0;
  bool visible = false;  // wholly inside the frame, clear of every source and of every other ghost
  double radiance = 0;   // mean luminance radiance over the disc (world units; 0 when no fluxes were given)
};

// Ghosts of sources at `sources` (image positions, with their fluxes if known) through the optical centre `centre`.
std::vector<GhostTruth> ghost_truth(const std::vector<cv::Point2d>& sources,
                                    const std::vector<optics::GhostSpec>& specs, cv::Point2d centre, cv::Size size,
                                    const std::vector<cv::Vec3d>& fluxes = {});

// The world's own sources (GT pose, at the world's slider position) and its decentred ghost centre.
std::vector<GhostTruth> ghost_truth(const optics::SimWorld& world);

}  // namespace flarerig::sim
