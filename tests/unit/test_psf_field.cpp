// Similarity against field distance on a field-dependent sim lens (#19): the contamination sits d in front
// of the stop, so the similarity falls with field distance at the rate d predicts, and the fit finds d
// again; d = 0 stays ~1 everywhere; a lens whose centre and corner differ below the threshold is flagged.
#include <cmath>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "daemon/analysis/psf_field.h"
#include "drivers/core/image_io.h"
#include "daemon/optics/field_psf.h"
#include "daemon/optics/renderer.h"
#include "mocks/sim/sim_camera.h"

namespace flarerig {
namespace {

const cv::Size kFrame(1024, 683);
constexpr int kMaxRadius = 60;
const optics::FieldOptics kOptics;  // 35 mm on a 36 mm wide sensor: the sim camera

// A point source at `at` in a kFrame-sized image through the field-dependent lens, bracketed like a
// calibration point (5 exposures 10x apart, clipped, 16-bit), cut to its analysis window.
FieldPoint field_point(optics::FieldPsf& field, cv::Point2d at) {
  const cv::Rect win = field_window(at, kFrame, kMaxRadius);
  optics::SimWorld w;
  w.background = cv::Mat::zeros(win.size(), CV_32FC3);
  w.sources.push_back({at.x - win.x, at.y - win.y, 1.0, cv::Vec3d(1e4, 1e4, 1e4)});
  const optics::SourcePsf psf = [&](cv::Point2d) -> const optics::PsfSet& {
    return field.at_pixel(at, kFrame, kOptics);
  };
  const cv::Mat irr = to_luminance(optics::render_splat(w, field.at_shift({0, 0}), psf, {}));
  FieldPoint p;
  p.expected = at;
  p.offset = win.tl();
  for (int k = 0; k < 5; ++k) {
    const double t = 1e-5 * std::pow(10.0, k);
    cv::Mat v = cv::min(irr * t, 1.0), q, back;
    v.convertTo(q, CV_16U, 65535.0);
    q.convertTo(back, CV_32F, 1.0 / 65535.0);
    p.bracket.push_back({back, t});
  }
  return p;
}

// The reference at the centre, then points at growing distances along two diagonals and the x axis.
std::vector<FieldPoint> radial_field(optics::FieldPsf& field) {
  const cv::Point2d c(511.8, 341.3);
  std::vector<FieldPoint> pts{field_point(field, c)};
  const cv::Point2d dirs[] = {{1, 0}, {-0.8, 0.6}, {0.8, -0.6}};
  int k = 0;
  for (double r = 25; r <= 430; r += 27, ++k) pts.push_back(field_point(field, c + dirs[k % 3] * r));
  return pts;
}

FieldFitOptions sim_optics() {
  FieldFitOptions o;
  o.focal_length_mm = kOptics.focal_length_mm;
  o.f_number = 8;  // the sim camera's default: the footprint diameter 35 / 8 mm
  o.pixel_pitch_mm = kOptics.pixel_pitch_mm(kFrame.width);
  return o;
}

optics::LensState oil_at(double d_mm, std::uint64_t seed = 5) {
  optics::GlassGeometry g;
  g.distance_mm = d_mm;
  return *optics::lens_preset("oil", seed, g);
}

// The similarity falls at the rate d predicts and the fit finds d again: one calibration (16 points, the
// reference at the centre) on each of three draws of the oil film (seeds 1, 2, 3: the first three, not
// chosen), fitted d within 10 % of the true one on average and within 20 % for every draw. The spread is
// the glass's own: over 8 draws x d = 12/18/25 mm the fitted / true d is 1.00 +- 0.08, 19 of 24 within
// 10 % (docs/psf-similarity.md).
void expect_fitted_d(double d) {
  double sum = 0;
  const std::uint64_t seeds[] = {1, 2, 3};
  for (std::uint64_t seed : seeds) {
    optics::FieldPsf field(oil_at(d, seed), {});
    auto r = analyze_psf_field(radial_field(field), kFrame, kMaxRadius, {}, sim_optics());
    ASSERT_TRUE(r) << r.error().message;
    const FieldFit& f = r->fit;
    ASSERT_TRUE(f.declines) << "d = " << d << ": " << f.note;
    ASSERT_TRUE(f.fitted_d_mm) << f.note;
    EXPECT_TRUE(f.fit_on_pairs) << "all 17 x 16 / 2 pairs are scored";
    EXPECT_EQ(f.fit_samples, 136u);
    EXPECT_NEAR(*f.fitted_d_mm, d, 0.2 * d)
        << "seed " << seed << ": knee " << *f.r0_px << " px, floor " << f.floor << ", rms " << f.rms;
    sum += *f.fitted_d_mm;
    // Where the footprints part: D f / (d pitch).
    const double knee = 35.0 / 8 * 35.0 / (d * kOptics.pixel_pitch_mm(kFrame.width));
    EXPECT_TRUE(f.radius_px.has_value()) << "an oil film this far from the stop breaks the similarity inside the frame";
    EXPECT_GT(f.model(0.5 * knee), f.model(knee)) << "the fit declines up to the knee";
    const auto& js = r->report["summary"]["field_similarity"];
    EXPECT_NEAR(js["fitted_d_mm"].get<double>(), *f.fitted_d_mm, 1e-9);
    EXPECT_EQ(js["curve"].size(), 16u);
    EXPECT_EQ(js["fit_samples"].get<size_t>(), 136u);
    EXPECT_GT(js["shift_px_per_deg"].get<double>(), 0);
    std::printf("d %.0f mm, seed %d: fitted %.2f mm, knee %.0f px (predicted %.0f), radius %.0f px, floor %.4f\n", d,
                static_cast<int>(seed), *f.fitted_d_mm, *f.r0_px, knee, *f.radius_px, f.floor);
  }
  EXPECT_NEAR(sum / 3, d, 0.1 * d) << "the mean fitted d of three draws of the film";
}

TEST(PsfField, TheFitFindsDAt12mm) { expect_fitted_d(12); }
TEST(PsfField, TheFitFindsDAt18mm) { expect_fitted_d(18); }
TEST(PsfField, TheFitFindsDAt25mm) { expect_fitted_d(25); }

// The sim camera's footprint follows the locked aperture (f / N across), so a calibration at f/4 or f/16
// fits about the same d as at f/8 (before, the sim kept the f/8 footprint and the fit reported d * 8 / N:
// 36 mm at f/4, 9 mm at f/16). Not as well as at f/8: the similarity's ov^1.5 shape was measured at f/8,
// and the mean of three draws is 15.0 mm at f/4 (-17 %) and 19.9 mm at f/16 (+11 %), one draw 12.3 mm.
TEST(PsfField, TheSimCamerasFootprintFollowsTheApertureAndTheFitFindsDAtF4AndF16) {
  const double d = 18;
  for (double n : {4.0, 16.0}) {
    double sum = 0;
    for (std::uint64_t seed : {1, 2, 3}) {
      auto world = std::make_shared<optics::SimWorld>(optics::make_night_scene({}));
      world->lens = oil_at(d, seed);
      sim::SimCamera camera(world, {});
      ASSERT_TRUE(camera.open());
      ExposureSettings s = *camera.settings();
      s.aperture_f = n;
      ASSERT_TRUE(camera.lock(s));
      optics::FieldPsf& field = camera.current_field_psf();
      EXPECT_NEAR(2 * field.lens().glass.footprint_radius_mm, kOptics.focal_length_mm / n, 1e-12);
      FieldFitOptions o = sim_optics();
      o.f_number = n;
      auto r = analyze_psf_field(radial_field(field), kFrame, kMaxRadius, {}, o);
      ASSERT_TRUE(r) << r.error().message;
      ASSERT_TRUE(r->fit.fitted_d_mm) << "f/" << n << ": " << r->fit.note;
      std::printf("f/%.0f, d %.0f mm, seed %d: fitted %.2f mm\n", n, d, static_cast<int>(seed), *r->fit.fitted_d_mm);
      EXPECT_NEAR(*r->fit.fitted_d_mm, d, 0.35 * d) << "f/" << n << ", seed " << seed;
      sum += *r->fit.fitted_d_mm;
    }
    std::printf("f/%.0f: mean fitted d %.2f mm\n", n, sum / 3);
    EXPECT_NEAR(sum / 3, d, 0.2 * d) << "f/" << n << ": the mean of three draws";
  }
}

TEST(PsfField, ContaminationOnTheStopStaysSimilarEverywhere) {
  optics::FieldPsf field(oil_at(0), {});
  auto r = analyze_psf_field(radial_field(field), kFrame, kMaxRadius, {}, sim_optics());
  ASSERT_TRUE(r) << r.error().message;
  for (const auto& [dist, s] : r->fit.curve) EXPECT_GT(s, 0.995) << dist;
  EXPECT_FALSE(r->fit.declines) << r->fit.note;
  EXPECT_FALSE(r->fit.radius_px);
  EXPECT_FALSE(r->fit.flagged);
  const auto& js = r->report["field_similarity"];
  EXPECT_TRUE(js["radius_px"].is_null());
  EXPECT_TRUE(js["fitted_d_mm"].is_null());
  EXPECT_EQ(js["shift_px_per_deg"].get<double>(), 0.0);
}

// A filter 6 mm in front of the stop: the footprints still overlap at the corner, yet centre and corner
// differ below 0.95 — the report says so.
TEST(PsfField, ACornerBelowTheThresholdIsFlagged) {
  optics::FieldPsf field(oil_at(6), {});
  auto r = analyze_psf_field(radial_field(field), kFrame, kMaxRadius, {}, sim_optics());
  ASSERT_TRUE(r) << r.error().message;
  const auto& js = r->report["summary"]["field_similarity"];
  EXPECT_TRUE(js["flagged"].get<bool>());
  ASSERT_TRUE(js["radius_px"].is_number());
  EXPECT_LT(js["radius_px"].get<double>(), 430);
  EXPECT_NEAR(js["radius_mm"].get<double>(), js["radius_px"].get<double>() * 36.0 / 1024, 1e-9);
  EXPECT_NE(js["flag"].get<std::string>().find("do not share one flare template"), std::string::npos);
  EXPECT_LT(r->fit.curve.back().second, 0.95);
  EXPECT_FALSE(r->field_curve.empty());
  // A stricter threshold gives a smaller radius; a looser one a larger one (or none).
  FieldFitOptions strict = sim_optics(), loose = sim_optics();
  strict.threshold = 0.97;
  loose.threshold = 0.9;
  const FieldFit fs = fit_field_similarity(r->fit.curve, kFrame.width, strict),
                 fl = fit_field_similarity(r->fit.curve, kFrame.width, loose);
  ASSERT_TRUE(fs.radius_px);
  EXPECT_LT(*fs.radius_px, js["radius_px"].get<double>());
  EXPECT_TRUE(!fl.radius_px || *fl.radius_px > js["radius_px"].get<double>());
}

TEST(PsfField, TheFitRecoversAKnownCurveAndNeedsTheOpticsForD) {
  // sim = 0.93 + 0.045 ov(r / 300)^1.5: the footprints part at 300 px.
  std::vector<std::pair<double, double>> pts;
  for (double r = 20; r <= 500; r += 30) pts.emplace_back(r, 0.93 + 0.045 * field_similarity_shape(r / 300));
  FieldFit f = fit_field_similarity(pts, 1024, sim_optics());
  ASSERT_TRUE(f.r0_px);
  EXPECT_NEAR(*f.r0_px, 300, 1);
  EXPECT_TRUE(f.knee_observed);
  EXPECT_FALSE(f.fit_on_pairs);
  EXPECT_EQ(f.fit_samples, pts.size());
  EXPECT_NEAR(*f.fitted_d_mm, 35.0 / 8 * 35 / (300 * 36.0 / 1024), 0.05);
  EXPECT_NEAR(f.model(150), 0.93 + 0.045 * std::pow(footprint_overlap(0.5), 1.5), 1e-4);
  FieldFitOptions no_f = sim_optics();
  no_f.f_number.reset();
  f = fit_field_similarity(pts, 1024, no_f);
  EXPECT_FALSE(f.fitted_d_mm);
  EXPECT_TRUE(f.shift_px_per_deg);
  EXPECT_NEAR(footprint_overlap(0), 1.0, 1e-12);
  EXPECT_NEAR(footprint_overlap(1), 0.0, 1e-12);
  EXPECT_NEAR(footprint_overlap(0.5), 2 / CV_PI * (std::acos(0.5) - 0.5 * std::sqrt(0.75)), 1e-12);
  EXPECT_NEAR(field_similarity_shape(0.5), std::pow(footprint_overlap(0.5), 1.5), 1e-12);
}

// #31: the nearest point (98 px) already below the threshold: no point measured the crossing, so the
// radius is that point's distance as a bound (not a line drawn from the reference's own 1 at 0 px), the
// flag says how to measure it, and the fitted curve's crossing is given apart, as an estimate.
TEST(PsfField, ARadiusBelowTheNearestPointIsABound) {
  std::vector<std::pair<double, double>> pts;
  for (double r = 98; r <= 500; r += 40) pts.emplace_back(r, 0.90 + 0.07 * field_similarity_shape(r / 260));
  ASSERT_LT(pts.front().second, 0.95);
  const FieldFit f = fit_field_similarity(pts, 1024, sim_optics());
  ASSERT_TRUE(f.radius_px);
  EXPECT_TRUE(f.radius_is_bound);
  EXPECT_EQ(*f.radius_px, 98);
  EXPECT_TRUE(f.flagged);
  EXPECT_NE(f.flag.find("the radius is < 98 px"), std::string::npos) << f.flag;
  EXPECT_NE(f.flag.find("Add points within 98 px"), std::string::npos) << f.flag;
  ASSERT_TRUE(f.fit_radius_px);
  EXPECT_LT(*f.fit_radius_px, 98);
  EXPECT_NEAR(f.model(*f.fit_radius_px), 0.95, 1e-6);
  EXPECT_TRUE(f.to_json()["radius_is_bound"].get<bool>());
  // A point above the threshold before the crossing: measured, interpolated, not a bound.
  pts.insert(pts.begin(), {40, 0.97});
  const FieldFit m = fit_field_similarity(pts, 1024, sim_optics());
  ASSERT_TRUE(m.radius_px);
  EXPECT_FALSE(m.radius_is_bound);
  EXPECT_GT(*m.radius_px, 40);
  EXPECT_LT(*m.radius_px, 98);
}

// Given every pair of points, the shape is fitted to the pairs (the knee they show), while the curve and
// the radius stay the reference's.
TEST(PsfField, PairsDecideTheFitTheReferenceCurveTheRadius) {
  std::vector<std::pair<double, double>> curve, pairs;
  for (double r = 20; r <= 500; r += 30) curve.emplace_back(r, 0.93 + 0.045 * field_similarity_shape(r / 300));
  for (double r = 10; r <= 800; r += 5) pairs.emplace_back(r, 0.92 + 0.06 * field_similarity_shape(r / 200));
  const FieldFit f = fit_field_similarity(curve, 1024, sim_optics(), pairs);
  ASSERT_TRUE(f.r0_px);
  EXPECT_TRUE(f.fit_on_pairs);
  EXPECT_EQ(f.fit_samples, pairs.size());
  EXPECT_NEAR(*f.r0_px, 200, 1);
  EXPECT_NEAR(f.floor, 0.92, 1e-3);
  EXPECT_EQ(f.curve.size(), curve.size());
  const FieldFit alone = fit_field_similarity(curve, 1024, sim_optics());
  ASSERT_TRUE(f.radius_px && alone.radius_px);
  EXPECT_EQ(*f.radius_px, *alone.radius_px) << "the radius is where the reference's own curve crosses the threshold";
  // Fewer pairs than points (a field with unscored pairs): the curve is fitted.
  pairs.resize(5);
  EXPECT_FALSE(fit_field_similarity(curve, 1024, sim_optics(), pairs).fit_on_pairs);
}

}  // namespace
}  // namespace flarerig
