// Where a model's outputs for a pair are, named like the export: <name>.<ext> for a whole frame, or the
// tiles `export --crop` wrote, <name>_y<Y>_x<X>.<ext> (5 digits each, the tile's top-left corner in the
// frame), so predictions made on a tiled export are scored without renaming anything.
#pragma once
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace flarerig {

struct PredictionFile {
  std::filesystem::path path;
  std::string label;  // the file's stem: <name> or <name>_y00000_x00512
  bool tile = false;
  cv::Point at{0, 0};  // the tile's top-left corner in the frame (0,0 for a whole frame)
};

// Extensions read (lower or upper case): png, tif, tiff, jpg, jpeg, bmp.
class PredictionIndex {
 public:
  explicit PredictionIndex(const std::filesystem::path& dir);  // lists `dir` once (missing dir: nothing found)
  // The whole frame if there is one (png first, then tif, tiff, jpg, jpeg, bmp), else every tile in (y, x)
  // order; empty when there is neither.
  std::vector<PredictionFile> find(const std::string& name) const;

 private:
  std::map<std::string, std::vector<std::pair<int, std::filesystem::path>>> whole_;  // by stem: (extension rank, path)
  std::map<std::string, std::vector<PredictionFile>> tiles_;                         // by pair name
};

}  // namespace flarerig
