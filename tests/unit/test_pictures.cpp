// The pictures a person reads: the check-static overlay shows every tile with its own shift (used /
// rejected / no peak) without changing the check's numbers; the PSF heatmap's colours are data-scaled.
#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "daemon/analysis/overlay.h"
#include "daemon/analysis/psf_heatmap.h"
#include "daemon/analysis/static_check.h"
#include "mocks/sim/sim_pair.h"

namespace flarerig {
namespace {

TEST(StaticCheckTiles, EveryTileHasItsShiftAndVerdictAndTheCountsAgree) {
  sim::SimPairSpec s;
  s.pose = {0.3, -0.2, 0};
  s.moving_object = true;  // tiles on the object disagree with the camera motion
  auto p = sim::render_pair(s);
  auto r = check_static(p.gt, p.flare);
  ASSERT_TRUE(r) << r.error().message;
  ASSERT_FALSE(r->tiles.empty());
  int used = 0, agree = 0, outliers = 0;
  for (const auto& t : r->tiles) {
    EXPECT_GT(t.rect.area(), 0);
    outliers += t.verdict == TileVerdict::Outlier;
    if (t.verdict != TileVerdict::Used) continue;
    ++used;
    // A block's own shift is one Gauss-Newton step from the fit over its own pixels only: a dim block's is
    // noisy; most agree to a fifth of a pixel.
    agree += std::hypot(t.shift.x - r->dx, t.shift.y - r->dy) < 0.2;
  }
  EXPECT_EQ(used, r->tiles_used) << "tiles_used counts exactly the blocks marked Used";
  EXPECT_GE(agree, used * 9 / 10) << agree << " of " << used << " used blocks agree with the fitted motion";
  const cv::Mat overlay = render_static_overlay(p.gt, p.flare, *r);
  ASSERT_EQ(overlay.size(), p.gt.size());
  cv::Mat green;
  cv::inRange(overlay, cv::Scalar(50, 190, 50), cv::Scalar(110, 255, 110), green);  // the used-tile green, antialiased
  EXPECT_GT(cv::countNonZero(green), 100) << "used tiles and their arrows are drawn";
}

TEST(PsfHeatmap, ColoursAreScaledToTheScoresNotAFixedBar) {
  // A lens that keeps its PSF: 0.997 and 0.9999 must not land on one colour.
  const std::vector<HeatmapPoint> points = {
      {{400, 60}, 1.0, "reference", true}, {{200, 250}, 0.997, "0.9970", false}, {{600, 250}, 0.9999, "0.9999", false}};
  const HeatmapScale s = heatmap_scale_for(points);
  EXPECT_LT(s.low, 0.997);
  EXPECT_GT(s.high, 0.9999);
  EXPECT_LT(s.high - s.low, 0.01) << "the bar spans the data, not 0.8 .. 1.0";
  const Heatmap m = render_similarity_heatmap(points, {800, 400});
  auto cell = [&](double x, double y) {
    return m.image.at<cv::Vec3b>(m.plot.y + static_cast<int>(y * m.zoom), m.plot.x + static_cast<int>(x * m.zoom));
  };
  const cv::Vec3b low = cell(150, 350), high = cell(650, 350);
  EXPECT_GT(cv::norm(cv::Vec3d(low) - cv::Vec3d(high)), 150) << "low " << low << " high " << high;
  EXPECT_GT(high[1], 150) << "the highest score takes the light end of viridis";
  EXPECT_LT(low[1] + low[2], 120) << "the lowest the dark end";
}

}  // namespace
}  // namespace flarerig
