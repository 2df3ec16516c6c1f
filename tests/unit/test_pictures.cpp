// The pictures a person reads: the check-static overlay shows every tile with its own shift (used /
// rejected / no peak) without changing the check's numbers.
#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "daemon/analysis/overlay.h"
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
  int used = 0;
  for (const auto& t : r->tiles) {
    EXPECT_GT(t.rect.area(), 0);
    if (t.verdict != TileVerdict::Used) continue;
    ++used;
    EXPECT_LT(std::hypot(t.shift.x - r->dx, t.shift.y - r->dy), 0.2) << "a used tile agrees with the fitted motion";
  }
  EXPECT_EQ(used, r->tiles_used) << "tiles_used counts exactly the tiles marked Used";
  const cv::Mat overlay = render_static_overlay(p.gt, p.flare, *r);
  ASSERT_EQ(overlay.size(), p.gt.size());
  cv::Mat green;
  cv::inRange(overlay, cv::Scalar(80, 230, 80), cv::Scalar(80, 230, 80), green);
  EXPECT_GT(cv::countNonZero(green), 100) << "used tiles and their arrows are drawn";
}

}  // namespace
}  // namespace flarerig
