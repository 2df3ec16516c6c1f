// Reduced decodes (drivers/core/image_io) and the static check on frames decoded at a reduced size.
#include <cmath>
#include <filesystem>
#include <unistd.h>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "daemon/analysis/static_check_input.h"
#include "drivers/core/image_io.h"
#include "mocks/sim/sim_pair.h"

namespace flarerig {
namespace {

class ReducedDecode : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() / ("flarerig-reduced-" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  // A 8-bit sRGB image with a bright square on the left half, so the block means are checkable.
  std::filesystem::path write(const std::string& name, cv::Size size) {
    cv::Mat img(size, CV_8UC3, cv::Scalar(40, 80, 120));
    img(cv::Rect(0, 0, size.width / 2, size.height)).setTo(cv::Scalar(250, 250, 250));
    const auto path = dir_ / name;
    EXPECT_TRUE(cv::imwrite(path.string(), img, {cv::IMWRITE_JPEG_QUALITY, 100}));
    return path;
  }
  std::filesystem::path dir_;
};

TEST_F(ReducedDecode, JpegAtHalfAndQuarterSize) {
  const auto path = write("frame.jpg", {640, 480});
  auto full = load_linear_image(path);
  ASSERT_TRUE(full);
  for (int reduce : {2, 4}) {
    auto r = load_linear_image(path, DecodeOptions{reduce, true});
    ASSERT_TRUE(r) << r.error().message;
    EXPECT_EQ(r->reduce, reduce);
    EXPECT_EQ(r->image.linear.size(), cv::Size(640 / reduce, 480 / reduce));
    EXPECT_EQ(r->image.linear.channels(), 1);
    // The same light as the full decode's luminance, block by block (JPEG's luma is not Rec. 709 luminance
    // of the colour: a few percent on the coloured half).
    cv::Mat expect;
    cv::resize(to_luminance(full->linear), expect, r->image.linear.size(), 0, 0, cv::INTER_AREA);
    EXPECT_NEAR(r->image.linear.at<float>(100 / reduce, 60 / reduce), expect.at<float>(100 / reduce, 60 / reduce),
                0.02);
    EXPECT_NEAR(r->image.linear.at<float>(100 / reduce, 500 / reduce), expect.at<float>(100 / reduce, 500 / reduce),
                0.02);
  }
}

TEST_F(ReducedDecode, PngIsDecodedWholeThenBlockAveraged) {
  cv::Mat img(200, 300, CV_16UC1, cv::Scalar(0));
  img(cv::Rect(0, 0, 151, 200)).setTo(65535);  // column 150 is bright: the block of columns 150-151 averages to 1/2
  const auto path = dir_ / "frame.png";
  ASSERT_TRUE(cv::imwrite(path.string(), img));
  auto r = load_linear_image(path, DecodeOptions{2, false});
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ(r->image.linear.size(), cv::Size(150, 100));
  EXPECT_FLOAT_EQ(r->image.linear.at<float>(10, 74), 1.0f);
  EXPECT_FLOAT_EQ(r->image.linear.at<float>(10, 75), 0.5f);
  EXPECT_FLOAT_EQ(r->image.linear.at<float>(10, 76), 0.0f);
}

TEST_F(ReducedDecode, SmallImagesAreNotReducedBelowTheCheckMinimum) {
  const auto path = write("small.jpg", {200, 100});
  auto r = load_linear_image(path, DecodeOptions{4, true});
  ASSERT_TRUE(r);
  EXPECT_EQ(r->reduce, 1);
  EXPECT_EQ(r->image.linear.size(), cv::Size(200, 100));
}

TEST_F(ReducedDecode, BadFactorAndMissingFileAreErrors) {
  const auto path = write("frame.jpg", {640, 480});
  auto bad = load_linear_image(path, DecodeOptions{3, false});
  ASSERT_FALSE(bad);
  EXPECT_EQ(bad.error().code, ErrorCode::BadInput);
  auto missing = load_for_static_check(dir_ / "nope.jpg");
  ASSERT_FALSE(missing);
  EXPECT_EQ(missing.error().code, ErrorCode::NotFound);
}

TEST_F(ReducedDecode, LoadForStaticCheckIsFullResolutionLuminance) {
  const auto path = write("frame.jpg", {640, 480});
  auto r = load_for_static_check(path);
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ(r->linear.size(), cv::Size(640, 480));
  EXPECT_EQ(r->linear.channels(), 1);
  EXPECT_NEAR(r->linear.at<float>(10, 10), 0.955f, 0.02);  // sRGB 250 -> linear 0.956
}

TEST(StaticCheckAtReduction, ReportsFullResolutionPixels) {
  sim::SimPairSpec s;
  s.size = {1024, 1024};
  s.pose = {0.6, -0.4, 0};
  const auto p = sim::render_pair(s);
  cv::Mat gt, fl;
  cv::resize(p.gt, gt, {512, 512}, 0, 0, cv::INTER_AREA);
  cv::resize(p.flare, fl, {512, 512}, 0, 0, cv::INTER_AREA);
  auto r = check_static_at_reduction(gt, fl, 2);
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_NEAR(r->dx, 0.6, 0.1);
  EXPECT_NEAR(r->dy, -0.4, 0.1);
  EXPECT_EQ(r->flare_mask.size(), cv::Size(1024, 1024));
  ASSERT_FALSE(r->tiles.empty());
  for (const auto& t : r->tiles) EXPECT_LE(t.rect.br().x, 1024);
  // The same pair at reduction 1 reports half the shift: the reduction is what scales it.
  auto half = check_static(gt, fl);
  ASSERT_TRUE(half);
  EXPECT_NEAR(r->dx, 2 * half->dx, 1e-9);
  // Moved by 0.72 px in full-resolution pixels: beyond the 0.25 px limit, whatever the decode.
  EXPECT_EQ(r->motion_verdict, StaticVerdict::Moved) << r->reason;
  auto bad = check_static_at_reduction(gt, fl, 0);
  ASSERT_FALSE(bad);
  EXPECT_EQ(bad.error().code, ErrorCode::BadInput);
}

}  // namespace
}  // namespace flarerig
