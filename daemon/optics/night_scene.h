// The sim world: a night scene (procedural or from a user's background image), its light sources,
// the lens ghosts and the lens state on the protective glass.
#pragma once
#include <cstdint>
#include <filesystem>
#include <vector>

#include <opencv2/core.hpp>

#include "drivers/core/error.h"
#include "daemon/optics/lens_state.h"

namespace flarerig::optics {

// Radiance unit: fraction of sensor full well per second at ISO 100, f/8.
struct LightSource {
  double x = 0, y = 0;  // world (GT image) pixel coordinates
  double radius = 1.5;  // emitting disc radius, px
  cv::Vec3d flux;       // total per band (B, G, R), radiance units x px^2
  double depth_m = 0;   // distance from the camera; 0: infinitely far (no parallax on the slider)
};

// A scene layer at a depth (slider_scene.h): premultiplied radiance and coverage, `margin_px` wider than
// the frame on the left and right so that a camera translation brings hidden content into view.
struct DepthLayer {
  cv::Mat radiance;  // CV_32FC3, premultiplied by alpha, frame width + 2 margin_px
  cv::Mat alpha;     // CV_32FC1, same size
  double depth_m = 0;
  int margin_px = 0;
};

// A reflective ghost: ghost centre = c - k (s - c), a blurred, tinted disc.
struct GhostSpec {
  double k = 0.5;
  double radius_px = 20;
  double fraction = 2e-4;  // of the source flux
  cv::Vec3d tint{1, 1, 1};
  double blur_px = 2;
};

struct SimWorld {
  cv::Mat background;  // CV_32FC3 radiance in world coordinates (dim: everything but the light sources)
  std::vector<LightSource> sources;
  std::vector<GhostSpec> ghosts;
  LensState lens;
  std::uint64_t seed = 1;
  cv::Point2d ghost_centre_offset{0, 0};  // decentred lens: the ghosts' optical centre = centre() + this
  // Just enough 3D for a multi-view sequence (slider_scene.h): a pinhole camera of focal length
  // `focal_px` translated by `slider_mm` along the image x axis sees each layer and source at depth Z
  // shifted by -focal_px * slider / Z. No layers: `background` is the scene, at any slider position.
  std::vector<DepthLayer> layers;  // far to near; `background` holds their composite at slider 0
  double focal_px = 0;
  double slider_mm = 0;
  cv::Size size() const { return background.size(); }
  cv::Point2d centre() const { return {(background.cols - 1) / 2.0, (background.rows - 1) / 2.0}; }
  cv::Point2d ghost_centre() const { return centre() + ghost_centre_offset; }
};

struct SceneOptions {
  cv::Size size{1024, 683};
  std::uint64_t seed = 1;
  int light_sources = 6;
  double brightness = 1.0;        // scales the background radiance (lower for SNR < 5 frames)
  double source_flux = 2e4;       // typical total flux of a light source
  bool repetitive_facade = true;  // window grids: the aliasing hard case
  bool facade_texture = true;     // fine noise texture on facades and road (false: only the window grids repeat)
};

SimWorld make_night_scene(const SceneOptions& options);
// Uses a user-supplied image (linearised) as the background; light sources are its brightest blobs
// plus `extra_sources` synthetic lamps.
Result<SimWorld> world_from_background(const std::filesystem::path& image, const SceneOptions& options);

// A textured object (a car) covering `area_fraction` of the frame, drawn into `background` at (x, y).
void draw_moving_object(cv::Mat& background, double area_fraction, cv::Point2d top_left, std::uint64_t seed);

std::vector<GhostSpec> default_ghosts();

}  // namespace flarerig::optics
