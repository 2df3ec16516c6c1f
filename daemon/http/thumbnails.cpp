#include "daemon/http/thumbnails.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "daemon/analysis/overlay.h"
#include "daemon/analysis/static_check.h"
#include "daemon/catalog/catalog_location.h"
#include "daemon/catalog/queries.h"
#include "drivers/core/image_io.h"

namespace flarerig {
namespace {

cv::Mat fit_within(const cv::Mat& img, int max_side) {
  const int side = std::max(img.cols, img.rows);
  if (side <= max_side) return img;
  const double f = static_cast<double>(max_side) / side;
  cv::Mat out;
  cv::resize(img, out,
             cv::Size(std::max(1, static_cast<int>(std::lround(img.cols * f))),
                      std::max(1, static_cast<int>(std::lround(img.rows * f)))),
             0, 0, cv::INTER_AREA);
  return out;
}

// Linear float -> 8-bit sRGB (the transfer curve of write_png8_srgb), after the downscale.
cv::Mat to_srgb8(const cv::Mat& linear) {
  cv::Mat f;
  linear.convertTo(f, CV_32F);
  f = cv::min(cv::max(f, 0.0), 1.0);
  const int n = static_cast<int>(f.total() * f.channels());
  float* p = f.ptr<float>();
  for (int i = 0; i < n; ++i) p[i] = p[i] <= 0.0031308f ? 12.92f * p[i] : 1.055f * std::pow(p[i], 1.0f / 2.4f) - 0.055f;
  cv::Mat out;
  f.convertTo(out, CV_8U, 255.0);
  return out;
}

Status write_jpeg(const std::filesystem::path& path, const cv::Mat& img8) {
  std::vector<uchar> bytes;
  if (!cv::imencode(".jpg", img8, bytes, {cv::IMWRITE_JPEG_QUALITY, 85}))
    return fail(ErrorCode::Internal, "cannot encode a JPEG for " + path.string());
  std::error_code ec;
  std::filesystem::create_directories(path.parent_path(), ec);
  if (ec) return fail(ErrorCode::Io, "cannot create " + path.parent_path().string() + ": " + ec.message());
  const auto tmp = path.string() + ".tmp";
  {
    FILE* f = std::fopen(tmp.c_str(), "wb");
    if (!f) return fail(ErrorCode::Io, "cannot write " + tmp);
    const bool ok = std::fwrite(bytes.data(), 1, bytes.size(), f) == bytes.size();
    if (std::fclose(f) != 0 || !ok) {
      std::error_code ignored;
      std::filesystem::remove(tmp, ignored);  // a full disk leaves no 0-byte .tmp behind (#30.7)
      return fail(ErrorCode::Io, "cannot write " + tmp + " (disk full?)");
    }
  }
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::error_code ignored;
    std::filesystem::remove(tmp, ignored);
    return fail(ErrorCode::Io, "cannot rename " + tmp + ": " + ec.message());
  }
  return {};
}

Result<std::string> capture_path(Catalog& catalog, RowId id) {
  auto c = show_capture(catalog, id);
  if (!c) return std::unexpected(c.error());
  if (!c->contains("path") || !(*c)["path"].is_string())
    return fail(ErrorCode::NotFound, "capture " + std::to_string(id) + " has no file");
  return (*c)["path"].get<std::string>();
}

}  // namespace

std::filesystem::path thumbnail_dir(const std::filesystem::path& root) { return root / ".cache" / "thumbs"; }

Result<std::filesystem::path> ThumbnailCache::capture_thumbnail(RowId capture_id) {
  const auto out = thumbnail_dir(root_) / ("c" + std::to_string(capture_id) + ".jpg");
  std::lock_guard lock(thumb_mutex_);
  if (std::error_code ec; std::filesystem::exists(out, ec)) return out;
  auto catalog = open_catalog_read_only({root_, catalog_url_});
  if (!catalog) return std::unexpected(catalog.error());
  auto rel = capture_path(*catalog, capture_id);
  if (!rel) return std::unexpected(rel.error());
  auto img = load_linear_image(root_ / *rel);
  if (!img) return std::unexpected(img.error());
  if (auto s = write_jpeg(out, to_srgb8(fit_within(img->linear, kThumbnailMaxSide))); !s)
    return std::unexpected(s.error());
  return out;
}

Result<std::filesystem::path> ThumbnailCache::pair_check_image(RowId pair_id) {
  const auto out = thumbnail_dir(root_) / ("p" + std::to_string(pair_id) + "-check.jpg");
  std::lock_guard lock(check_mutex_);
  if (std::error_code ec; std::filesystem::exists(out, ec)) return out;
  auto catalog = open_catalog_read_only({root_, catalog_url_});
  if (!catalog) return std::unexpected(catalog.error());
  auto pair = show_pair(*catalog, pair_id);
  if (!pair) return std::unexpected(pair.error());
  auto gt_rel = capture_path(*catalog, (*pair)["gt_capture_id"].get<RowId>());
  if (!gt_rel) return std::unexpected(gt_rel.error());
  auto fl_rel = capture_path(*catalog, (*pair)["flare_capture_id"].get<RowId>());
  if (!fl_rel) return std::unexpected(fl_rel.error());
  auto gt = load_linear_image(root_ / *gt_rel);
  if (!gt) return std::unexpected(gt.error());
  auto fl = load_linear_image(root_ / *fl_rel);
  if (!fl) return std::unexpected(fl.error());
  // The check again, with the default limits: the drawing shows the tiles and arrows the catalogue does
  // not keep. The page prints the catalogue's own numbers and verdict beside it (a plan with other
  // limits may have judged the pair differently from the verdict written on this picture).
  StaticCheckOptions options;
  auto r = check_static(gt->linear, fl->linear, options);
  if (!r) return std::unexpected(r.error());
  const cv::Mat drawn = render_static_overlay(gt->linear, fl->linear, *r);
  if (auto s = write_jpeg(out, fit_within(drawn, kCheckImageMaxSide)); !s) return std::unexpected(s.error());
  return out;
}

}  // namespace flarerig
