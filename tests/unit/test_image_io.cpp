// Image I/O: 8/16-bit PNG, TIFF, JPEG linearisation; clear errors for missing and corrupt files.
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "drivers/core/durable_file.h"
#include "drivers/core/image_io.h"
#include "drivers/core/png_luminance.h"
#include "drivers/core/sha256.h"

namespace flarerig {
namespace {

class ImageIo : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() / ("flarerig-io-" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::filesystem::path dir_;
};

TEST_F(ImageIo, Png16RoundTripsLinearValues) {
  cv::Mat img(8, 8, CV_32FC3, cv::Scalar(0.25, 0.5, 0.75));
  ASSERT_TRUE(write_png16(dir_ / "a.png", img));
  auto back = load_linear_image(dir_ / "a.png");
  ASSERT_TRUE(back);
  EXPECT_EQ(back->source_bit_depth, 16);
  EXPECT_NEAR(back->linear.at<cv::Vec3f>(2, 2)[1], 0.5, 1e-4);
}

TEST_F(ImageIo, EightBitIsDecodedFromSrgb) {
  cv::Mat img(4, 4, CV_8UC1, cv::Scalar(188));  // sRGB 188 ~ linear 0.5
  ASSERT_TRUE(cv::imwrite((dir_ / "g.png").string(), img));
  ASSERT_TRUE(cv::imwrite((dir_ / "g.jpg").string(), img));
  for (const char* f : {"g.png", "g.jpg"}) {
    auto back = load_linear_image(dir_ / f);
    ASSERT_TRUE(back) << f;
    EXPECT_TRUE(back->was_srgb_encoded);
    EXPECT_NEAR(back->linear.at<float>(1, 1), 0.5, 0.01) << f;
  }
}

// The static check's row-wise PNG luminance is the whole decode's luminance, for every PNG layout
// OpenCV writes: 8-bit (sRGB) and 16-bit (linear), gray, RGB and RGBA, odd sizes.
TEST_F(ImageIo, PngLuminanceRowByRowEqualsTheWholeDecode) {
  cv::RNG rng(3);
  struct Case {
    const char* name;
    int type;
  };
  for (const Case c : {Case{"rgb8", CV_8UC3}, Case{"rgb16", CV_16UC3}, Case{"gray8", CV_8UC1}, Case{"gray16", CV_16UC1},
                       Case{"rgba16", CV_16UC4}, Case{"rgba8", CV_8UC4}}) {
    cv::Mat img(37, 53, c.type);
    rng.fill(img, cv::RNG::UNIFORM, 0, CV_MAT_DEPTH(c.type) == CV_8U ? 256 : 65536);
    const auto path = dir_ / (std::string(c.name) + ".png");
    ASSERT_TRUE(cv::imwrite(path.string(), img)) << c.name;
    auto whole = load_linear_image(path);
    auto rows = load_png_luminance(path);
    ASSERT_TRUE(whole && rows) << c.name;
    const cv::Mat expected = to_luminance(whole->linear);
    ASSERT_EQ(rows->linear.type(), CV_32FC1) << c.name;
    ASSERT_EQ(rows->linear.size(), expected.size()) << c.name;
    EXPECT_LT(cv::norm(rows->linear, expected, cv::NORM_INF), 2e-6) << c.name;
    EXPECT_EQ(rows->source_bit_depth, whole->source_bit_depth) << c.name;
    EXPECT_EQ(rows->was_srgb_encoded, whole->was_srgb_encoded) << c.name;
    // The gray decode the static check asks for takes this path and gives the same frame.
    auto gray = load_linear_image(path, DecodeOptions{1, true});
    ASSERT_TRUE(gray) << c.name;
    EXPECT_EQ(cv::norm(gray->image.linear, rows->linear, cv::NORM_INF), 0.0) << c.name;
  }
}

TEST_F(ImageIo, PngLuminanceOfATruncatedOrForeignFileIsAClearError) {
  cv::Mat img(64, 64, CV_16UC3, cv::Scalar(1000, 20000, 40000));
  std::vector<uchar> bytes;
  ASSERT_TRUE(cv::imencode(".png", img, bytes));
  std::ofstream(dir_ / "cut.png", std::ios::binary)
      .write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size() / 2));
  auto cut = load_png_luminance(dir_ / "cut.png");
  ASSERT_FALSE(cut);
  EXPECT_EQ(cut.error().code, ErrorCode::BadInput);
  EXPECT_NE(cut.error().message.find("cut.png"), std::string::npos) << cut.error().message;
  ASSERT_TRUE(cv::imwrite((dir_ / "j.jpg").string(), cv::Mat(8, 8, CV_8UC1, cv::Scalar(9))));
  auto jpeg = load_png_luminance(dir_ / "j.jpg");
  ASSERT_FALSE(jpeg);
  EXPECT_EQ(jpeg.error().code, ErrorCode::BadInput);
  EXPECT_FALSE(is_png(dir_ / "j.jpg"));
  auto missing = load_png_luminance(dir_ / "none.png");
  ASSERT_FALSE(missing);
  EXPECT_EQ(missing.error().code, ErrorCode::NotFound);
}

TEST_F(ImageIo, TiffSixteenBit) {
  cv::Mat img(6, 6, CV_16UC1, cv::Scalar(32768));
  ASSERT_TRUE(cv::imwrite((dir_ / "t.tiff").string(), img));
  auto back = load_linear_image(dir_ / "t.tiff");
  ASSERT_TRUE(back);
  EXPECT_NEAR(back->linear.at<float>(0, 0), 0.5, 1e-4);
}

TEST_F(ImageIo, MissingAndCorruptFilesAreClearErrors) {
  auto missing = load_linear_image(dir_ / "nope.png");
  ASSERT_FALSE(missing);
  EXPECT_EQ(missing.error().code, ErrorCode::NotFound);
  std::ofstream(dir_ / "bad.png") << "not a png at all";
  auto bad = load_linear_image(dir_ / "bad.png");
  ASSERT_FALSE(bad);
  EXPECT_EQ(bad.error().code, ErrorCode::BadInput);
  std::ofstream(dir_ / "bad.nef") << "not a raw";
  auto raw = load_linear_image(dir_ / "bad.nef");
  ASSERT_FALSE(raw);
  EXPECT_EQ(raw.error().code, ErrorCode::BadInput);
}

TEST_F(ImageIo, Sha256MatchesTheKnownVector) {
  EXPECT_EQ(sha256_hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  std::ofstream(dir_ / "abc.txt") << "abc";
  auto h = sha256_file(dir_ / "abc.txt");
  ASSERT_TRUE(h);
  EXPECT_EQ(*h, sha256_hex("abc"));
  EXPECT_FALSE(sha256_file(dir_ / "missing"));
}

TEST_F(ImageIo, MakeDurableRenamesAndNeverOverwrites) {
  auto final_path = dir_ / "shot.png";
  auto temp = temp_path_for(final_path);
  EXPECT_EQ(temp.filename().string(), ".shot.png.part");
  std::ofstream(temp) << "one";
  ASSERT_TRUE(make_durable(temp, final_path));
  EXPECT_FALSE(std::filesystem::exists(temp));
  std::ofstream(temp) << "two";
  auto again = make_durable(temp, final_path);
  ASSERT_FALSE(again);
  std::ifstream in(final_path);
  std::string content;
  in >> content;
  EXPECT_EQ(content, "one");
}

}  // namespace
}  // namespace flarerig
