// #16.5-7: images that cannot hurt. A decompression bomb is refused from its header before anything is
// decoded; the limit is configurable; a NaN in a float TIFF is an error; a directory or a device is named.
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <tiffio.h>
#include <zlib.h>

#include "drivers/core/image_io.h"
#include "drivers/core/image_limits.h"

namespace flarerig {
namespace {

namespace fs = std::filesystem;

void put32(std::string& s, std::uint32_t v) {
  for (int i = 3; i >= 0; --i) s.push_back(static_cast<char>((v >> (8 * i)) & 0xFF));
}

void chunk(std::string& png, const char* type, const std::string& data) {
  put32(png, static_cast<std::uint32_t>(data.size()));
  const std::string body = std::string(type, 4) + data;
  png += body;
  put32(png, static_cast<std::uint32_t>(
                 ::crc32(0, reinterpret_cast<const Bytef*>(body.data()), static_cast<uInt>(body.size()))));
}

// A PNG whose header says width x height, 16-bit RGB, with a little deflated data after it (the 2.3 MB
// bomb of the issue inflates to 2.4 GB; this one is only as big as it needs to be to reach the decoder).
std::string bomb_png(std::uint32_t width, std::uint32_t height) {
  std::string png("\x89PNG\r\n\x1a\n", 8), ihdr;
  put32(ihdr, width);
  put32(ihdr, height);
  ihdr += std::string("\x10\x02\x00\x00\x00", 5);  // 16 bits, RGB, deflate, no filter, no interlace
  chunk(png, "IHDR", ihdr);
  std::string zeros(1 << 20, '\0');
  uLongf n = compressBound(static_cast<uLong>(zeros.size()));
  std::string z(n, '\0');
  ::compress(reinterpret_cast<Bytef*>(z.data()), &n, reinterpret_cast<const Bytef*>(zeros.data()),
             static_cast<uLong>(zeros.size()));
  z.resize(n);
  chunk(png, "IDAT", z);
  chunk(png, "IEND", "");
  return png;
}

class ImageLimitsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("flarerig-imglim-" + std::to_string(::getpid()) + "-" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    ::unsetenv("FLARERIG_MAX_IMAGE_PIXELS");
  }
  void TearDown() override {
    ::unsetenv("FLARERIG_MAX_IMAGE_PIXELS");
    fs::remove_all(dir_);
  }
  fs::path write(const std::string& name, const std::string& bytes) {
    const fs::path p = dir_ / name;
    std::ofstream(p, std::ios::binary) << bytes;
    return p;
  }
  fs::path dir_;
};

TEST_F(ImageLimitsTest, ADecompressionBombIsRefusedFromItsHeader) {
  const fs::path p = write("bomb.png", bomb_png(20000, 20000));
  auto h = read_image_header(p);
  ASSERT_TRUE(h && *h) << (h ? "no header" : h.error().message);
  EXPECT_EQ((*h)->width, 20000u);
  EXPECT_EQ((*h)->height, 20000u);
  EXPECT_EQ((*h)->channels, 3);
  EXPECT_EQ((*h)->bits_per_sample, 16);
  auto img = load_linear_image(p);
  ASSERT_FALSE(img);
  EXPECT_EQ(img.error().code, ErrorCode::BadInput);
  const std::string& m = img.error().message;
  EXPECT_NE(m.find("20000x20000 PNG (400.0 MP"), std::string::npos) << m;
  EXPECT_NE(m.find("above the 250.0 MP limit, not decoded"), std::string::npos) << m;
  EXPECT_NE(m.find("FLARERIG_MAX_IMAGE_PIXELS"), std::string::npos) << m;
}

TEST_F(ImageLimitsTest, TheLimitIsConfigurableForPngTiffAndJpeg) {
  const cv::Mat small(64, 80, CV_8UC3, cv::Scalar(10, 20, 30));
  for (const char* name : {"a.png", "a.tif", "a.jpg"}) {
    const fs::path p = dir_ / name;
    ASSERT_TRUE(cv::imwrite(p.string(), small));
    ::setenv("FLARERIG_MAX_IMAGE_PIXELS", "5000", 1);  // 64 x 80 = 5120 pixels
    EXPECT_EQ(max_image_pixels(), 5000u);
    auto refused = load_linear_image(p);
    ASSERT_FALSE(refused) << name;
    EXPECT_NE(refused.error().message.find("80x64"), std::string::npos) << refused.error().message;
    ::setenv("FLARERIG_MAX_IMAGE_PIXELS", "5120", 1);
    auto loaded = load_linear_image(p);
    ASSERT_TRUE(loaded) << name << ": " << loaded.error().message;
    EXPECT_EQ(loaded->linear.cols, 80);
    ::setenv("FLARERIG_MAX_IMAGE_PIXELS", "not-a-number", 1);
    EXPECT_EQ(max_image_pixels(), kDefaultMaxImagePixels) << "an unusable value falls back to the default";
  }
}

// A 32-bit float RGB TIFF written with libtiff, as HDR tools write them (OpenCV's own TIFF writer turns
// NaN into 0, so it cannot make the file this test needs).
void write_float_tiff(const fs::path& p, int w, int h, bool with_bad) {
  TIFF* t = TIFFOpen(p.c_str(), "w");
  ASSERT_NE(t, nullptr);
  TIFFSetField(t, TIFFTAG_IMAGEWIDTH, w);
  TIFFSetField(t, TIFFTAG_IMAGELENGTH, h);
  TIFFSetField(t, TIFFTAG_SAMPLESPERPIXEL, 3);
  TIFFSetField(t, TIFFTAG_BITSPERSAMPLE, 32);
  TIFFSetField(t, TIFFTAG_SAMPLEFORMAT, SAMPLEFORMAT_IEEEFP);
  TIFFSetField(t, TIFFTAG_PHOTOMETRIC, PHOTOMETRIC_RGB);
  TIFFSetField(t, TIFFTAG_PLANARCONFIG, PLANARCONFIG_CONTIG);
  TIFFSetField(t, TIFFTAG_ROWSPERSTRIP, 1);
  for (int y = 0; y < h; ++y) {
    std::vector<float> row(static_cast<size_t>(w) * 3, 0.5f);
    if (with_bad && y == 5) row[7 * 3 + 1] = std::numeric_limits<float>::quiet_NaN();
    if (with_bad && y == 20) row[30 * 3] = std::numeric_limits<float>::infinity();
    TIFFWriteScanline(t, row.data(), static_cast<std::uint32_t>(y), 0);
  }
  TIFFClose(t);
}

TEST_F(ImageLimitsTest, NonFinitePixelsInAFloatTiffAreRefused) {
  const fs::path p = dir_ / "nan.tif";
  write_float_tiff(p, 48, 32, true);
  auto img = load_linear_image(p);
  ASSERT_FALSE(img);
  EXPECT_EQ(img.error().code, ErrorCode::BadInput);
  EXPECT_NE(img.error().message.find("has 2 non-finite sample(s) (NaN or infinity), the first at x=7, y=5"),
            std::string::npos)
      << img.error().message;

  write_float_tiff(p, 48, 32, false);
  EXPECT_TRUE(load_linear_image(p)) << "finite floats load";
}

TEST_F(ImageLimitsTest, ADirectoryOrADeviceIsNamedAsSuch) {
  auto d = load_linear_image(dir_);
  ASSERT_FALSE(d);
  EXPECT_EQ(d.error().code, ErrorCode::BadInput);
  EXPECT_NE(d.error().message.find("is a directory, not an image file"), std::string::npos) << d.error().message;
  auto z = load_linear_image("/dev/zero");
  ASSERT_FALSE(z);
  EXPECT_NE(z.error().message.find("/dev/zero is a character device, not an image file"), std::string::npos)
      << z.error().message;
  auto missing = load_linear_image(dir_ / "nope.png");
  ASSERT_FALSE(missing);
  EXPECT_EQ(missing.error().code, ErrorCode::NotFound);
  EXPECT_NE(missing.error().message.find("no such file"), std::string::npos);
}

TEST_F(ImageLimitsTest, ACorruptHeaderIsBadInput) {
  auto png = load_linear_image(write("bad.png", std::string("\x89PNG\r\n\x1a\n", 8) + std::string(40, '\x7f')));
  ASSERT_FALSE(png);
  EXPECT_EQ(png.error().code, ErrorCode::BadInput);
  EXPECT_NE(png.error().message.find("corrupt PNG header"), std::string::npos) << png.error().message;
  auto tif = load_linear_image(write("bad.tif", std::string("II*\0", 4) + std::string(12, '\xff')));
  ASSERT_FALSE(tif);
  EXPECT_NE(tif.error().message.find("corrupt TIFF header"), std::string::npos) << tif.error().message;
}

}  // namespace
}  // namespace flarerig
