// Where `export --crop N` cuts a frame: the crop policy says what happens to the remainder when N (or the
// stride) does not divide the frame — never dropped without saying so.
#pragma once
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "drivers/core/error.h"

namespace flarerig {

// cover (default): tiles every `stride` px plus, where a remainder is left, one last column / row flush with
//   the right / bottom edge (it overlaps the one before): every pixel is in at least one tile.
// drop: tiles every `stride` px only; the remainder at the right and bottom is not exported (counted).
inline constexpr const char* kCropPolicies =
    "cover (default: the last row/column of tiles overlaps so the whole frame is covered) "
    "or drop (the right/bottom remainder is left out and counted in the manifest)";

struct TilePlan {
  std::vector<cv::Rect> tiles;
  int columns = 0, rows = 0;
  int dropped_right_px = 0, dropped_bottom_px = 0;  // drop: columns / rows in no tile
  int overlap_x_px = 0, overlap_y_px = 0;           // cover: how far the last column / row overlaps its neighbour
};

// BadInput for an unknown policy or a crop larger than the frame.
Result<TilePlan> plan_tiles(cv::Size frame, int crop, int stride, const std::string& policy);

// "1024x683 -> 2x2 tiles of 512 px, last row overlaps by 341 px" / "..., 171 px at the bottom dropped".
std::string describe_tile_plan(cv::Size frame, int crop, const TilePlan& plan);

}  // namespace flarerig
