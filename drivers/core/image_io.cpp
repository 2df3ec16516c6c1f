// Image decoding into linear float: OpenCV for ordinary formats, LibRaw for camera RAW.
#include "drivers/core/image_io.h"

#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>

#include <libraw/libraw.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "drivers/core/image_limits.h"
#include "drivers/core/png_luminance.h"

namespace flarerig {
namespace {

bool is_raw_extension(std::string ext) {
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  static const std::array<const char*, 14> raw = {".cr2", ".cr3", ".nef", ".arw", ".dng", ".raf", ".orf",
                                                  ".rw2", ".pef", ".srw", ".nrw", ".3fr", ".iiq", ".x3f"};
  return std::find(raw.begin(), raw.end(), ext) != raw.end();
}

// sRGB decoding curve, as a lookup table for 8-bit input.
cv::Mat srgb_to_linear_lut() {
  cv::Mat lut(1, 256, CV_32F);
  for (int i = 0; i < 256; ++i) {
    double v = i / 255.0;
    lut.at<float>(i) = static_cast<float>(v <= 0.04045 ? v / 12.92 : std::pow((v + 0.055) / 1.055, 2.4));
  }
  return lut;
}

Result<LoadedImage> load_raw(const std::filesystem::path& path, bool half_size = false) {
  LibRaw raw;
  if (raw.open_file(path.c_str()) != LIBRAW_SUCCESS)
    return fail(ErrorCode::BadInput, "not a camera RAW file LibRaw can read: " + path.string());
  if (raw.unpack() != LIBRAW_SUCCESS) return fail(ErrorCode::BadInput, "corrupt RAW data in " + path.string());
  // Linear output: no gamma, no auto-brightening, camera white balance, 16 bits (settings kept reproducible).
  raw.imgdata.params.gamm[0] = 1.0;
  raw.imgdata.params.gamm[1] = 1.0;
  raw.imgdata.params.no_auto_bright = 1;
  raw.imgdata.params.output_bps = 16;
  raw.imgdata.params.use_camera_wb = 1;
  raw.imgdata.params.half_size = half_size ? 1 : 0;  // one pixel per 2x2 photosites: no demosaicing, 1/4 the work
  if (raw.dcraw_process() != LIBRAW_SUCCESS) return fail(ErrorCode::BadInput, "cannot develop " + path.string());
  int err = 0;
  libraw_processed_image_t* img = raw.dcraw_make_mem_image(&err);
  if (!img || err != LIBRAW_SUCCESS) return fail(ErrorCode::BadInput, "cannot develop " + path.string());
  cv::Mat rgb(img->height, img->width, img->colors == 3 ? CV_16UC3 : CV_16UC1, img->data);
  LoadedImage out;
  rgb.convertTo(out.linear, rgb.channels() == 3 ? CV_32FC3 : CV_32FC1, 1.0 / 65535.0);
  if (out.linear.channels() == 3) cv::cvtColor(out.linear, out.linear, cv::COLOR_RGB2BGR);
  LibRaw::dcraw_clear_mem(img);
  out.source_bit_depth = 16;
  out.was_raw = true;
  return out;
}

// JPEG by its first bytes (the only format OpenCV decodes at a reduced size).
bool is_jpeg(const std::filesystem::path& path) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) return false;
  unsigned char magic[3] = {0, 0, 0};
  const bool ok = std::fread(magic, 1, 3, f) == 3;
  std::fclose(f);
  return ok && magic[0] == 0xFF && magic[1] == 0xD8 && magic[2] == 0xFF;
}

int reduced_flag(int reduce, bool gray) {
  switch (reduce) {
    case 2:
      return gray ? cv::IMREAD_REDUCED_GRAYSCALE_2 : cv::IMREAD_REDUCED_COLOR_2;
    case 4:
      return gray ? cv::IMREAD_REDUCED_GRAYSCALE_4 : cv::IMREAD_REDUCED_COLOR_4;
    case 8:
      return gray ? cv::IMREAD_REDUCED_GRAYSCALE_8 : cv::IMREAD_REDUCED_COLOR_8;
    default:
      return gray ? cv::IMREAD_GRAYSCALE : cv::IMREAD_UNCHANGED;
  }
}

// Block mean by `factor` (exact for integer factors: INTER_AREA), the rows / columns past a whole block dropped.
cv::Mat block_mean(const cv::Mat& img, int factor) {
  if (factor <= 1) return img;
  cv::Mat out;
  const cv::Rect whole(0, 0, img.cols / factor * factor, img.rows / factor * factor);
  cv::resize(img(whole), out, cv::Size(whole.width / factor, whole.height / factor), 0, 0, cv::INTER_AREA);
  return out;
}

Result<LoadedImage> decode_linear(const std::filesystem::path& path, int imread_flags) {
  cv::Mat img;
  try {
    img = cv::imread(path.string(), imread_flags);
  } catch (const cv::Exception& e) {
    return fail(ErrorCode::BadInput, "cannot decode " + path.string() + ": " + e.what());
  }
  if (img.empty()) return fail(ErrorCode::BadInput, "not an image OpenCV or LibRaw can read: " + path.string());
  if (img.channels() == 4) cv::cvtColor(img, img, cv::COLOR_BGRA2BGR);
  if (img.channels() == 2) cv::extractChannel(img, img, 0);

  LoadedImage out;
  const int type = img.channels() == 3 ? CV_32FC3 : CV_32FC1;
  switch (img.depth()) {
    case CV_8U: {
      static const cv::Mat lut = srgb_to_linear_lut();
      cv::Mat lin;
      cv::LUT(img, lut.reshape(1), lin);  // lut is single channel; applies per channel
      lin.convertTo(out.linear, type);
      out.source_bit_depth = 8;
      out.was_srgb_encoded = true;
      break;
    }
    case CV_16U:
      img.convertTo(out.linear, type, 1.0 / 65535.0);
      out.source_bit_depth = 16;
      break;
    case CV_32F:
      img.convertTo(out.linear, type);
      out.source_bit_depth = 32;
      break;
    default:
      return fail(ErrorCode::BadInput, "unsupported pixel depth in " + path.string());
  }
  if (auto s = check_finite_pixels(out.linear, path); !s) return std::unexpected(s.error());
  return out;
}

}  // namespace

Result<LoadedImage> load_linear_image(const std::filesystem::path& path) {
  if (auto s = check_image_input(path); !s)
    return std::unexpected(s.error());  // what it is, and its size from the header
  // A temporary download ".x.nef.part" is judged by the extension it will have.
  const auto ext = path.extension() == ".part" ? path.stem().extension() : path.extension();
  if (is_raw_extension(ext.string())) return load_raw(path);
  return decode_linear(path, cv::IMREAD_UNCHANGED);
}

Result<ReducedImage> load_linear_image(const std::filesystem::path& path, const DecodeOptions& options) {
  if (options.reduce != 1 && options.reduce != 2 && options.reduce != 4 && options.reduce != 8)
    return fail(ErrorCode::BadInput, "decode reduction must be 1, 2, 4 or 8, got " + std::to_string(options.reduce));
  if (auto s = check_image_input(path); !s) return std::unexpected(s.error());
  ReducedImage out;
  int reduce = options.reduce;
  if (reduce > 1) {
    // Never below 64 px on a side (the static check's minimum): fall back to the full size.
    auto header = read_image_header(path);
    if (header && *header && std::min((*header)->width, (*header)->height) / static_cast<std::uint64_t>(reduce) < 64)
      reduce = 1;
  }
  const auto ext = path.extension() == ".part" ? path.stem().extension() : path.extension();
  Result<LoadedImage> img = std::unexpected(Error{ErrorCode::Internal, ""});
  int left = reduce;  // the part of the reduction the codec did not do
  if (is_raw_extension(ext.string())) {
    img = load_raw(path, reduce >= 2);
    if (reduce >= 2) left = reduce / 2;
  } else if (reduce > 1 && is_jpeg(path)) {
    img = decode_linear(path, reduced_flag(reduce, options.gray));
    left = 1;
  } else if (options.gray && is_png(path)) {
    img = load_png_luminance(path);  // row by row: never the whole colour image in memory
    if (!img && img.error().code == ErrorCode::Unsupported) img = decode_linear(path, cv::IMREAD_UNCHANGED);
  } else {
    img = decode_linear(path, options.gray && is_jpeg(path) ? cv::IMREAD_GRAYSCALE : cv::IMREAD_UNCHANGED);
  }
  if (!img) return std::unexpected(img.error());
  out.image = std::move(*img);
  out.image.linear = block_mean(out.image.linear, left);
  if (options.gray && out.image.linear.channels() == 3) out.image.linear = to_luminance(out.image.linear);
  out.reduce = reduce;
  return out;
}

cv::Mat to_luminance(const cv::Mat& linear) {
  if (linear.channels() == 1) {
    cv::Mat out;
    linear.convertTo(out, CV_32F);
    return out;
  }
  cv::Mat out;
  cv::transform(linear, out, cv::Matx13f(0.0722f, 0.7152f, 0.2126f));  // BGR order
  return out;
}

namespace {

// Encodes as PNG whatever the file name says (temporary names end in ".part").
Status write_png_bytes(const std::filesystem::path& path, const cv::Mat& img) {
  std::vector<uchar> bytes;
  try {
    if (!cv::imencode(".png", img, bytes)) return fail(ErrorCode::Internal, "PNG encoding failed");
  } catch (const cv::Exception& e) {
    return fail(ErrorCode::Internal, std::string("PNG encoding failed: ") + e.what());
  }
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) return fail(ErrorCode::Io, "cannot write " + path.string() + ": " + std::strerror(errno));
  const bool ok = std::fwrite(bytes.data(), 1, bytes.size(), f) == bytes.size();
  const bool closed = std::fclose(f) == 0;
  if (!ok || !closed) return fail(ErrorCode::Io, "cannot write " + path.string() + " (disk full?)");
  return {};
}

}  // namespace

Status write_png16(const std::filesystem::path& path, const cv::Mat& linear) {
  cv::Mat u16;
  linear.convertTo(u16, linear.channels() == 3 ? CV_16UC3 : CV_16UC1, 65535.0);
  return write_png_bytes(path, u16);
}

Status write_png8_srgb(const std::filesystem::path& path, const cv::Mat& linear) {
  cv::Mat out = linear;
  if (linear.depth() != CV_8U) {
    cv::Mat f;
    linear.convertTo(f, CV_32F);
    cv::Mat clipped = cv::min(cv::max(f, 0.0), 1.0);
    cv::Mat encoded(clipped.size(), clipped.type());
    const int n = static_cast<int>(clipped.total() * clipped.channels());
    const float* src = clipped.ptr<float>();
    float* dst = encoded.ptr<float>();
    for (int i = 0; i < n; ++i) {
      float v = src[i];
      dst[i] = v <= 0.0031308f ? 12.92f * v : 1.055f * std::pow(v, 1.0f / 2.4f) - 0.055f;
    }
    encoded.convertTo(out, CV_8U, 255.0);
  }
  return write_png_bytes(path, out);
}

}  // namespace flarerig
