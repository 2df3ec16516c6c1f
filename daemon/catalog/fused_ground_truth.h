// The files of a fused ghost-free ground truth: views loaded from disk and fused, the fused view and its
// support written (the CLI's --out / --support, or durably under a dataset root with a fusion.json that
// names the views' captures). The catalogue row — a reflective pair, not a row of `pair`, whose trigger
// insists on a 'gt' and a 'flare' capture — is written by reflective_pair_store.h.
#pragma once
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "daemon/analysis/multiview_fusion.h"
#include "daemon/catalog/catalog.h"
#include "drivers/core/error.h"

namespace flarerig {

// Loads every view (load_linear_image; a view that does not load is named in the error) and fuses them.
Result<MultiviewFusion> fuse_view_files(const std::vector<std::filesystem::path>& views, int reference,
                                        const MultiviewFusionOptions& options = {},
                                        const std::vector<std::optional<ExposureSettings>>& settings = {});

// BadInput unless `path` ends in .tif / .tiff / .png (checked before any work).
Status check_fused_image_path(const std::filesystem::path& path);
// .tif / .tiff: 32-bit float linear; .png: 16-bit linear. Overwrites.
Status write_fused_image(const std::filesystem::path& path, const cv::Mat& linear);
// 8-bit PNG whose values are the support counts. Overwrites.
Status write_support_image(const std::filesystem::path& path, const cv::Mat& support);

struct FusedGroundTruthRequest {
  std::string sequence;                           // names the output directory: fused/<sequence>/
  std::vector<std::filesystem::path> view_paths;  // relative to the dataset root (as capture.path stores them)
  std::vector<std::optional<RowId>> capture_ids;  // the views' captures when catalogued (same order), else empty
  std::vector<std::optional<ExposureSettings>> settings;  // the views' exposure settings when known
  int reference = 0;
};

struct FusedGroundTruth {
  MultiviewFusion fusion;
  std::filesystem::path fused_path, support_path, report_path;  // relative to the root
};

// Writes fused/<sequence>/fused-<ref>.tiff, support-<ref>.png and fusion-<ref>.json under `root`, each
// to a temporary name, fsynced and renamed (never over an existing file: a second fusion of the same
// reference is refused, nothing is replaced silently).
Result<FusedGroundTruth> write_fused_ground_truth(const std::filesystem::path& root,
                                                  const FusedGroundTruthRequest& request,
                                                  const MultiviewFusionOptions& options = {});

}  // namespace flarerig
