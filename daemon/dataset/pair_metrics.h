// Scores a flare-removal network on real pairs: PSNR and SSIM against the GT, over the whole frame and
// inside masks derived from the pair itself — the light sources (clipped cores and their surround) and
// the glare the degradation added (where flare exceeds GT) — plus the "no removal" baseline.
#pragma once
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "daemon/catalog/queries.h"

namespace flarerig {

// On luminance in [0, 1] (data range 1). SSIM: Wang et al. 2004, 11x11 Gaussian window, sigma 1.5,
// K1 = 0.01, K2 = 0.03. With a mask: PSNR of the masked pixels, mean SSIM map over the mask. PSNR of
// identical images is capped at 100 dB.
double psnr(const cv::Mat& a, const cv::Mat& b, const cv::Mat& mask = {});
double ssim(const cv::Mat& a, const cv::Mat& b, const cv::Mat& mask = {});

struct PairMasks {
  cv::Mat sources;  // CV_8U
  cv::Mat glare;    // CV_8U, excluding `sources`
};
PairMasks pair_masks(const cv::Mat& gt_luminance, const cv::Mat& flare_luminance);

struct EvalOptions {
  std::filesystem::path pred;  // predictions named like the export: <name>.png (.tif .tiff .jpg .jpeg .bmp), or its
      // tiles <name>_y<Y>_x<X>.png (predictions.h): each tile scored against its crop of the pair
  PairFilter filter;
  bool baseline = false;  // score the flare inputs themselves
};

struct EvalReport {
  nlohmann::json per_pair = nlohmann::json::array();
  nlohmann::json mean;               // psnr, ssim, psnr_sources, ssim_sources, psnr_glare, ssim_glare
  std::vector<std::string> missing;  // pairs without a prediction
};

Result<EvalReport> evaluate_pairs(Catalog& catalog, const EvalOptions& options);

}  // namespace flarerig
