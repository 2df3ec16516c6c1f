// The sim's field-dependent lens (#19): d = 0 is today's one PSF exactly; d > 0 moves the footprint by
// d tan(theta) across the glass (the PSF changes, its registration does not move it); cos^4 and the cat's
// eye at the field's edge; lens specs.
#include <cmath>

#include <gtest/gtest.h>

#include "daemon/analysis/psf_field_curve.h"
#include "daemon/optics/field_psf.h"
#include "daemon/optics/renderer.h"
#include "mocks/sim/sim_camera.h"

namespace flarerig::sim {
namespace {

double l1(const cv::Mat& a, const cv::Mat& b) { return cv::norm(a, b, cv::NORM_L1); }

TEST(FieldPsf, OnTheStopEveryPositionGetsTheShiftInvariantPsfExactly) {
  const optics::LensState oil = *optics::lens_preset("oil", 5);
  ASSERT_FALSE(oil.glass.field_dependent());
  const optics::PsfSet one = optics::make_psf_set(oil, {});
  optics::FieldPsf field(oil, {});
  for (cv::Point2d p : {cv::Point2d(10, 10), cv::Point2d(1000, 600), cv::Point2d(512, 341)}) {
    const optics::PsfSet& here = field.at_pixel(p, {1024, 683});
    for (int b = 0; b < 3; ++b) EXPECT_EQ(l1(here.band[b], one.band[b]), 0.0);
    EXPECT_EQ(here.throughput, 1.0);
  }
  // lens_from_spec without options is the preset.
  const optics::LensState spec = *optics::lens_from_spec("dust", 3), preset = *optics::lens_preset("dust", 3);
  ASSERT_EQ(spec.dust.size(), preset.dust.size());
  EXPECT_EQ(spec.dust[0].u, preset.dust[0].u);
}

TEST(FieldPsf, AFootprintShiftChangesThePsfInProportionToTheShift) {
  optics::GlassGeometry g;
  g.distance_mm = 15;
  const optics::LensState oil = *optics::lens_preset("oil", 5, g);
  optics::FieldPsf field(oil, {});
  const optics::PsfSet axis = field.at_shift({0, 0});
  double last = 0;
  for (double s : {0.05, 0.2, 0.6, 1.5}) {
    const optics::PsfSet moved = field.at_shift({s, 0});
    const double change = l1(moved.band[1], axis.band[1]);
    EXPECT_GT(change, last) << "shift " << s;
    last = change;
    // Registered: the core does not move with the footprint (the camera did not move).
    cv::Point peak_a, peak_b;
    cv::minMaxLoc(axis.band[1], nullptr, nullptr, nullptr, &peak_a);
    cv::minMaxLoc(moved.band[1], nullptr, nullptr, nullptr, &peak_b);
    EXPECT_LE(cv::norm(peak_a - peak_b), 1.0);
    EXPECT_NEAR(cv::sum(moved.band[1])[0], 1.0, 1e-4);
  }
  // The same shift twice is the same PSF; a clean glass at d > 0 stays the clean PSF anywhere.
  EXPECT_EQ(l1(field.at_shift({0.3, 0.1}).band[0], field.at_shift({0.3, 0.1}).band[0]), 0.0);
  const optics::LensState clean = *optics::lens_preset("clean", 1, g);
  optics::FieldPsf cf(clean, {});
  EXPECT_LT(l1(cf.at_shift({0.8, 0.3}).band[1], optics::make_psf_set(*optics::lens_preset("clean", 1), {}).band[1]),
            1e-5);
}

TEST(FieldPsf, FieldAngleGeometryCos4AndTheCatsEye) {
  const optics::FieldOptics optics;
  const cv::Size frame(1024, 683);
  const cv::Point2d t = field_tangent({1023, 341}, frame, optics);
  EXPECT_NEAR(t.x, 511.5 * 36.0 / 1024 / 35.0, 1e-12);
  EXPECT_NEAR(t.y, 0.0, 1e-12);  // row 341 is the middle of 683 rows
  optics::GlassGeometry g;
  g.distance_mm = 20;
  g.radius_mm = 6;  // a small window: the footprint leaves it at the field's edge
  const optics::LensState oil = *optics::lens_preset("oil", 5, g);
  const cv::Point2d s = footprint_shift(oil, t);
  EXPECT_NEAR(s.x, 20 * t.x / (35.0 / 16), 1e-12);
  EXPECT_NEAR(optics::footprint_inside_glass(oil, {0, 0}), 1.0, 1e-12);
  const double e = g.radius_mm / g.footprint_radius_mm;
  EXPECT_NEAR(optics::footprint_inside_glass(oil, {e - 1, 0}), 1.0, 1e-9);
  EXPECT_NEAR(optics::footprint_inside_glass(oil, {e + 1, 0}), 0.0, 1e-9);
  const double mid = optics::footprint_inside_glass(oil, {e, 0});
  EXPECT_GT(mid, 0.3);
  EXPECT_LT(mid, 0.55);
  optics::FieldPsf field(oil, {});
  // 298 px from the centre the footprint is shifted by e radii: about half of it is past the rim.
  const cv::Point2d te = field_tangent({511.5 + 298, 341}, frame, optics);
  const optics::PsfSet edge = field.at_angle(te), axis = field.at_angle({0, 0});
  EXPECT_NEAR(axis.throughput, 1.0, 1e-12);
  const double c4 = std::pow(1 + te.x * te.x + te.y * te.y, -2);
  EXPECT_NEAR(edge.throughput, c4 * optics::footprint_inside_glass(oil, footprint_shift(oil, te)), 1e-9);
  EXPECT_LT(edge.throughput, 0.8 * c4) << "the cat's eye cuts the corner footprint";
  // The cut footprint is a smaller aperture: a wider core.
  EXPECT_LT(edge.band[1].at<float>(128, 128), axis.band[1].at<float>(128, 128));
  // At the frame's edge the footprint is past the rim: no light, no NaN.
  const optics::PsfSet gone = field.at_angle(t);
  EXPECT_EQ(gone.throughput, 0.0);
  EXPECT_EQ(cv::countNonZero(gone.band[1]), 0);
}

// The sim and the analysis share one geometry: two sources r px apart get footprints d r pitch / f mm
// apart, wherever they are in the frame (measured from the reference, not the optical centre), and they
// part (one diameter D = f / N, 2 footprint radii, 128 pupil samples) at the r0 from which the field fit
// computes d = D f / (r0 pitch).
TEST(FieldPsf, TheSimsFootprintGeometryIsTheFieldFitsGeometry) {
  const optics::FieldOptics optics;
  const cv::Size frame(1024, 683);
  const double d = 18, f = optics.focal_length_mm, n = 8, pitch = optics.pixel_pitch_mm(frame.width);
  optics::GlassGeometry g;
  g.distance_mm = d;
  const optics::LensState oil = *optics::lens_preset("oil", 5, g);
  EXPECT_NEAR(2 * oil.glass.footprint_radius_mm, f / n, 1e-12) << "the sim's beam footprint is the f/8 entrance pupil";
  const double r0 = (f / n) * f / (d * pitch);
  for (cv::Point2d from : {cv::Point2d(511.5, 341), cv::Point2d(300, 200), cv::Point2d(700.3, 500.8)})
    for (cv::Point2d dir : {cv::Point2d(1, 0), cv::Point2d(-0.8, 0.6)}) {
      const cv::Point2d a = footprint_shift(oil, field_tangent(from, frame, optics));
      const cv::Point2d b = footprint_shift(oil, field_tangent(from + dir * r0, frame, optics));
      EXPECT_NEAR(cv::norm(b - a), 2.0, 1e-9) << "footprint radii apart at r0";
      EXPECT_NEAR(cv::norm(b - a) * optics::PupilGrid{}.size / (2 * optics::PupilGrid{}.oversampling), 128.0, 1e-6)
          << "pupil samples (64 per radius)";
    }
  // The analysis, given a curve whose footprints part at that r0, reports the sim's d.
  std::vector<std::pair<double, double>> curve;
  for (double r = 25; r <= 430; r += 27) curve.emplace_back(r, 0.93 + 0.05 * field_similarity_shape(r / r0));
  flarerig::FieldFitOptions o;
  o.focal_length_mm = f;
  o.f_number = n;
  o.pixel_pitch_mm = pitch;
  const flarerig::FieldFit fit = flarerig::fit_field_similarity(curve, frame.width, o);
  ASSERT_TRUE(fit.fitted_d_mm);
  EXPECT_NEAR(*fit.fitted_d_mm, d, 0.01 * d);
  // Its shift per degree is the sim's footprint shift per degree, in pupil samples.
  const double per_deg = cv::norm(footprint_shift(oil, {std::tan(CV_PI / 180), 0})) * 64;
  EXPECT_NEAR(*fit.shift_px_per_deg, per_deg, 0.01 * per_deg);
}

TEST(FieldPsf, LensSpecsAndTheSimCamera) {
  auto l = optics::lens_from_spec("oil:d=12:glass=20", 5);
  ASSERT_TRUE(l) << l.error().message;
  EXPECT_EQ(l->glass.distance_mm, 12);
  EXPECT_EQ(l->glass.radius_mm, 20);
  EXPECT_EQ(l->name, "oil:d=12:glass=20");
  // Dust covers the whole glass at the aperture's density.
  auto dusty = *optics::lens_from_spec("dust:d=12:glass=20", 5);
  const double e = 20 / (35.0 / 16);
  EXPECT_NEAR(static_cast<double>(dusty.dust.size()), 40 * e * e, 1);
  for (const char* bad : {"oil:d=", "oil:x=3", "oil:d=-1", "oil:glass=1", "butter:d=3"})
    EXPECT_FALSE(optics::lens_from_spec(bad, 1)) << bad;
  // The sim camera renders a field-dependent lens per source: two sources far apart get different PSFs.
  auto world = std::make_shared<optics::SimWorld>();
  world->background = cv::Mat::zeros(683, 1024, CV_32FC3);
  world->lens = *l;
  world->sources = {{200.2, 200.3, 1.0, cv::Vec3d(1e3, 1e3, 1e3)}, {800.4, 480.1, 1.0, cv::Vec3d(1e3, 1e3, 1e3)}};
  SimCamera cam(world, {});
  ASSERT_TRUE(cam.open());
  optics::FieldPsf& f = cam.current_field_psf();
  const optics::PsfSet& a = f.at_pixel({200.2, 200.3}, {1024, 683});
  const optics::PsfSet& b = f.at_pixel({800.4, 480.1}, {1024, 683});
  EXPECT_GT(l1(a.band[1], b.band[1]), 0.05);
  auto frame = cam.capture(std::filesystem::temp_directory_path() / "flarerig-field-psf-test.png");
  ASSERT_TRUE(frame) << frame.error().message;
  std::filesystem::remove(std::filesystem::temp_directory_path() / "flarerig-field-psf-test.png");
}

}  // namespace
}  // namespace flarerig::sim
