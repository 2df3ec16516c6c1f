// Calibration plans: what the CLI and the socket accept, what they refuse and why, and that a plan
// survives the catalogue round trip (the daemon resumes a run from the stored plan).
#include <gtest/gtest.h>

#include "daemon/engine/kinds/calibration/calibration_plan.h"

namespace flarerig {
namespace {

TEST(CalibrationPlan, BracketsParseFractionsAndSecondsAscending) {
  auto b = parse_brackets("1/10,1/1000,0.5");
  ASSERT_TRUE(b) << b.error().message;
  ASSERT_EQ(b->size(), 3u);
  EXPECT_DOUBLE_EQ((*b)[0], 0.001);
  EXPECT_DOUBLE_EQ((*b)[1], 0.1);
  EXPECT_DOUBLE_EQ((*b)[2], 0.5);
  for (const char* bad : {"", "fast", "1/0", "-1", "0", "1/100,1/100", "1/10x", "0.1s"})
    EXPECT_FALSE(parse_brackets(bad)) << bad;
}

TEST(CalibrationPlan, GridNeedsTwoPoints) {
  EXPECT_EQ(*parse_grid("7x5"), std::make_pair(7, 5));
  EXPECT_TRUE(parse_grid("2x1"));
  for (const char* bad : {"1x1", "7", "7x", "x5", "0x5", "7x5x2", "101x2"}) EXPECT_FALSE(parse_grid(bad)) << bad;
}

TEST(CalibrationPlan, GridPositionsCoverTheSpanRowByRow) {
  CalibrationPlan p;
  p.grid_x = 3;
  p.grid_y = 2;
  p.origin_x_mm = 10;
  p.origin_y_mm = 5;
  p.span_x_mm = 100;
  p.span_y_mm = 40;
  const auto pts = plan_positions(p);
  ASSERT_EQ(pts.size(), 6u);
  EXPECT_DOUBLE_EQ(pts[0].x_mm, 10);
  EXPECT_DOUBLE_EQ(pts[1].x_mm, 60);
  EXPECT_DOUBLE_EQ(pts[2].x_mm, 110);
  EXPECT_DOUBLE_EQ(pts[3].y_mm, 45);
  p.points = {{1, 2}, {3, 4}};
  EXPECT_EQ(plan_positions(p).size(), 2u);  // an explicit list wins over the grid
}

TEST(CalibrationPlan, JsonRoundTripAndRefusals) {
  CalibrationPlan p;
  p.lens_state = "oil-03";
  p.brackets_s = {0.001, 0.1};
  p.dark = false;
  p.points = {{0, 0}, {20, 10}, {40, 20}};
  p.requested.iso = 400;  // only what was asked: the aperture stays the camera's
  p.locked = ExposureSettings{400, 0.01, 5.6, 35, "daylight"};
  auto back = calibration_plan_from_json(calibration_plan_to_json(p));
  ASSERT_TRUE(back) << back.error().message;
  EXPECT_EQ(back->lens_state, "oil-03");
  EXPECT_EQ(back->points.size(), 3u);
  EXPECT_FALSE(back->dark);
  EXPECT_EQ(frames_per_point(*back), 2);
  EXPECT_EQ(back->requested.iso, 400);
  EXPECT_FALSE(back->requested.aperture_f);
  ASSERT_TRUE(back->locked);
  EXPECT_EQ(back->locked->aperture_f, 5.6);

  auto refused = [&](nlohmann::json j, const std::string& says) {
    auto r = calibration_plan_from_json(j);
    ASSERT_FALSE(r) << j.dump();
    EXPECT_NE(r.error().message.find(says), std::string::npos) << r.error().message;
  };
  const nlohmann::json good = calibration_plan_to_json(p);
  refused(nlohmann::json::array(), "JSON object");
  auto j = good;
  j.erase("lens_state");
  refused(j, "lens_state");
  j = good;
  j["brackets_s"] = nlohmann::json::array();
  refused(j, "bracket");
  j = good;
  j["brackets_s"] = "fast";
  refused(j, "wrong type");
  j = good;
  j["points"] = {{1, 2}};
  refused(j, "at least two");
  j = good;
  j["points"] = {{1}};
  refused(j, "[x_mm, y_mm]");
  j = good;
  j["level"] = 0;
  refused(j, "level");
  j = good;
  j["max_radius"] = 2;
  refused(j, "max_radius");
  EXPECT_DOUBLE_EQ(frames_per_point(*calibration_plan_from_json(good)), 2);
}

TEST(CalibrationPlan, CursorRoundTrip) {
  auto c = calibration_cursor_from_json(calibration_cursor_to_json({3, 2}));
  ASSERT_TRUE(c);
  EXPECT_EQ(c->point, 3);
  EXPECT_EQ(c->slot, 2);
  EXPECT_FALSE(calibration_cursor_from_json({{"point", -1}}));
  EXPECT_FALSE(calibration_cursor_from_json("x"));
}

}  // namespace
}  // namespace flarerig

namespace flarerig {
namespace {

// #16.8: a plan is read exactly: counts are integers, unknown keys are typos, ranges hold, text is plain.
TEST(SessionPlanJson, RefusesWhatWouldBeSilentlyChanged) {
  const nlohmann::json good = {{"operator", "ana"}, {"scenes", 2}};
  ASSERT_TRUE(plan_from_json(good));
  auto refused = [](nlohmann::json j, const std::string& says) {
    auto r = plan_from_json(j);
    ASSERT_FALSE(r) << j.dump();
    EXPECT_NE(r.error().message.find(says), std::string::npos) << r.error().message;
  };
  refused({{"operator", "ana"}, {"scenes", 1.5}}, "'scenes' has the wrong type");
  refused({{"operator", "ana"}, {"shots", 1000.9}}, "'shots' has the wrong type");
  refused({{"operator", "ana"}, {"closing_gt", 1}}, "'closing_gt' has the wrong type");
  refused({{"operator", "ana"}, {"scences", 2}}, "no field 'scences'");
  refused({{"operator", "ana"}, {"max_shift_px", -1}}, "max_shift_px");
  refused({{"operator", "ana"}, {"min_confidence", 5}}, "min_confidence");
  refused({{"operator", std::string("an\0a", 4)}}, "control character");
  refused({{"operator", "ana"}, {"settings", {{"isoo", 400}}}}, "no field 'isoo'");
  auto cal = calibration_plan_from_json({{"lens_state", "oil"}, {"brackets_s", {0.01}}, {"grid_x", 2.5}});
  ASSERT_FALSE(cal);
  EXPECT_NE(cal.error().message.find("grid_x"), std::string::npos);
}

}  // namespace
}  // namespace flarerig
