// Finding a pair's predictions: whole frames or the export's tiles (predictions.h).
#include "daemon/dataset/predictions.h"

#include <algorithm>
#include <regex>

namespace flarerig {

namespace fs = std::filesystem;

namespace {

int extension_rank(std::string ext) {
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  static const std::vector<std::string> order = {".png", ".tif", ".tiff", ".jpg", ".jpeg", ".bmp"};
  const auto it = std::find(order.begin(), order.end(), ext);
  return it == order.end() ? -1 : static_cast<int>(it - order.begin());
}

}  // namespace

PredictionIndex::PredictionIndex(const fs::path& dir) {
  static const std::regex tile_name(R"((.+)_y(\d{5})_x(\d{5}))");
  std::error_code ec;
  if (dir.empty() || !fs::is_directory(dir, ec)) return;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    if (!e.is_regular_file(ec)) continue;
    const int rank = extension_rank(e.path().extension().string());
    if (rank < 0) continue;
    const std::string stem = e.path().stem().string();
    whole_[stem].emplace_back(rank, e.path());
    std::smatch m;
    if (std::regex_match(stem, m, tile_name))
      tiles_[m[1].str()].push_back({e.path(), stem, true, cv::Point(std::stoi(m[3].str()), std::stoi(m[2].str()))});
  }
  for (auto& [_, v] : whole_) std::sort(v.begin(), v.end());
  for (auto& [_, v] : tiles_) {
    std::sort(v.begin(), v.end(), [](const PredictionFile& a, const PredictionFile& b) {
      return std::tie(a.at.y, a.at.x, a.path) < std::tie(b.at.y, b.at.x, b.path);
    });
    // One file per tile: the best extension, as for whole frames.
    v.erase(
        std::unique(v.begin(), v.end(), [](const PredictionFile& a, const PredictionFile& b) { return a.at == b.at; }),
        v.end());
  }
}

std::vector<PredictionFile> PredictionIndex::find(const std::string& name) const {
  if (auto it = whole_.find(name); it != whole_.end()) return {{it->second.front().second, name, false, {0, 0}}};
  if (auto it = tiles_.find(name); it != tiles_.end()) return it->second;
  return {};
}

}  // namespace flarerig
