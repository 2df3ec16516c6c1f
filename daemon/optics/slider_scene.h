// The sim's just-enough 3D for multi-view sequences: a pinhole camera translating along a slider axis
// (image x), scene layers at depths (a distant skyline, near facades and their street lamps). A camera
// translation t shifts a layer at depth Z by -f t / Z px (parallax); the ghosts are placed from each
// source's image position in that view, so they move against the scene (Jin et al., Fig. 7b).
#pragma once
#include <opencv2/core.hpp>

#include "daemon/optics/night_scene.h"

namespace flarerig::optics {

struct SliderSceneOptions {
  double far_depth_m = 300;  // the skyline (the whole procedural night scene)
  double near_depth_m = 6;   // facades on both sides of the frame, with their own lamps
  int near_lamps = 2;
  double max_slider_mm = 600;  // the near layer is wide enough for a camera translation up to this
};

// The image shift of a point at `depth_m` for the world's slider position: (-f t / Z, 0); 0 at depth 0
// (infinitely far) or without a focal length.
cv::Point2d parallax_px(const SimWorld& world, double depth_m);

// The scene's radiance at the world's slider position: the layers composited far to near, each
// translated by its parallax (band-limited, so sub-pixel steps are exact). `background` without layers.
cv::Mat composite_layers(const SimWorld& world);

// The procedural night scene (night_scene.h) as the far layer plus a near facade layer; focal_px is the
// sim camera's 35 mm lens on a 36 mm wide sensor.
SimWorld make_slider_scene(const SceneOptions& scene, const SliderSceneOptions& slider = {});

}  // namespace flarerig::optics
