// Encoding in memory (cv::imencode) so the durable path can write a temporary name of any extension.
#include "daemon/catalog/fused_ground_truth.h"

#include <cstdio>
#include <fstream>

#include <opencv2/imgcodecs.hpp>

#include "drivers/core/durable_file.h"
#include "drivers/core/image_io.h"

namespace flarerig {
namespace {

std::string lower_extension(const std::filesystem::path& p) {
  std::string e = p.extension().string();
  for (auto& ch : e) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  return e;
}

Result<std::vector<unsigned char>> encode_fused(const std::filesystem::path& path, const cv::Mat& linear) {
  const std::string ext = lower_extension(path);
  std::vector<unsigned char> bytes;
  bool ok = false;
  if (ext == ".tif" || ext == ".tiff") {
    cv::Mat f;
    linear.convertTo(f, linear.channels() == 3 ? CV_32FC3 : CV_32FC1);
    // LZW: OpenCV's default for float TIFF is SGILOG (LogLuv), lossy by ~1.5 % — not for ground truth.
    ok = cv::imencode(".tiff", f, bytes, {cv::IMWRITE_TIFF_COMPRESSION, 5});
  } else if (ext == ".png") {
    cv::Mat u16, clipped;
    cv::min(cv::max(linear, 0.0), 1.0, clipped);
    clipped.convertTo(u16, linear.channels() == 3 ? CV_16UC3 : CV_16UC1, 65535.0);
    ok = cv::imencode(".png", u16, bytes);
  } else {
    return fail(ErrorCode::BadInput,
                "the fused view is written as .tif/.tiff (32-bit float) or .png (16-bit), not '" + path.string() + "'");
  }
  if (!ok) return fail(ErrorCode::Io, "cannot encode " + path.string());
  return bytes;
}

Result<std::vector<unsigned char>> encode_support(const std::filesystem::path& path, const cv::Mat& support) {
  if (lower_extension(path) != ".png")
    return fail(ErrorCode::BadInput, "the support image is written as .png, not '" + path.string() + "'");
  std::vector<unsigned char> bytes;
  if (!cv::imencode(".png", support, bytes)) return fail(ErrorCode::Io, "cannot encode " + path.string());
  return bytes;
}

Status write_bytes(const std::filesystem::path& path, const std::vector<unsigned char>& bytes) {
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  f.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  f.close();
  if (!f) return fail(ErrorCode::Io, "cannot write " + path.string());
  return {};
}

Status write_durable(const std::filesystem::path& path, const std::vector<unsigned char>& bytes) {
  if (std::filesystem::exists(path))
    return fail(ErrorCode::BadInput, path.string() + " exists: a fused ground truth is never replaced silently");
  const auto temp = temp_path_for(path);
  if (auto s = write_bytes(temp, bytes); !s) return s;
  return make_durable(temp, path);
}

}  // namespace

Result<MultiviewFusion> fuse_view_files(const std::vector<std::filesystem::path>& paths, int reference,
                                        const MultiviewFusionOptions& options,
                                        const std::vector<std::optional<ExposureSettings>>& settings) {
  std::vector<FusionView> views;
  for (size_t i = 0; i < paths.size(); ++i) {
    auto img = load_linear_image(paths[i]);
    if (!img)
      return fail(img.error().code,
                  "view " + std::to_string(i) + " (" + paths[i].string() + "): " + img.error().message);
    views.push_back({paths[i].filename().string(), img->linear, i < settings.size() ? settings[i] : std::nullopt});
  }
  return fuse_views(views, reference, options);
}

Status check_fused_image_path(const std::filesystem::path& path) {
  const std::string ext = lower_extension(path);
  if (ext == ".tif" || ext == ".tiff" || ext == ".png") return {};
  return fail(ErrorCode::BadInput,
              "the fused view is written as .tif/.tiff (32-bit float) or .png (16-bit), not '" + path.string() + "'");
}

Status write_fused_image(const std::filesystem::path& path, const cv::Mat& linear) {
  auto bytes = encode_fused(path, linear);
  if (!bytes) return std::unexpected(bytes.error());
  return write_bytes(path, *bytes);
}

Status write_support_image(const std::filesystem::path& path, const cv::Mat& support) {
  auto bytes = encode_support(path, support);
  if (!bytes) return std::unexpected(bytes.error());
  return write_bytes(path, *bytes);
}

Result<FusedGroundTruth> write_fused_ground_truth(const std::filesystem::path& root, const FusedGroundTruthRequest& r,
                                                  const MultiviewFusionOptions& options) {
  if (r.sequence.empty() || r.sequence.find('/') != std::string::npos || r.sequence.find("..") != std::string::npos)
    return fail(ErrorCode::BadInput, "a sequence name is one path component, not '" + r.sequence + "'");
  std::vector<std::filesystem::path> absolute;
  for (const auto& p : r.view_paths) absolute.push_back(p.is_absolute() ? p : root / p);
  auto fusion = fuse_view_files(absolute, r.reference, options, r.settings);
  if (!fusion) return std::unexpected(fusion.error());
  FusedGroundTruth out;
  char ref[16];
  std::snprintf(ref, sizeof ref, "%02d", r.reference);
  const std::filesystem::path dir = std::filesystem::path("fused") / r.sequence;
  out.fused_path = dir / ("fused-" + std::string(ref) + ".tiff");
  out.support_path = dir / ("support-" + std::string(ref) + ".png");
  out.report_path = dir / ("fusion-" + std::string(ref) + ".json");
  std::error_code ec;
  std::filesystem::create_directories(root / dir, ec);
  if (ec) return fail(ErrorCode::Io, "cannot create " + (root / dir).string() + ": " + ec.message());
  if (auto s = fsync_path(root / "fused"); !s) return std::unexpected(s.error());

  auto fused_bytes = encode_fused(out.fused_path, fusion->fused);
  if (!fused_bytes) return std::unexpected(fused_bytes.error());
  auto support_bytes = encode_support(out.support_path, fusion->support);
  if (!support_bytes) return std::unexpected(support_bytes.error());
  nlohmann::json report = to_json(*fusion);
  nlohmann::json sources = nlohmann::json::array();
  for (size_t i = 0; i < r.view_paths.size(); ++i)
    sources.push_back({{"path", r.view_paths[i].string()},
                       {"capture_id", i < r.capture_ids.size() && r.capture_ids[i] ? nlohmann::json(*r.capture_ids[i])
                                                                                   : nlohmann::json(nullptr)}});
  report["view_files"] = sources;
  report["fused_path"] = out.fused_path.string();
  report["support_path"] = out.support_path.string();
  const std::string text = report.dump(2) + "\n";
  // The report last: its presence says the images before it are complete.
  if (auto s = write_durable(root / out.fused_path, *fused_bytes); !s) return std::unexpected(s.error());
  if (auto s = write_durable(root / out.support_path, *support_bytes); !s) return std::unexpected(s.error());
  if (auto s = write_durable(root / out.report_path, std::vector<unsigned char>(text.begin(), text.end())); !s)
    return std::unexpected(s.error());
  out.fusion = std::move(*fusion);
  return out;
}

}  // namespace flarerig
