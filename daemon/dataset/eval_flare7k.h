// `flarerig eval --metrics flare7k`: a model's outputs scored the way Flare7K's evaluate.py scores them —
// PSNR, SSIM, G-PSNR, S-PSNR, Global-PSNR and their mean "score" on 8-bit sRGB RGB images (the files
// `export --layout flare7k` writes), the regions from the mask the export writes (flare7k_masks.h).
// Whole frames or the export's tiles (predictions.h), each file scored as evaluate.py scores one image.
#pragma once
#include "daemon/dataset/pair_metrics.h"

namespace flarerig {

// per_pair rows: name (the file's stem), pair_id, degradation, width, height, psnr, ssim, g_psnr, s_psnr,
// global_psnr (null when the image has no such region), glare_px, streak_px, global_px, and evaluate_py
// {g_psnr, s_psnr, global_psnr}: the same with evaluate.py's area (sum / 512^2).
// mean: psnr, ssim over every image; g_psnr, s_psnr, global_psnr over the images that have the region;
// score = (g_psnr + s_psnr + global_psnr) / 3 (null when a region is in no image: evaluate.py asserts);
// evaluate_py {g_psnr, s_psnr, global_psnr, score}; images. A PSNR of identical images is capped at 100 dB
// (evaluate.py: inf). Predictions must match the frame (or fit in it as a tile); 16-bit files are read as
// sRGB-encoded and rounded to 8 bits.
Result<EvalReport> evaluate_pairs_flare7k(Catalog& catalog, const EvalOptions& options);

}  // namespace flarerig
