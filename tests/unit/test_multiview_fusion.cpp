// Ghost-free GT by multi-view fusion (issue #15 part 4) on sim sequences with known ghosts, a decentred
// optical centre and a ghost-free truth: the ghosts go, the rest of the frame stays; hard cases; bad input.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include <unistd.h>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "daemon/analysis/multiview_fusion.h"
#include "daemon/analysis/robust_stack.h"
#include "daemon/catalog/fused_ground_truth.h"
#include "drivers/core/image_io.h"
#include "mocks/sim/multiview_sequence.h"

namespace flarerig {
namespace {

std::vector<FusionView> as_views(const sim::SimSequence& s) {
  std::vector<FusionView> out;
  for (size_t i = 0; i < s.views.size(); ++i) out.push_back({"view " + std::to_string(i), s.views[i], s.settings});
  return out;
}

struct FusionRun {
  sim::SimSequence sequence;
  MultiviewFusion fusion;
  sim::FusionScore score;
};

// The default sequence, rendered once for the tests that share it (rendering is most of their time).
const sim::SimSequence& default_sequence() {
  static const sim::SimSequence s = sim::render_sequence({});
  return s;
}

FusionRun run(const sim::SequenceSpec& spec, const MultiviewFusionOptions& options = {}, bool is_default = false) {
  FusionRun r;
  r.sequence = is_default ? default_sequence() : sim::render_sequence(spec);
  auto f = fuse_views(as_views(r.sequence), r.sequence.reference, options);
  EXPECT_TRUE(f.has_value()) << (f ? "" : f.error().describe());
  if (!f) return r;
  r.fusion = *f;
  r.score = sim::score_fusion(r.sequence, r.fusion.fused);
  return r;
}

void expect_registered(const FusionRun& r, double tolerance_px) {
  for (size_t i = 0; i < r.sequence.poses.size(); ++i) {
    // view(x) = scene(x - pose): the view's centre shows the reference's centre - pose.
    const auto& p = r.sequence.poses[i];
    EXPECT_NEAR(r.fusion.views[i].registration.centre_shift.x, -p.dx, tolerance_px) << "view " << i;
    EXPECT_NEAR(r.fusion.views[i].registration.centre_shift.y, -p.dy, tolerance_px) << "view " << i;
  }
}

TEST(FusionSim, MedianOfFiveViewsRemovesTheGhostsAndKeepsTheRest) {
  const FusionRun r = run({}, {}, true);
  ASSERT_FALSE(r.fusion.fused.empty());
  expect_registered(r, 0.05);
  EXPECT_EQ(r.fusion.lens_source, "fitted (point)");
  EXPECT_LT(cv::norm(r.fusion.lens.centre - r.sequence.world.ghost_centre()), 3.0) << r.fusion.lens.centre;
  EXPECT_GE(r.score.psnr_ghost_after, r.score.psnr_ghost_before + 10)
      << r.score.psnr_ghost_before << " -> " << r.score.psnr_ghost_after;
  EXPECT_LT(std::abs(r.score.residual_ghost_energy), 0.05);
  EXPECT_GE(r.score.psnr_outside_after, r.score.psnr_outside_before - 0.5)
      << r.score.psnr_outside_before << " -> " << r.score.psnr_outside_after;
  // Every truth ghost inside the frame is covered by the reference's predicted mask.
  cv::Mat missed = r.sequence.ghost_region & ~r.fusion.reference_mask;
  EXPECT_LT(cv::countNonZero(missed), 0.05 * static_cast<double>(r.score.ghost_pixels));
  EXPECT_LT(static_cast<double>(r.fusion.unsupported_pixels), 0.001 * static_cast<double>(r.fusion.support.total()));
}

TEST(FusionSim, TrimmedMeanAlsoRemovesTheGhosts) {
  MultiviewFusionOptions o;
  o.estimator = FusionEstimator::TrimmedMean;
  const FusionRun r = run({}, o, true);
  EXPECT_GE(r.score.psnr_ghost_after, r.score.psnr_ghost_before + 10);
  EXPECT_LT(std::abs(r.score.residual_ghost_energy), 0.05);
  EXPECT_GE(r.score.psnr_outside_after, r.score.psnr_outside_before - 0.5);
}

// Three views: where a view's ghost is predicted, the mask keeps it out of the median; without masks
// the median of three keeps whatever two views share (ghosts of other sources, a ratio's neighbour).
TEST(FusionSim, ThreeViewsWithGhostMasksLeaveLessGhostThanAPlainMedian) {
  sim::SequenceSpec spec;
  spec.views = 3;
  const FusionRun masked = run(spec);
  MultiviewFusionOptions unmasked;
  unmasked.lens = GhostLensModel{};  // a lens with no ghost ratios: nothing is masked
  const FusionRun plain = run(spec, unmasked);
  EXPECT_LT(std::abs(masked.score.residual_ghost_energy), 0.03);
  EXPECT_LT(std::abs(masked.score.residual_ghost_energy), 0.5 * std::abs(plain.score.residual_ghost_energy))
      << "masked " << masked.score.residual_ghost_energy << ", plain " << plain.score.residual_ghost_energy;
  EXPECT_GE(masked.score.psnr_ghost_after, plain.score.psnr_ghost_after);
  EXPECT_GE(masked.score.psnr_outside_after, masked.score.psnr_outside_before - 0.5);
}

TEST(FusionSim, KeepingTheReferenceOutsideItsGhostsLeavesItUntouched) {
  MultiviewFusionOptions o;
  o.fuse_everywhere = false;
  const FusionRun r = run({}, o, true);
  const cv::Mat& ref = r.sequence.views[static_cast<size_t>(r.sequence.reference)];
  cv::Mat diff;
  cv::absdiff(ref, r.fusion.fused, diff);
  cv::Mat changed = to_luminance(diff) > 0;
  EXPECT_EQ(cv::countNonZero(changed & ~r.fusion.reference_mask), 0);
  EXPECT_GT(cv::countNonZero(changed & r.fusion.reference_mask), 0);
  EXPECT_GE(r.score.psnr_ghost_after, r.score.psnr_ghost_before + 10);
}

// A camera-fixed ghost (k = 0: on the centre in every view's own coordinates) large enough that its
// masks, registered into the reference, overlap at the centre: that pixel is fused from no view, keeps
// the reference and has support 0.
TEST(FusionSim, PixelsMaskedInEveryViewKeepTheReferenceWithSupportZero) {
  const sim::SimSequence& s = default_sequence();
  MultiviewFusionOptions o;
  o.lens = GhostLensModel{s.world.ghost_centre(), {{0.0, 150.0}}};
  o.unsupported_from_plain_stack = false;
  auto f = fuse_views(as_views(s), s.reference, o);
  ASSERT_TRUE(f) << f.error().describe();
  const cv::Point c(static_cast<int>(s.world.ghost_centre().x), static_cast<int>(s.world.ghost_centre().y));
  EXPECT_EQ(f->support.at<unsigned char>(c), 0);
  EXPECT_EQ(f->fused.at<cv::Vec3f>(c), s.views[static_cast<size_t>(s.reference)].at<cv::Vec3f>(c));
  const double disc = CV_PI * (1.3 * 150 + 4) * (1.3 * 150 + 4);
  EXPECT_GT(static_cast<double>(f->unsupported_pixels), 0.2 * disc);
  EXPECT_LT(static_cast<double>(f->unsupported_pixels), disc);
  // Pixels with support keep none of the masked views: outside every mask support is the view count there.
  EXPECT_EQ(f->support.at<unsigned char>(10 + 0, s.views[0].cols / 2),
            3);  // row 10: views 0 and 1 (camera 18 and 9 px up) do not see it
}

// Hard cases: clipped sources stay clipped, a ghost cut by the frame edge goes too, a noisy view does not
// spoil the fusion, a night frame with SNR < 5.
TEST(FusionSim, SaturatedSourcesAndGhostsAtTheFrameEdge) {
  sim::SequenceSpec spec;
  spec.seed = 9;
  const FusionRun r = run(spec);
  const cv::Mat& ref = r.sequence.views[static_cast<size_t>(r.sequence.reference)];
  const cv::Mat clipped = to_luminance(ref) >= 0.999;
  ASSERT_GT(cv::countNonZero(clipped), 0) << "the sequence must have a clipped source";
  double fused_min = 0;
  cv::minMaxLoc(to_luminance(r.fusion.fused), &fused_min, nullptr, nullptr, nullptr, clipped);
  EXPECT_GT(fused_min, 0.95);
  int at_edge = 0;
  for (const auto& g : r.sequence.reference_ghosts) {
    const double rr = g.radius_px;
    const bool cut = (g.at.x - rr < 0 || g.at.y - rr < 0 || g.at.x + rr > ref.cols - 1 || g.at.y + rr > ref.rows - 1) &&
                     g.at.x > 0 && g.at.y > 0 && g.at.x < ref.cols - 1 && g.at.y < ref.rows - 1;
    if (!cut || g.radiance < 0.005) continue;
    ++at_edge;
    cv::Mat disc = cv::Mat::zeros(ref.size(), CV_8U);
    cv::circle(disc, cv::Point(static_cast<int>(g.at.x), static_cast<int>(g.at.y)), static_cast<int>(rr),
               cv::Scalar(255), cv::FILLED);
    // The model predicts it though it is cut by the edge: the reference's mask covers its in-frame disc.
    const cv::Mat in_frame = disc & cv::Mat(ref.size(), CV_8U, cv::Scalar(255));
    EXPECT_GE(cv::countNonZero(in_frame & r.fusion.reference_mask), 0.9 * cv::countNonZero(in_frame))
        << "ghost at " << g.at << " k " << g.k;
    const cv::Mat t = to_luminance(r.sequence.truth), before = to_luminance(ref) - t,
                  after = to_luminance(r.fusion.fused) - t;
    EXPECT_LT(cv::mean(after, in_frame)[0], 0.35 * cv::mean(before, in_frame)[0])
        << "ghost at " << g.at << " k " << g.k;
    std::printf("edge ghost at (%.0f, %.0f) k %.2f: excess before %.5f, after %.5f, mean support %.2f\n", g.at.x,
                g.at.y, g.k, cv::mean(before, in_frame)[0], cv::mean(after, in_frame)[0],
                cv::mean(r.fusion.support, in_frame)[0]);
  }
  EXPECT_GT(at_edge, 0) << "seed 9 must put a visible ghost across the frame edge";
}

TEST(FusionSim, ANoisyViewDoesNotSpoilTheFusion) {
  sim::SequenceSpec spec;
  spec.noisy_view = 1;
  spec.noisy_view_scale = 6;
  const FusionRun r = run(spec);
  EXPECT_GE(r.score.psnr_ghost_after, r.score.psnr_ghost_before + 8);
  EXPECT_GE(r.score.psnr_outside_after, r.score.psnr_outside_before - 0.5);
}

TEST(FusionSim, NightFramesWithLowSnr) {
  sim::SequenceSpec spec;
  spec.brightness = 0.08;
  const FusionRun r = run(spec);
  expect_registered(r, 0.2);
  EXPECT_GE(r.score.psnr_ghost_after, r.score.psnr_ghost_before + 6);
  EXPECT_GE(r.score.psnr_outside_after, r.score.psnr_outside_before - 0.5);
}

sim::SequenceSpec small_spec() {
  sim::SequenceSpec spec;
  spec.size = {512, 384};
  spec.views = 3;
  spec.step_px = 30;
  return spec;
}

TEST(FusionErrors, FewerThanThreeViews) {
  const sim::SimSequence s = sim::render_sequence(small_spec());
  auto views = as_views(s);
  views.pop_back();
  auto f = fuse_views(views, 0);
  ASSERT_FALSE(f);
  EXPECT_EQ(f.error().code, ErrorCode::BadInput);
  EXPECT_NE(f.error().message.find("at least 3 views"), std::string::npos) << f.error().message;
}

TEST(FusionErrors, ExposureSettingsThatChangedNameTheView) {
  const sim::SimSequence s = sim::render_sequence(small_spec());
  auto views = as_views(s);
  views[2].settings->shutter_s = 0.5;
  auto f = fuse_views(views, s.reference);
  ASSERT_FALSE(f);
  EXPECT_NE(f.error().message.find("view 2"), std::string::npos) << f.error().message;
  EXPECT_NE(f.error().message.find("exposure settings"), std::string::npos) << f.error().message;
}

TEST(FusionErrors, AViewOfAnotherSceneFailsRegistrationByName) {
  sim::SimSequence s = sim::render_sequence(small_spec());
  sim::SequenceSpec other = small_spec();
  other.seed = 77;
  auto views = as_views(s);
  views[0].linear = sim::render_sequence(other).views[0];
  views[0].name = "elsewhere.tiff";
  auto f = fuse_views(views, s.reference);
  ASSERT_FALSE(f);
  EXPECT_NE(f.error().message.find("elsewhere.tiff"), std::string::npos) << f.error().message;
  EXPECT_NE(f.error().message.find("registered"), std::string::npos) << f.error().message;
}

TEST(FusionErrors, NoLightSourceInTheReference) {
  // Black frames (the detector calls the top of any textured frame a source, light_sources.h).
  const cv::Mat texture = cv::Mat::zeros(384, 512, CV_32FC1);
  std::vector<FusionView> views;
  for (int i = 0; i < 3; ++i) views.push_back({"dark " + std::to_string(i), texture.clone(), std::nullopt});
  auto f = fuse_views(views, 1);
  ASSERT_FALSE(f);
  EXPECT_EQ(f.error().code, ErrorCode::BadInput);
  EXPECT_NE(f.error().message.find("no light source"), std::string::npos) << f.error().message;
  EXPECT_NE(f.error().message.find("dark 1"), std::string::npos) << f.error().message;
}

// The catalogue side (until the multi-view schema lands): views by path under a dataset root, the fused
// view, its support and a report naming the views' captures written durably, never over an earlier one.
TEST(FusedGroundTruth, WritesTheFusedViewSupportAndReportUnderTheRoot) {
  const auto root = std::filesystem::temp_directory_path() / ("flarerig_fused_" + std::to_string(getpid()));
  std::filesystem::remove_all(root);
  std::filesystem::create_directories(root / "views");
  const sim::SimSequence s = sim::render_sequence(small_spec());
  FusedGroundTruthRequest req;
  req.sequence = "seq1";
  req.reference = s.reference;
  for (size_t i = 0; i < s.views.size(); ++i) {
    const auto rel = std::filesystem::path("views") / ("view-" + std::to_string(i) + ".tiff");
    ASSERT_TRUE(write_fused_image(root / rel, s.views[i]));
    req.view_paths.push_back(rel);
    req.capture_ids.push_back(static_cast<RowId>(40 + i));
  }
  auto out = write_fused_ground_truth(root, req);
  ASSERT_TRUE(out) << out.error().describe();
  EXPECT_EQ(out->fused_path, std::filesystem::path("fused/seq1/fused-01.tiff"));
  auto back = load_linear_image(root / out->fused_path);
  ASSERT_TRUE(back);
  EXPECT_EQ(cv::norm(back->linear, out->fusion.fused, cv::NORM_INF), 0.0);  // float TIFF: exact
  const cv::Mat support = cv::imread((root / out->support_path).string(), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(support.type(), CV_8UC1);
  EXPECT_EQ(cv::norm(support, out->fusion.support, cv::NORM_INF), 0.0);
  std::ifstream report(root / out->report_path);
  const auto j = nlohmann::json::parse(report);
  EXPECT_EQ(j["view_files"][2]["capture_id"], 42);
  EXPECT_EQ(j["view_files"][0]["path"], "views/view-0.tiff");
  auto again = write_fused_ground_truth(root, req);
  ASSERT_FALSE(again);
  EXPECT_NE(again.error().message.find("never replaced"), std::string::npos) << again.error().message;
  req.sequence = "../escape";
  EXPECT_FALSE(write_fused_ground_truth(root, req));
  std::filesystem::remove_all(root);
}

TEST(RobustStack, MedianAndTrimmedMeanIgnoreTheOutlierAndCountSupport) {
  std::vector<cv::Mat> images, usable;
  const float values[] = {1, 2, 3, 4, 100};
  for (float v : values)
    images.push_back(cv::Mat(2, 2, CV_32FC1, cv::Scalar(v))), usable.push_back(cv::Mat(2, 2, CV_8U, cv::Scalar(255)));
  usable[4].at<unsigned char>(0, 0) = 0;  // the outlier is masked at (0, 0)
  const cv::Mat fallback(2, 2, CV_32FC1, cv::Scalar(-1));
  const RobustStack median = robust_stack(images, usable, fallback);
  EXPECT_FLOAT_EQ(median.estimate.at<float>(0, 0), 2.5f);  // 1 2 3 4
  EXPECT_FLOAT_EQ(median.estimate.at<float>(1, 1), 3.0f);  // 1 2 3 4 100
  EXPECT_EQ(median.support.at<unsigned char>(0, 0), 4);
  EXPECT_EQ(median.support.at<unsigned char>(1, 1), 5);
  const RobustStack trimmed = robust_stack(images, usable, fallback, {true, 0.2});
  EXPECT_FLOAT_EQ(trimmed.estimate.at<float>(1, 1), 3.0f);  // 2 3 4
  for (auto& u : usable) u.at<unsigned char>(1, 0) = 0;
  const RobustStack none = robust_stack(images, usable, fallback);
  EXPECT_FLOAT_EQ(none.estimate.at<float>(1, 0), -1.0f);
  EXPECT_EQ(none.support.at<unsigned char>(1, 0), 0);
}

}  // namespace
}  // namespace flarerig
