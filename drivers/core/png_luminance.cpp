// Row-wise PNG luminance with libpng. libpng reports errors by longjmp: the two functions that call it
// (read_header, read_rows) touch only what their caller allocated, so no C++ object is live across a jump.
#include "drivers/core/png_luminance.h"

#include <array>
#include <cmath>
#include <csetjmp>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include <png.h>

namespace flarerig {
namespace {

struct ErrorSink {
  char message[256] = {0};
};

void on_error(png_structp png, png_const_charp msg) {
  auto* sink = static_cast<ErrorSink*>(png_get_error_ptr(png));
  std::snprintf(sink->message, sizeof sink->message, "%s", msg);
  png_longjmp(png, 1);
}
void on_warning(png_structp, png_const_charp) {}

struct Header {
  png_uint_32 width = 0, height = 0;
  int bit_depth = 0, channels = 0, interlace = 0;
  size_t row_bytes = 0;
};

// Reads the header and sets the transforms: palette -> RGB, gray < 8 bit -> 8, 16-bit samples in host order.
bool read_header(png_structp png, png_infop info, std::FILE* file, Header* h) {
  if (setjmp(png_jmpbuf(png))) return false;
  png_init_io(png, file);
  png_read_info(png, info);
  const int color = png_get_color_type(png, info);
  if (color == PNG_COLOR_TYPE_PALETTE) png_set_palette_to_rgb(png);
  if (color == PNG_COLOR_TYPE_GRAY && png_get_bit_depth(png, info) < 8) png_set_expand_gray_1_2_4_to_8(png);
  if (png_get_bit_depth(png, info) == 16) png_set_swap(png);  // PNG is big-endian; a no-op where the host is
  h->interlace = png_get_interlace_type(png, info);
  png_read_update_info(png, info);
  h->width = png_get_image_width(png, info);
  h->height = png_get_image_height(png, info);
  h->bit_depth = png_get_bit_depth(png, info);
  h->channels = png_get_channels(png, info);
  h->row_bytes = png_get_rowbytes(png, info);
  return true;
}

// Linear value of a sample: sRGB-decoded for 8 bit (a table), linear for 16.
struct Linearise {
  std::array<float, 256> srgb{};
  Linearise() {
    for (int i = 0; i < 256; ++i) {
      const double v = i / 255.0;
      srgb[static_cast<size_t>(i)] = static_cast<float>(v <= 0.04045 ? v / 12.92 : std::pow((v + 0.055) / 1.055, 2.4));
    }
  }
};

void row_to_luminance(const png_byte* row, const Header& h, float* out) {
  static const Linearise lin;
  const bool colour = h.channels >= 3;  // RGB or RGBA; gray or gray + alpha otherwise
  const int step = h.channels;
  for (png_uint_32 x = 0; x < h.width; ++x) {
    float r, g, b;
    if (h.bit_depth == 16) {
      const auto* s = reinterpret_cast<const png_uint_16*>(row) + x * static_cast<png_uint_32>(step);
      r = s[0] / 65535.0f;
      g = colour ? s[1] / 65535.0f : r;
      b = colour ? s[2] / 65535.0f : r;
    } else {
      const png_byte* s = row + x * static_cast<png_uint_32>(step);
      r = lin.srgb[s[0]];
      g = colour ? lin.srgb[s[1]] : r;
      b = colour ? lin.srgb[s[2]] : r;
    }
    out[x] = colour ? 0.2126f * r + 0.7152f * g + 0.0722f * b : r;
  }
}

bool read_rows(png_structp png, png_byte* row, const Header* h, cv::Mat* out) {
  if (setjmp(png_jmpbuf(png))) return false;
  for (png_uint_32 y = 0; y < h->height; ++y) {
    png_read_row(png, row, nullptr);
    row_to_luminance(row, *h, out->ptr<float>(static_cast<int>(y)));
  }
  return true;
}

struct ReadStruct {
  png_structp png = nullptr;
  png_infop info = nullptr;
  ~ReadStruct() { png_destroy_read_struct(&png, info ? &info : nullptr, nullptr); }
};

}  // namespace

bool is_png(const std::filesystem::path& path) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) return false;
  png_byte sig[8] = {0};
  const bool ok = std::fread(sig, 1, 8, f) == 8 && png_sig_cmp(sig, 0, 8) == 0;
  std::fclose(f);
  return ok;
}

Result<LoadedImage> load_png_luminance(const std::filesystem::path& path) {
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> file(std::fopen(path.c_str(), "rb"), &std::fclose);
  if (!file) return fail(ErrorCode::NotFound, "cannot open " + path.string());
  png_byte sig[8] = {0};
  if (std::fread(sig, 1, 8, file.get()) != 8 || png_sig_cmp(sig, 0, 8) != 0)
    return fail(ErrorCode::BadInput, "not a PNG: " + path.string());
  std::rewind(file.get());

  ErrorSink sink;
  ReadStruct rs;
  rs.png = png_create_read_struct(PNG_LIBPNG_VER_STRING, &sink, on_error, on_warning);
  if (!rs.png) return fail(ErrorCode::Internal, "libpng: out of memory");
  rs.info = png_create_info_struct(rs.png);
  if (!rs.info) return fail(ErrorCode::Internal, "libpng: out of memory");

  Header h;
  if (!read_header(rs.png, rs.info, file.get(), &h))
    return fail(ErrorCode::BadInput, "corrupt PNG " + path.string() + ": " + sink.message);
  if (h.interlace != PNG_INTERLACE_NONE)
    return fail(ErrorCode::Unsupported, "interlaced PNG (decoded whole instead): " + path.string());
  if (h.width == 0 || h.height == 0 || h.channels < 1 || h.channels > 4 || (h.bit_depth != 8 && h.bit_depth != 16))
    return fail(ErrorCode::BadInput, "unsupported PNG layout in " + path.string());

  LoadedImage out;
  out.linear.create(static_cast<int>(h.height), static_cast<int>(h.width), CV_32FC1);
  out.source_bit_depth = h.bit_depth;
  out.was_srgb_encoded = h.bit_depth == 8;
  std::vector<png_byte> row(h.row_bytes);
  if (!read_rows(rs.png, row.data(), &h, &out.linear))
    return fail(ErrorCode::BadInput, "corrupt PNG " + path.string() + ": " + sink.message);
  return out;
}

}  // namespace flarerig
