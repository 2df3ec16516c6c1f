// The global shift search: masked normalised cross-correlation in the Fourier domain (Padfield, "Masked
// object registration in the Fourier domain", IEEE TIP 2012) on band-passed pyramid levels, with a
// significance test, so that a frame holding too little structure gives "not found" instead of a peak of noise.
#pragma once
#include <opencv2/core.hpp>

namespace flarerig {

struct MaskedSearchResult {
  bool found = false;       // the peak stands out of the correlation surface (significance >= min_significance)
  cv::Point2d shift{0, 0};  // flare relative to GT, in the pixels of the level given (sub-pixel by parabola)
  double peak = 0;          // NCC at the peak (-1..1)
  double significance = 0;  // (peak - median) / robust spread of the surface away from the peak
  double peak_ratio = 0;    // peak over the best other local maximum (near 1: ambiguous, repetitive texture)
  int level = 0;            // pyramid level of the answer (0: the level given)
};

// `gt`, `flare`: linear luminance of one reduced level (CV_32FC1, same size); `gt_valid`, `flare_valid`:
// CV_8U, non-zero where each frame's pixels may be used (each in its own coordinates). Searches shifts
// up to max_search px (of the level given) on this level and its 2x, 4x reductions (the coarsest first
// that still has >= 48 px on its shorter side), and answers from the finest level whose peak is significant.
MaskedSearchResult masked_global_search(const cv::Mat& gt, const cv::Mat& flare, const cv::Mat& gt_valid,
                                        const cv::Mat& flare_valid, int max_search, double min_significance = 7.0);

// The masked NCC surface itself, for shifts within +-max_search (rows: dy, cols: dx; centre = zero shift);
// positions whose overlap is below min_overlap of the largest overlap are NaN.
cv::Mat masked_ncc_surface(const cv::Mat& gt, const cv::Mat& flare, const cv::Mat& gt_valid, const cv::Mat& flare_valid,
                           int max_search, double min_overlap = 0.3);

}  // namespace flarerig
