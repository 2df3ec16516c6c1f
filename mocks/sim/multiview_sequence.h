// Sim multi-view sequences of a distant night scene (or, with `slider_step_mm`, one with near facades)
// for the fusion tests and bench: V views from a camera translated along a slider (the scene and its sources move with the pose, the ghosts through the
// decentred optical centre move against them), the ghost-free truth of the reference view, and the
// scores a fusion is held to.
#pragma once
#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

#include "drivers/core/frame.h"
#include "mocks/sim/multiview_ghosts.h"
#include "daemon/optics/renderer.h"

namespace flarerig::sim {

struct SequenceSpec {
  cv::Size size{1024, 683};
  std::uint64_t seed = 5;
  int views = 5;
  int reference = -1;             // < 0: the middle view
  double step_px = 45;            // camera translation between views along the slider (x), px
  double slope = 0.2;             // the slider's y per x (not quite level)
  cv::Point2d decentre{26, -19};  // the ghosts' optical centre minus the frame centre
  int light_sources = 6;
  double source_flux = 6e4;
  double brightness = 1.0;  // background radiance factor (0.1: a night frame with SNR < 5)
  double noise_scale = 1.0;
  int noisy_view = -1;  // >= 0: this view's sensor noise is multiplied by noisy_view_scale
  double noisy_view_scale = 4;
  std::string lens = "clean";
  // > 0: the slider scene (slider_scene.h: a skyline at 300 m, facades at `near_depth_m` with their
  // lamps) and the camera also translated this far along the slider per view, so on top of the pose
  // (the whole frame's shift) each layer moves by a further -f t / Z px: the near one by several px per
  // view against the skyline (parallax that one homography cannot register).
  double slider_step_mm = 0;
  double near_depth_m = 6;
};

struct SimSequence {
  std::vector<cv::Mat> views;  // linear CV_32FC3, 1.0 = white
  std::vector<optics::Pose> poses;
  std::vector<double> slider_mm;  // per view (0 everywhere without the slider scene; 0 at the reference)
  int reference = 0;
  ExposureSettings settings;
  optics::SimWorld world;
  cv::Mat truth;          // the reference view without ghosts, noise-free
  cv::Mat ghost_region;   // CV_8U: the reference's true ghost discs (+2 px)
  cv::Mat scored_region;  // CV_8U: the frame minus an 8 px edge (the sim's DFT shift rings there)
  std::vector<GhostTruth> reference_ghosts;
};

SimSequence render_sequence(const SequenceSpec& spec);

struct FusionScore {
  double psnr_ghost_before = 0;      // reference vs truth inside the ghost region, dB (peak 1.0)
  double psnr_ghost_after = 0;       // fused vs truth inside the ghost region
  double residual_ghost_energy = 0;  // luminance excess left: sum(fused - truth) / sum(reference - truth) in the region
  double psnr_outside_before = 0;    // reference vs truth outside the (dilated) ghost region
  double psnr_outside_after = 0;     // fused vs truth there
  double psnr_outside_vs_reference = 0;  // fused vs reference there (what fusion changed)
  long ghost_pixels = 0;
};

FusionScore score_fusion(const SimSequence& sequence, const cv::Mat& fused);

}  // namespace flarerig::sim
