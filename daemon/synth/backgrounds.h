// Where a synth run's backgrounds come from: a folder of display-encoded images (Flare7K's way: decoded
// to linear with the item's transfer curve in compose) or the ground-truth captures of a dataset root's
// accepted pairs (catalog:ROOT: linear light already, exposure-normalised here, composed as they are).
// The source says which in each Background, so compose has one place that decodes or does not.
#pragma once
#include <cstddef>
#include <memory>
#include <string>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "drivers/core/error.h"

namespace flarerig::synth {

// How a background's pixels relate to light.
enum class PixelEncoding {
  Display,  // 8U/16U encoded as read: compose decodes with the item's transfer curve (and unprocesses under --isp)
  Linear,   // CV_32FC3 linear light (scene-referred): compose takes the pixels as they are
};

struct Background {
  cv::Mat pixels;
  PixelEncoding encoding = PixelEncoding::Display;
  nlohmann::json record;  // the pair meta's "background": what it was and how to get its pixels again
};

class BackgroundSource {
 public:
  virtual ~BackgroundSource() = default;
  virtual std::string describe() const = 0;  // the folder, or catalog:ROOT
  virtual size_t count() const = 0;
  virtual std::string file(size_t index) const = 0;   // the name a skipped background is listed by
  virtual std::string label(size_t index) const = 0;  // short, for messages
  // Errors: BadInput with the reason as message (unreadable, missing, changed): the caller skips it.
  virtual Result<Background> load(size_t index) const = 0;
};

// Exposure normalisation of a catalogue GT (a night capture is mostly dark; composed as shot it would be
// a faint backdrop under flares drawn for display-referred backgrounds): scale s = kTarget / P_q(Y) on the
// whole frame, q = kPercentile, clamped to [kMinScale, kMaxScale]; Y is Rec. 709 luminance, linear.
// One s per capture (not per crop), so every crop of one scene has one exposure, as the camera shot it.
// The scaled capture is clipped at 1 (white stays white, as in a folder's image).
struct ExposureLaw {
  static constexpr double kPercentile =
      0.90;  // the lit tenth of the frame: facades and windows, not the sky or only lamp cores
  static constexpr double kTarget = 0.18;  // linear; middle grey, where a metered exposure puts a scene's lit part
  static constexpr double kMinScale = 0.25, kMaxScale = 64;  // at most two stops down, six up (no pure-noise blow-up)
  static constexpr double kFloor = 1e-6;                     // P_q of a black frame: the clamp decides
};

// The scale the law gives for a linear frame, and the percentile it saw.
struct Exposure {
  double percentile_luminance = 0, scale = 1;
};
Exposure normalising_exposure(const cv::Mat& linear);

// A folder (png, jpg, jpeg, tif, tiff; name order) or "catalog:ROOT". Errors: NotFound (no folder, no
// catalogue), BadInput (no image in the folder, no accepted pair in the catalogue).
Result<std::unique_ptr<BackgroundSource>> open_background_source(const std::string& spec);

Result<std::unique_ptr<BackgroundSource>> open_folder_background_source(const std::string& dir);
Result<std::unique_ptr<BackgroundSource>> open_catalog_background_source(const std::string& root);

}  // namespace flarerig::synth
