// Backgrounds from a dataset root (catalog:ROOT): the ground-truth captures of its accepted pairs, the
// flare-free real scenes the rig shot. They are stored linear (16-bit PNG / TIFF or camera RAW), so they
// enter compose as linear light, never through a transfer curve, scaled once per capture by the exposure
// law (backgrounds.h). Only the catalogue rows are read up front; a GT is hashed (against its catalogued
// SHA-256) and decoded when an item draws it, like the folder's files.
#include <algorithm>
#include <filesystem>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "daemon/catalog/synth_queries.h"
#include "daemon/catalog/catalog_location.h"
#include "daemon/synth/backgrounds.h"
#include "drivers/core/image_io.h"
#include "drivers/core/sha256.h"

namespace flarerig::synth {
namespace fs = std::filesystem;
namespace {

nlohmann::json law_json() {
  return {{"law", "pixels x clamp(target / P_q(Y), min, max), Y over the whole capture; clipped at 1"},
          {"percentile", ExposureLaw::kPercentile},
          {"target", ExposureLaw::kTarget},
          {"clamp", {ExposureLaw::kMinScale, ExposureLaw::kMaxScale}}};
}

class CatalogBackgrounds final : public BackgroundSource {
 public:
  CatalogBackgrounds(fs::path root, std::vector<PairGroundTruth> rows)
      : root_(std::move(root)), rows_(std::move(rows)) {}
  std::string describe() const override { return "catalog:" + root_.string(); }
  size_t count() const override { return rows_.size(); }
  std::string file(size_t i) const override { return (root_ / rows_.at(i).path).string(); }
  std::string label(size_t i) const override {
    return "capture " + std::to_string(rows_.at(i).capture_id) + " (" + rows_.at(i).path + ")";
  }

  Result<Background> load(size_t i) const override {
    const PairGroundTruth& row = rows_.at(i);
    const fs::path path = root_ / row.path;
    std::error_code ec;
    if (!fs::is_regular_file(path, ec))
      return fail(ErrorCode::BadInput, "missing (the GT of capture " + std::to_string(row.capture_id) + ")");
    auto hash = sha256_file(path);
    if (!hash) return fail(ErrorCode::BadInput, "unreadable: " + hash.error().message);
    if (*hash != row.sha256) return fail(ErrorCode::BadInput, "differs from its catalogued SHA-256");
    auto img = load_linear_image(path);
    if (!img) return fail(ErrorCode::BadInput, "unreadable: " + img.error().message);
    cv::Mat linear = img->linear;
    if (linear.channels() == 1) cv::cvtColor(linear, linear, cv::COLOR_GRAY2BGR);
    const Exposure e = normalising_exposure(linear);
    Background b;
    linear.convertTo(b.pixels, CV_32FC3, e.scale);
    // White stays white: the normalised capture is an image in [0, 1] like a folder's, so both kinds meet
    // the gain and noise augmentations (and their clip) the same way.
    b.pixels = cv::min(b.pixels, 1.0);
    b.encoding = PixelEncoding::Linear;
    nlohmann::json exposure = law_json();
    exposure["percentile_luminance"] = e.percentile_luminance;
    exposure["scale"] = e.scale;
    b.record = {{"source", describe()},
                {"capture_id", row.capture_id},
                {"path", row.path},
                {"sha256", row.sha256},
                {"accepted_pairs", row.pairs},
                {"encoding", "linear"},
                {"size", {linear.cols, linear.rows}},
                {"exposure", exposure}};
    return b;
  }

 private:
  fs::path root_;
  std::vector<PairGroundTruth> rows_;
};

}  // namespace

Exposure normalising_exposure(const cv::Mat& linear) {
  cv::Mat y = to_luminance(linear).reshape(1, 1).clone();
  Exposure e;
  if (y.cols == 0) return e;
  const int at = std::min(y.cols - 1, static_cast<int>(ExposureLaw::kPercentile * y.cols));
  std::nth_element(y.ptr<float>(), y.ptr<float>() + at, y.ptr<float>() + y.cols);
  e.percentile_luminance = y.at<float>(at);
  e.scale = std::clamp(ExposureLaw::kTarget / std::max(e.percentile_luminance, ExposureLaw::kFloor),
                       ExposureLaw::kMinScale, ExposureLaw::kMaxScale);
  return e;
}

Result<std::unique_ptr<BackgroundSource>> open_catalog_background_source(const std::string& root_text) {
  const fs::path root(root_text);
  if (!fs::exists(root / Catalog::kFileName))
    return fail(ErrorCode::NotFound, "no catalogue at " + root_text + " (catalog:ROOT takes a dataset root)");
  auto catalog = open_catalog_read_only(rig_catalog_at(root));
  if (!catalog) return std::unexpected(catalog.error());
  auto rows = accepted_pair_ground_truths(*catalog);
  if (!rows) return std::unexpected(rows.error());
  if (rows->empty())
    return fail(ErrorCode::BadInput, "catalog:" + root_text +
                                         " has no accepted pair: no ground-truth capture to take as a background "
                                         "(capture a session, or give --backgrounds DIR)");
  return std::unique_ptr<BackgroundSource>(std::make_unique<CatalogBackgrounds>(root, std::move(*rows)));
}

}  // namespace flarerig::synth
