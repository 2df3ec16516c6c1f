// Flare7K's metrics as ykdai/Flare7K's evaluate.py defines them (MIPI 2023 challenge): PSNR and SSIM of
// 8-bit sRGB RGB images (skimage 0.19's peak_signal_noise_ratio / structural_similarity, data range 255),
// and G-PSNR / S-PSNR / Global-PSNR over the glare, streak and outside-the-light-source regions of a
// colour-coded mask. Reimplemented from the definitions (docs/dataset.md gives each formula and its source).
#pragma once
#include <opencv2/core.hpp>

namespace flarerig::flare7k {

// Linear [0,1] light (any depth, 1 or 3 channels) sRGB-encoded the way `export --format png8` writes it:
// clipped, the IEC 61966-2-1 curve in float, then rounded to 8 bits (or to 16 bits for png16-srgb).
cv::Mat encode_srgb8(const cv::Mat& linear);
cv::Mat encode_srgb_float(const cv::Mat& linear);  // the encoded values in [0,1], CV_32F

// skimage.metrics.peak_signal_noise_ratio(gt, pred, data_range=255): 10 log10(255^2 / MSE), the MSE over
// every pixel and channel in float64. Identical images: +infinity (as skimage).
double psnr(const cv::Mat& gt8, const cv::Mat& pred8);

// skimage.metrics.structural_similarity(gt, pred, multichannel=True) with its defaults: per channel, a 7x7
// uniform window, data range 255 (the uint8 dtype range), K1 = 0.01, K2 = 0.03, sample covariances (the
// window's variances times 49/48), the SSIM map averaged without the 3 px border; then the mean over
// channels. Images smaller than 7x7: NaN.
double ssim(const cv::Mat& gt8, const cv::Mat& pred8);

// The three regions of a Flare7K mask (8-bit, BGR as OpenCV reads it; the file is RGB), as evaluate.py's
// extract_mask reads them, weights in [0,1] (CV_64F): glare = G/255, streak = (R - G)/255 (uint8 arithmetic:
// a pixel with G > R wraps, exactly as numpy does), global = (255 - B)/255 (everything but the light source).
struct Regions {
  cv::Mat glare, streak, global;
};
Regions regions_from_mask(const cv::Mat& mask_bgr8);

// PSNR over a weighted region, evaluate.py's compare_score: MSE of (gt*w, pred*w) over all H*W*3 values,
// divided by 255^2 and by the region's area. `db`: the area is sum(w)/(H*W), i.e. the mean squared error of
// the region's own pixels, 10 log10(255^2 * 3 sum(w) / sum(d^2 w^2)). `evaluate_py_db`: evaluate.py's area,
// sum(w)/(512*512), which reads 10 log10(H*W / 512^2) dB higher on frames that are not 512x512 (equal on
// 512x512). Both NaN when the region is empty (evaluate.py then leaves the image out of that mean).
struct MaskedPsnr {
  double db = 0, evaluate_py_db = 0, area_px = 0;
};
MaskedPsnr masked_psnr(const cv::Mat& gt8, const cv::Mat& pred8, const cv::Mat& weight);

}  // namespace flarerig::flare7k
