// Backgrounds from a folder of images (Flare7K's way): display-encoded 8/16-bit files in name order, read
// as they are; compose decodes them to linear with each item's transfer curve.
#include <algorithm>
#include <cctype>
#include <filesystem>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "daemon/synth/backgrounds.h"

namespace flarerig::synth {
namespace fs = std::filesystem;
namespace {

std::vector<fs::path> list_images(const fs::path& dir) {
  std::vector<fs::path> out;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    std::string ext = e.path().extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
    if (e.is_regular_file(ec) && (ext == ".png" || ext == ".jpg" || ext == ".jpeg" || ext == ".tif" || ext == ".tiff"))
      out.push_back(e.path());
  }
  std::sort(out.begin(), out.end());
  return out;
}

class FolderBackgrounds final : public BackgroundSource {
 public:
  FolderBackgrounds(fs::path dir, std::vector<fs::path> files) : dir_(std::move(dir)), files_(std::move(files)) {}
  std::string describe() const override { return dir_.string(); }
  size_t count() const override { return files_.size(); }
  std::string file(size_t i) const override { return files_.at(i).string(); }
  std::string label(size_t i) const override { return files_.at(i).filename().string(); }

  Result<Background> load(size_t i) const override {
    Background b;
    try {
      b.pixels = cv::imread(files_.at(i).string(), cv::IMREAD_UNCHANGED);
    } catch (const cv::Exception&) {
      b.pixels.release();
    }
    if (b.pixels.empty() || (b.pixels.depth() != CV_8U && b.pixels.depth() != CV_16U))
      return fail(ErrorCode::BadInput, "unreadable");
    if (b.pixels.channels() == 4) cv::cvtColor(b.pixels, b.pixels, cv::COLOR_BGRA2BGR);
    b.encoding = PixelEncoding::Display;
    b.record = {{"file", label(i)}};
    return b;
  }

 private:
  fs::path dir_;
  std::vector<fs::path> files_;
};

}  // namespace

Result<std::unique_ptr<BackgroundSource>> open_folder_background_source(const std::string& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return fail(ErrorCode::NotFound, "no backgrounds folder " + dir);
  auto files = list_images(dir);
  if (files.empty()) return fail(ErrorCode::BadInput, "no background images (png, jpg, tif) in " + dir);
  return std::unique_ptr<BackgroundSource>(std::make_unique<FolderBackgrounds>(dir, std::move(files)));
}

Result<std::unique_ptr<BackgroundSource>> open_background_source(const std::string& spec) {
  if (spec.starts_with("catalog:")) return open_catalog_background_source(spec.substr(8));
  return open_folder_background_source(spec);
}

}  // namespace flarerig::synth
