// Scene change: local structure that differs between the aligned GT and flare frames outside the flare
// region (a car, a person). Compared on band-passed gradients so haze and halved contrast do not count.
// Flare only ever adds light: it lowers the contrast of the GT's structure but never removes it, and the
// structure it adds (streaks) is radial to a light source. A change is GT structure that is gone, or new
// structure that no light source explains.
#pragma once
#include <vector>

#include <opencv2/core.hpp>

namespace flarerig {

struct SceneChangeInput {
  cv::Mat gt, flare;                 // linear luminance, same size
  cv::Mat gt_ignore, flare_ignore;   // CV_8U, each in its own frame's coordinates
  double dx = 0, dy = 0, theta = 0;  // flare = GT moved by (dx, dy) and rotated by theta (rad) about the centre
  double smooth_sigma = 1.0;
  int cell = 16;
  // GT light sources, in the coordinates of `gt`: streaks radiate from them, halos surround them.
  std::vector<cv::Point2d> sources;
  std::vector<double> halo_radius;  // per source: how far its glare may add structure (same units)
};

struct SceneChange {
  bool changed = false;
  double changed_fraction = 0;  // changed cells / compared cells
  int cells_compared = 0, cells_changed = 0;
  std::vector<cv::Rect> regions;  // bounding boxes of connected changed cells, GT coordinates
};

SceneChange detect_scene_change(const SceneChangeInput& input);

}  // namespace flarerig
