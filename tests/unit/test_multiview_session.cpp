// Multi-view sequences on the engine (issue #15 part 2): the sim slider moves the camera and the views
// see the parallax; the operator's confirm between views; a blurred take kept and shot again; a view
// without a light source kept with its message; plans refused with their reason.
#include <algorithm>
#include <cmath>
#include <filesystem>

#include <unistd.h>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "daemon/analysis/sharpness.h"
#include "mocks/sim/sim_camera.h"
#include "tests/unit/engine_rig.h"

namespace flarerig {
namespace {

namespace fs = std::filesystem;

struct TempRoot {
  fs::path path = fs::temp_directory_path() / ("flarerig-mv-" + std::to_string(::getpid()) + "-" +
                                               ::testing::UnitTest::GetInstance()->current_test_info()->name());
  TempRoot() { fs::remove_all(path); }
  ~TempRoot() { fs::remove_all(path); }
};

MultiviewPlan plan(int views, const std::string& slider, double step_mm = 40) {
  MultiviewPlan p;
  p.operator_name = "ana";
  p.views = views;
  p.slider = slider;
  p.step_mm = step_mm;
  return p;
}

std::vector<cv::Point2d> sources_of_view(EngineRig& r, int view_idx) {
  auto st = r.catalog().db().prepare(
      "SELECT l.x_px, l.y_px FROM light_source l JOIN view_capture v ON v.capture_id = l.capture_id WHERE v.view_idx = "
      "?1 AND v.accepted = 1");
  st->bind(1, view_idx);
  std::vector<cv::Point2d> out;
  while (*st->step()) out.push_back({st->column_double(0), st->column_double(1)});
  return out;
}

TEST(MultiviewSession, SimSliderRunsEveryViewAndTheViewsSeeTheParallax) {
  TempRoot root;
  EngineRig r(root.path, "");
  ASSERT_TRUE(r.multiview(plan(4, "sim")));
  EXPECT_EQ(r.prompt_kind(), "position");
  const auto prompts = r.run_to_end();
  EXPECT_EQ(prompts, std::vector<std::string>{"position"}) << "the slider moves the camera: one confirm, at the start";
  EXPECT_EQ(r.state(), EngineState::Done);
  EXPECT_EQ(r.count("SELECT count(*) FROM capture WHERE kind = 'view' AND status = 'ok'"), 4);
  EXPECT_EQ(r.count("SELECT count(*) FROM view_capture WHERE accepted = 1 AND slider_mm = view_idx * 40.0"), 4);
  EXPECT_EQ(r.count("SELECT count(*) FROM ghost_analysis g JOIN view_capture v ON v.capture_id = g.capture_id WHERE "
                    "g.mode = 'image'"),
            4);
  EXPECT_EQ(r.count("SELECT count(*) FROM view_sequence s JOIN view_capture v ON v.capture_id = s.reference_capture_id "
                    "WHERE v.view_idx = 0"),
            1);
  EXPECT_EQ(r.count("SELECT count(*) FROM session WHERE status = 'done'"), 1);
  // The near lamps (6 m) move by f t / Z = 497.8 px * 0.12 m / 6 m = 9.96 px between view 1 and view 4;
  // the skyline's (300 m) by 0.2 px.
  const auto first = sources_of_view(r, 0), last = sources_of_view(r, 3);
  ASSERT_FALSE(first.empty());
  int near_moved = 0, far_stayed = 0;
  for (const auto& s : last) {
    double best = 1e9, dx = 0;
    for (const auto& f : first)
      if (std::abs(f.y - s.y) < 1.5 && std::abs(s.x - f.x) < 20 && std::abs(s.x - f.x) < best)
        best = std::abs(s.x - f.x), dx = s.x - f.x;
    if (best > 1e8) continue;
    near_moved += std::abs(dx + 9.96) < 1.0 ? 1 : 0;
    far_stayed += std::abs(dx + 0.2) < 0.5 ? 1 : 0;
  }
  EXPECT_GE(near_moved, 1) << "a near lamp moved with its facade";
  EXPECT_GE(far_stayed, 1) << "a far lamp stayed with the skyline";
}

TEST(MultiviewSession, TheOperatorIsAskedToMoveBetweenViews) {
  TempRoot root;
  EngineRig r(root.path, "");
  ASSERT_TRUE(r.multiview(plan(3, "", 60)));
  EXPECT_TRUE(r.confirm({}));
  r.drive();
  ASSERT_EQ(r.prompt_kind(), "move");
  EXPECT_NE(r.status()["prompt"]["text"].get<std::string>().find("60 mm"), std::string::npos);
  EXPECT_FALSE(r.retake()) << "nothing to retake before a view was blurred";
  const auto prompts = r.run_to_end();
  EXPECT_EQ(prompts, (std::vector<std::string>{"move", "move"}));
  EXPECT_EQ(r.state(), EngineState::Done);
  EXPECT_EQ(r.count("SELECT count(*) FROM view_capture WHERE accepted = 1 AND slider_mm IS NULL"), 3);
}

TEST(MultiviewSession, ABlurredTakeIsKeptAsRejectedAndTheViewShotAgain) {
  TempRoot root;
  EngineRig r(root.path, "blur@2");  // the second capture (view 2, take 1) shakes
  ASSERT_TRUE(r.multiview(plan(3, "sim")));
  r.run_to_end();
  EXPECT_EQ(r.state(), EngineState::Done);
  EXPECT_EQ(r.count("SELECT count(*) FROM view_capture WHERE view_idx = 1 AND take = 0 AND accepted = 0"), 1);
  EXPECT_EQ(r.count("SELECT count(*) FROM view_capture WHERE view_idx = 1 AND take = 1 AND accepted = 1"), 1);
  EXPECT_EQ(r.count("SELECT count(*) FROM capture WHERE kind = 'view' AND status = 'rejected'"), 1);
  EXPECT_EQ(r.count("SELECT count(*) FROM event WHERE kind = 'view_blurred'"), 1);
  EXPECT_EQ(r.count("SELECT count(*) FROM view_capture WHERE accepted = 1"), 3);
}

TEST(MultiviewSession, AViewBlurredEveryTimeAsksTheOperator) {
  TempRoot root;
  EngineRig r(root.path, "blur@2,blur@3,blur@4");
  auto p = plan(3, "sim");
  p.max_takes = 3;
  ASSERT_TRUE(r.multiview(p));
  ASSERT_TRUE(r.confirm({}));
  r.drive();
  ASSERT_EQ(r.prompt_kind(), "blurred");
  EXPECT_TRUE(r.skip()) << "the operator gives up on view 2";
  r.run_to_end();
  EXPECT_EQ(r.state(), EngineState::Done);
  EXPECT_EQ(r.count("SELECT count(*) FROM view_capture WHERE view_idx = 1 AND accepted = 0"), 3);
  EXPECT_EQ(r.count("SELECT count(*) FROM view_capture WHERE accepted = 1"), 2);
}

TEST(MultiviewSession, AViewWithoutALightSourceIsKeptWithAMessage) {
  TempRoot root;
  EngineRig r(root.path, "");
  auto& cam = dynamic_cast<sim::SimCamera&>(*r.rig().camera);
  cam.world().sources.clear();  // and a dark scene: lit windows would be found as light sources
  cam.world().background.setTo(cv::Scalar::all(0));
  ASSERT_TRUE(r.multiview(plan(3, "")));
  r.run_to_end();
  EXPECT_EQ(r.state(), EngineState::Done);
  EXPECT_EQ(r.count("SELECT count(*) FROM view_capture WHERE accepted = 1"), 3);
  EXPECT_EQ(r.count("SELECT count(*) FROM ghost_analysis WHERE light_sources = 0"), 3);
  const auto last = r.status()["last_view"];
  EXPECT_NE(last.value("message", "").find("no light source"), std::string::npos) << last.dump();
}

TEST(MultiviewSession, PlansAreRefusedWithTheirReason) {
  nlohmann::json j = {{"operator", "ana"}, {"views", 2}};
  auto two = multiview_plan_from_json(j);
  ASSERT_FALSE(two);
  EXPECT_NE(two.error().message.find("at least 3 views"), std::string::npos);
  j["views"] = 5;
  j["slider"] = "usb:1:2";
  EXPECT_FALSE(multiview_plan_from_json(j));
  j["slider"] = "grbl:";
  EXPECT_FALSE(multiview_plan_from_json(j));
  j["slider"] = "sim";
  j["step_mm"] = -3;
  EXPECT_FALSE(multiview_plan_from_json(j));
  j["step_mm"] = 30;
  auto ok = multiview_plan_from_json(j);
  ASSERT_TRUE(ok);
  EXPECT_EQ(multiview_plan_from_json(multiview_plan_to_json(*ok))->step_mm, 30.0);
}

TEST(MultiviewSession, SharpnessFallsWithBlur) {
  cv::Mat img(384, 512, CV_32FC3);
  cv::randu(img, 0.0, 1.0);
  cv::GaussianBlur(img, img, cv::Size(), 1.0);
  cv::Mat blurred;
  cv::GaussianBlur(img, blurred, cv::Size(), 2.5);
  EXPECT_LT(laplacian_sharpness(blurred), 0.3 * laplacian_sharpness(img));
  EXPECT_EQ(laplacian_sharpness(cv::Mat(10, 10, CV_32F, cv::Scalar(0))), 0.0);
}

}  // namespace
}  // namespace flarerig
