// The reflective pair in the catalogue (schema/0009_reflective_pair.sql): a multi-view sequence's reference
// view (the flare image, a capture) with its ghost-free ground truth fused from the sequence's accepted
// views — files written under fused/<sequence>/, hashed, and catalogued in one transaction.
#pragma once
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "daemon/analysis/multiview_fusion.h"
#include "daemon/catalog/catalog.h"

namespace flarerig {

struct ReflectivePairRow {
  RowId id = 0, sequence_id = 0, reference_capture_id = 0;
  int view_idx = 0;
  std::string reference_path;  // the reference view's capture path (joined from capture; not a column)
  std::string fused_path, fused_sha256, support_path, support_sha256, report_path, report_sha256;
  int views_fused = 0;
  std::string estimator;
  double mean_support = 0;
  std::int64_t unsupported_pixels = 0;
  std::optional<cv::Point2d> centre;  // the lens model's optical centre; none without a lens model
  std::string created_at;
};

struct CataloguedReflectivePair {
  ReflectivePairRow row;
  MultiviewFusion fusion;
};

// The directory under fused/ a sequence's ground truths are written to: "sequence-0001".
std::string fused_directory_name(RowId sequence_id);

// Fuses the accepted views of a finished sequence into the ghost-free ground truth of the view
// `reference_view_idx` (default: the middle view), writes its files under catalog.root() and inserts the
// row. Refused (BadInput / NotFound, nothing written): an unknown sequence, one not done, fewer than 3
// accepted views, a view index out of range, a reference already fused (never replaced). If the row
// cannot be inserted the files just written are removed (or the error names them when they cannot be).
Result<CataloguedReflectivePair> catalog_reflective_pair(Catalog& catalog, RowId sequence_id,
                                                         std::optional<int> reference_view_idx,
                                                         const MultiviewFusionOptions& options = {});

// Every reflective pair, in id order (one sequence's only when given).
Result<std::vector<ReflectivePairRow>> list_reflective_pairs(Catalog& catalog,
                                                             std::optional<RowId> sequence_id = std::nullopt);

nlohmann::json to_json(const ReflectivePairRow& row);

}  // namespace flarerig
