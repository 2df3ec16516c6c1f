#include "drivers/core/image_limits.h"

#include <csetjmp>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <memory>

#include <fmt/format.h>
#include <jpeglib.h>
#include <png.h>
#include <tiffio.h>

namespace flarerig {
namespace {

namespace fs = std::filesystem;

struct FileCloser {
  void operator()(std::FILE* f) const { std::fclose(f); }
};
using File = std::unique_ptr<std::FILE, FileCloser>;

Error corrupt(const fs::path& path, const char* format) {
  return {ErrorCode::BadInput, fmt::format("corrupt {} header in {}", format, path.string()), false};
}

Result<ImageHeader> png_header(const fs::path& path) {
  File f(std::fopen(path.c_str(), "rb"));
  if (!f) return fail(ErrorCode::Io, "cannot open " + path.string());
  png_structp png = png_create_read_struct(
      PNG_LIBPNG_VER_STRING, nullptr, [](png_structp p, png_const_charp) { png_longjmp(p, 1); },
      [](png_structp, png_const_charp) {});
  if (!png) return fail(ErrorCode::Internal, "libpng: out of memory");
  png_infop info = png_create_info_struct(png);
  // libpng refuses widths / heights above its own limits (1,000,000 each) while reading the header; ours
  // is a pixel count, so lift its per-side limit to what the format allows and judge the product.
  png_set_user_limits(png, PNG_UINT_31_MAX, PNG_UINT_31_MAX);
  ImageHeader h{"PNG"};
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_read_struct(&png, &info, nullptr);
    return std::unexpected(corrupt(path, "PNG"));
  }
  png_init_io(png, f.get());
  png_read_info(png, info);
  h.width = png_get_image_width(png, info);
  h.height = png_get_image_height(png, info);
  h.channels = png_get_channels(png, info);
  h.bits_per_sample = png_get_bit_depth(png, info);
  png_destroy_read_struct(&png, &info, nullptr);
  return h;
}

Result<ImageHeader> tiff_header(const fs::path& path) {
  TIFFSetErrorHandler(nullptr);  // libtiff prints to stderr by default; the error is ours to report
  TIFFSetWarningHandler(nullptr);
  TIFF* t = TIFFOpen(path.c_str(), "r");
  if (!t) return std::unexpected(corrupt(path, "TIFF"));
  ImageHeader h{"TIFF"};
  std::uint32_t w = 0, hh = 0;
  std::uint16_t spp = 1, bps = 1;
  const bool ok = TIFFGetField(t, TIFFTAG_IMAGEWIDTH, &w) == 1 && TIFFGetField(t, TIFFTAG_IMAGELENGTH, &hh) == 1;
  TIFFGetFieldDefaulted(t, TIFFTAG_SAMPLESPERPIXEL, &spp);
  TIFFGetFieldDefaulted(t, TIFFTAG_BITSPERSAMPLE, &bps);
  TIFFClose(t);
  if (!ok) return std::unexpected(corrupt(path, "TIFF"));
  h.width = w;
  h.height = hh;
  h.channels = spp;
  h.bits_per_sample = bps;
  return h;
}

struct JpegError {
  jpeg_error_mgr mgr;
  std::jmp_buf jump;
};

Result<ImageHeader> jpeg_header(const fs::path& path) {
  File f(std::fopen(path.c_str(), "rb"));
  if (!f) return fail(ErrorCode::Io, "cannot open " + path.string());
  jpeg_decompress_struct cinfo{};
  JpegError err{};
  cinfo.err = jpeg_std_error(&err.mgr);
  err.mgr.error_exit = [](j_common_ptr c) { std::longjmp(reinterpret_cast<JpegError*>(c->err)->jump, 1); };
  err.mgr.output_message = [](j_common_ptr) {};
  if (setjmp(err.jump)) {
    jpeg_destroy_decompress(&cinfo);
    return std::unexpected(corrupt(path, "JPEG"));
  }
  jpeg_create_decompress(&cinfo);
  jpeg_stdio_src(&cinfo, f.get());
  jpeg_read_header(&cinfo, TRUE);
  ImageHeader h{"JPEG", cinfo.image_width, cinfo.image_height, cinfo.num_components, 8};
  jpeg_destroy_decompress(&cinfo);
  return h;
}

const char* kind_of(fs::file_type t) {
  switch (t) {
    case fs::file_type::directory:
      return "a directory";
    case fs::file_type::character:
      return "a character device";
    case fs::file_type::block:
      return "a block device";
    case fs::file_type::fifo:
      return "a FIFO (named pipe)";
    case fs::file_type::socket:
      return "a socket";
    default:
      return "not a regular file";
  }
}

}  // namespace

std::uint64_t max_image_pixels() {
  if (const char* v = std::getenv("FLARERIG_MAX_IMAGE_PIXELS"); v && *v) {
    char* end = nullptr;
    const unsigned long long n = std::strtoull(v, &end, 10);
    if (end && *end == '\0' && n > 0) return n;
  }
  return kDefaultMaxImagePixels;
}

Result<std::optional<ImageHeader>> read_image_header(const fs::path& path) {
  unsigned char magic[8] = {};
  {
    std::ifstream in(path, std::ios::binary);
    if (!in) return fail(ErrorCode::Io, "cannot open " + path.string());
    in.read(reinterpret_cast<char*>(magic), sizeof magic);
    if (in.gcount() < 4) return std::optional<ImageHeader>();
  }
  Result<ImageHeader> h = ImageHeader{};
  if (png_sig_cmp(magic, 0, 8) == 0) {
    h = png_header(path);
  } else if ((magic[0] == 'I' && magic[1] == 'I' && (magic[2] == 42 || magic[2] == 43) && magic[3] == 0) ||
             (magic[0] == 'M' && magic[1] == 'M' && magic[2] == 0 && (magic[3] == 42 || magic[3] == 43))) {
    h = tiff_header(path);
  } else if (magic[0] == 0xFF && magic[1] == 0xD8 && magic[2] == 0xFF) {
    h = jpeg_header(path);
  } else {
    return std::optional<ImageHeader>();
  }
  if (!h) return std::unexpected(h.error());
  return std::optional<ImageHeader>(*h);
}

Status check_image_input(const fs::path& path) {
  std::error_code ec;
  const auto st = fs::status(path, ec);
  if (st.type() == fs::file_type::not_found || (ec && st.type() == fs::file_type::none))
    return fail(ErrorCode::NotFound, "no such file: " + path.string());
  if (st.type() != fs::file_type::regular)
    return fail(ErrorCode::BadInput, fmt::format("{} is {}, not an image file", path.string(), kind_of(st.type())));
  auto header = read_image_header(path);
  if (!header) return std::unexpected(header.error());
  if (!*header) return {};
  const auto& h = **header;
  const std::uint64_t pixels = h.width * h.height, limit = max_image_pixels();
  if (h.width == 0 || h.height == 0)
    return fail(ErrorCode::BadInput,
                fmt::format("{} says it is {}x{}: an empty image", path.string(), h.width, h.height));
  if (pixels > limit)
    return fail(ErrorCode::BadInput,
                fmt::format("{} is a {}x{} {} ({:.1f} MP, {} x {}-bit): above the {:.1f} MP limit, not decoded "
                            "(set FLARERIG_MAX_IMAGE_PIXELS to allow larger images)",
                            path.string(), h.width, h.height, h.format, static_cast<double>(pixels) / 1e6, h.channels,
                            h.bits_per_sample, static_cast<double>(limit) / 1e6));
  return {};
}

Status check_finite_pixels(const cv::Mat& image, const fs::path& path) {
  if (image.depth() != CV_32F && image.depth() != CV_64F) return {};
  const cv::Mat flat = image.reshape(1);
  std::uint64_t bad = 0;
  int first_x = -1, first_y = -1;
  for (int y = 0; y < flat.rows; ++y) {
    for (int x = 0; x < flat.cols; ++x) {
      const double v = flat.depth() == CV_32F ? static_cast<double>(flat.ptr<float>(y)[x]) : flat.ptr<double>(y)[x];
      if (std::isfinite(v)) continue;
      if (bad++ == 0) {
        first_x = x / image.channels();
        first_y = y;
      }
    }
  }
  if (bad == 0) return {};
  return fail(ErrorCode::BadInput,
              fmt::format("{} has {} non-finite sample(s) (NaN or infinity), the first at x={}, y={}: "
                          "not a usable frame (re-export it without NaN, or mask those pixels to 0)",
                          path.string(), bad, first_x, first_y));
}

}  // namespace flarerig
