// Tile placement for `export --crop`: cover (overlapping last tile) or an explicit, counted drop.
#include "daemon/dataset/export_tiles.h"

#include <fmt/format.h>

namespace flarerig {
namespace {

// Tile starts along one axis; `remainder` gets the px after the last tile (drop) or 0 (cover).
std::vector<int> starts(int size, int crop, int step, bool cover, int& remainder, int& overlap) {
  std::vector<int> s;
  for (int p = 0; p + crop <= size; p += step) s.push_back(p);
  const int end = s.back() + crop;
  remainder = size - end;
  overlap = 0;
  if (cover && remainder > 0) {
    overlap = end - (size - crop);
    s.push_back(size - crop);
    remainder = 0;
  }
  return s;
}

}  // namespace

Result<TilePlan> plan_tiles(cv::Size frame, int crop, int stride, const std::string& policy) {
  if (policy != "cover" && policy != "drop")
    return fail(ErrorCode::BadInput, "--crop-policy is " + std::string(kCropPolicies) + ", not '" + policy + "'");
  if (crop > frame.width || crop > frame.height)
    return fail(ErrorCode::BadInput, fmt::format("--crop {} is larger than the {}x{} frames: give at most {}", crop,
                                                 frame.width, frame.height, std::min(frame.width, frame.height)));
  const int step = stride > 0 ? stride : crop;
  const bool cover = policy == "cover";
  TilePlan p;
  const auto xs = starts(frame.width, crop, step, cover, p.dropped_right_px, p.overlap_x_px);
  const auto ys = starts(frame.height, crop, step, cover, p.dropped_bottom_px, p.overlap_y_px);
  p.columns = static_cast<int>(xs.size());
  p.rows = static_cast<int>(ys.size());
  for (int y : ys)
    for (int x : xs) p.tiles.emplace_back(x, y, crop, crop);
  return p;
}

std::string describe_tile_plan(cv::Size frame, int crop, const TilePlan& p) {
  std::string d = fmt::format("{}x{} -> {}x{} tiles of {} px", frame.width, frame.height, p.columns, p.rows, crop);
  if (p.overlap_x_px > 0) d += fmt::format(", last column overlaps by {} px", p.overlap_x_px);
  if (p.overlap_y_px > 0) d += fmt::format(", last row overlaps by {} px", p.overlap_y_px);
  if (p.dropped_right_px > 0) d += fmt::format(", {} px at the right dropped", p.dropped_right_px);
  if (p.dropped_bottom_px > 0) d += fmt::format(", {} px at the bottom dropped", p.dropped_bottom_px);
  if (p.overlap_x_px + p.overlap_y_px + p.dropped_right_px + p.dropped_bottom_px == 0) d += ", exact fit";
  return d;
}

}  // namespace flarerig
