// PSF similarity on the sim: a field-dependent pupil scores high nearby and low across the frame (one on
// the stop high everywhere), a different pupil lower; a
// PSF cut by the border is flagged, not called dissimilar; HDR recovers 1e6 of dynamic range; an empty
// patch has a reason.
#include <cmath>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "daemon/analysis/psf_field_input.h"
#include "daemon/analysis/psf_similarity.h"
#include "drivers/core/image_io.h"
#include "daemon/optics/field_psf.h"
#include "daemon/optics/renderer.h"

namespace flarerig {
namespace {

// Radiance of one point source at (x, y) through `lens`, on a black 1024x683 frame.
HdrResult point_source(const optics::LensState& lens, double x, double y) {
  optics::SimWorld w;
  w.background = cv::Mat::zeros(683, 1024, CV_32FC3);
  w.sources.push_back({x, y, 1.0, cv::Vec3d(1e4, 1e4, 1e4)});
  w.lens = lens;
  cv::Mat irr = optics::render_splat(w, optics::make_psf_set(lens, {}), {});
  HdrResult h;
  to_luminance(irr).convertTo(h.radiance, CV_64F);
  h.unresolved = cv::Mat::zeros(h.radiance.size(), CV_8U);
  return h;
}

// The same point source through a field-dependent lens (the oil d mm in front of the stop): each position
// gets the PSF of its own footprint on the glass.
HdrResult point_source_at_field(optics::FieldPsf& field, double x, double y) {
  optics::SimWorld w;
  w.background = cv::Mat::zeros(683, 1024, CV_32FC3);
  w.sources.push_back({x, y, 1.0, cv::Vec3d(1e4, 1e4, 1e4)});
  const optics::SourcePsf psf = [&](cv::Point2d p) -> const optics::PsfSet& {
    return field.at_pixel(p, w.background.size());
  };
  cv::Mat irr = optics::render_splat(w, field.at_shift({0, 0}), psf, {});
  HdrResult h;
  to_luminance(irr).convertTo(h.radiance, CV_64F);
  h.unresolved = cv::Mat::zeros(h.radiance.size(), CV_8U);
  return h;
}

// Not true by construction: with the oil 15 mm in front of the stop the PSFs differ across the field, and
// the similarity must say where — high next to the reference, clearly lower across the frame. The
// extraction still finds every source where it is.
TEST(PsfSimilarity, AFieldDependentPupilIsSimilarNearbyAndNotAcrossTheFrame) {
  optics::GlassGeometry g;
  g.distance_mm = 15;
  optics::FieldPsf field(*optics::lens_preset("oil", 5, g), {});
  const PsfPatch centre = extract_psf(point_source_at_field(field, 512.3, 341.7), {512, 342}, 60);
  ASSERT_TRUE(centre.ok) << centre.reason;
  EXPECT_FALSE(centre.truncated);
  EXPECT_GT(centre.ee80, centre.ee50);
  EXPECT_GE(centre.ee95, centre.ee80);
  auto score = [&](cv::Point2d at) {
    const PsfPatch p = extract_psf(point_source_at_field(field, at.x, at.y), at, 60);
    EXPECT_TRUE(p.ok) << p.reason;
    EXPECT_NEAR(p.centroid.x, at.x, 0.2);
    EXPECT_NEAR(p.centroid.y, at.y, 0.2);
    const PsfSimilarity s = compare_psfs(centre, p);
    EXPECT_TRUE(s.comparable) << s.reason;
    return s.log_ncc;
  };
  const double near = score({530.6, 350.2}), far1 = score({120.6, 110.2}), far2 = score({900.1, 590.3});
  EXPECT_GT(near, 0.95) << "20 px from the reference the footprints overlap almost fully";
  EXPECT_LT(far1, near - 0.02);
  EXPECT_LT(far2, near - 0.02);
  EXPECT_LT(std::max(far1, far2), 0.95) << "across the frame the footprints have parted";
  // The same lens with the oil on the stop: one PSF, similar everywhere.
  optics::FieldPsf on_stop(*optics::lens_preset("oil", 5), {});
  const PsfPatch c0 = extract_psf(point_source_at_field(on_stop, 512.3, 341.7), {512, 342}, 60);
  const PsfPatch f0 = extract_psf(point_source_at_field(on_stop, 900.1, 590.3), {900, 590}, 60);
  EXPECT_GT(compare_psfs(c0, f0).log_ncc, 0.99);
}

TEST(PsfSimilarity, ADifferentPupilOrACleanLensScoresClearlyLower) {
  const auto oil = *optics::lens_preset("oil", 5);
  const PsfPatch a = extract_psf(point_source(oil, 512.3, 341.7), {512, 342}, 60);
  const PsfPatch same = extract_psf(point_source(oil, 300.2, 200.9), {300, 201}, 60);
  const PsfPatch other = extract_psf(point_source(*optics::lens_preset("dust", 9), 300.2, 200.9), {300, 201}, 60);
  const PsfPatch clean = extract_psf(point_source(*optics::lens_preset("clean", 1), 300.2, 200.9), {300, 201}, 60);
  const double s_same = compare_psfs(a, same).log_ncc, s_other = compare_psfs(a, other).log_ncc,
               s_clean = compare_psfs(a, clean).log_ncc;
  EXPECT_GT(s_same - s_other, 0.05) << s_same << " vs " << s_other;
  EXPECT_GT(s_same - s_clean, 0.05) << s_same << " vs " << s_clean;
}

TEST(PsfSimilarity, BorderTruncationIsFlaggedNotScored) {
  const auto oil = *optics::lens_preset("oil", 5);
  const PsfPatch centre = extract_psf(point_source(oil, 512.3, 341.7), {512, 342}, 60);
  const PsfPatch edge = extract_psf(point_source(oil, 14.2, 300.5), {14, 300}, 60);
  ASSERT_TRUE(edge.ok) << edge.reason;
  EXPECT_TRUE(edge.truncated);
  const PsfSimilarity s = compare_psfs(centre, edge);
  EXPECT_FALSE(s.comparable);
  EXPECT_NE(s.reason.find("truncated"), std::string::npos);
}

// Two sources 30 px apart: the patch of either holds both; it is flagged and not scored, never blended.
TEST(PsfSimilarity, OverlappingSourcesAreFlaggedNotScored) {
  const auto oil = *optics::lens_preset("oil", 5);
  HdrResult two = point_source(oil, 512.3, 341.7);
  two.radiance += point_source(oil, 542.1, 350.2).radiance * 0.5;
  const PsfPatch p = extract_psf(two, {512, 342}, 60);
  ASSERT_TRUE(p.ok) << p.reason;
  EXPECT_TRUE(p.overlapping);
  EXPECT_NEAR(p.other_source.x, 542, 2);
  EXPECT_NEAR(p.other_source.y, 350, 2);
  EXPECT_NE(p.reason.find("another source"), std::string::npos);
  const PsfPatch alone = extract_psf(point_source(oil, 300.2, 200.9), {300, 201}, 60);
  EXPECT_FALSE(alone.overlapping) << "a lone PSF's own tails are not a second source";
  const PsfSimilarity s = compare_psfs(alone, p);
  EXPECT_FALSE(s.comparable);
  EXPECT_FALSE(std::isnan(s.log_ncc));
  for (const char* lens : {"clean", "dust", "fingerprint", "scratch", "heavy"}) {
    const PsfPatch q = extract_psf(point_source(*optics::lens_preset(lens, 5), 512.3, 341.7), {512, 342}, 60);
    EXPECT_FALSE(q.overlapping) << lens << ": " << q.reason;
  }
}

TEST(PsfSimilarity, EmptyPatchHasAReason) {
  HdrResult dark{cv::Mat(200, 200, CV_64F, cv::Scalar(1e-3)), cv::Mat::zeros(200, 200, CV_8U)};
  const PsfPatch p = extract_psf(dark, {100, 100}, 40);
  EXPECT_FALSE(p.ok);
  EXPECT_NE(p.reason.find("no source"), std::string::npos);
  const PsfSimilarity s = compare_psfs(p, p);
  EXPECT_FALSE(s.comparable);
  EXPECT_FALSE(std::isnan(s.log_ncc));
}

TEST(PsfSimilarity, HdrMergeRecoversSixDecades) {
  // A PSF-like radiance from 1e6 (core) down to 1 (tail), exposed at 5 shutter times 10x apart, each
  // clipped at 1.0 and quantised to 16 bits.
  cv::Mat truth(129, 129, CV_64F);
  for (int y = 0; y < truth.rows; ++y)
    for (int x = 0; x < truth.cols; ++x) {
      const double r = std::hypot(x - 64, y - 64);
      truth.at<double>(y, x) = std::max(1.0, 1e6 / (1 + std::pow(r, 3.0) * 16));  // 1e6 : 1
    }
  double tmin = 0, tmax = 0;
  cv::minMaxLoc(truth, &tmin, &tmax);
  ASSERT_NEAR(tmax / tmin, 1e6, 1.0);
  std::vector<BracketFrame> bracket;
  for (double t : {1e-7, 1e-6, 1e-5, 1e-4, 1e-3}) {
    cv::Mat v = truth * t;
    cv::Mat clipped = cv::min(v, 1.0);
    cv::Mat q;
    clipped.convertTo(q, CV_16U, 65535.0);
    BracketFrame f;
    q.convertTo(f.linear, CV_32F, 1.0 / 65535.0);
    f.exposure_s = t;
    bracket.push_back(f);
  }
  auto hdr = merge_hdr(bracket);
  ASSERT_TRUE(hdr) << hdr.error().message;
  EXPECT_EQ(cv::countNonZero(hdr->unresolved), 0) << "the shortest exposure resolves the core";
  double worst = 0;
  for (int y = 0; y < truth.rows; ++y)
    for (int x = 0; x < truth.cols; ++x)
      worst = std::max(worst, std::abs(hdr->radiance.at<double>(y, x) / truth.at<double>(y, x) - 1));
  EXPECT_LT(worst, 0.01) << "relative error over " << tmax / tmin << " of dynamic range";
  // With only the long exposures the core is clipped everywhere: flagged, not invented.
  auto clipped = merge_hdr({bracket[3], bracket[4]});
  ASSERT_TRUE(clipped);
  EXPECT_GT(cv::countNonZero(clipped->unresolved), 0);
  EXPECT_FALSE(merge_hdr({}));
}

// A scratch across the pupil diffracts light perpendicular to itself: the PSF gets a streak whose
// orientation the descriptor must find; a clean (round) pupil has none.
TEST(PsfSimilarity, StreakOrientationFollowsAScratch) {
  auto scratched = [](double deg) {
    optics::LensState s = *optics::lens_preset("clean", 1);
    const double a = deg * CV_PI / 180, l = 0.9;  // pupil coordinates: the unit disc
    s.scratches.push_back({-l * std::cos(a), -l * std::sin(a), l * std::cos(a), l * std::sin(a), 0.03});
    return s;
  };
  const PsfPatch clean = extract_psf(point_source(*optics::lens_preset("clean", 1), 512.3, 341.7), {512, 342}, 60);
  const PsfPatch s30 = extract_psf(point_source(scratched(30), 512.3, 341.7), {512, 342}, 60);
  const PsfPatch s30b = extract_psf(point_source(scratched(30), 250.6, 180.2), {251, 180}, 60);
  const PsfPatch s100 = extract_psf(point_source(scratched(100), 512.3, 341.7), {512, 342}, 60);
  ASSERT_TRUE(clean.ok && s30.ok && s30b.ok && s100.ok);
  EXPECT_LT(clean.streak_coherence, kStreakCoherence) << clean.streak_coherence;
  EXPECT_GT(s30.streak_coherence, kStreakCoherence) << s30.streak_coherence;
  EXPECT_FALSE(compare_psfs(clean, s30).streak_defined);
  const PsfSimilarity same = compare_psfs(s30, s30b), turned = compare_psfs(s30, s100);
  ASSERT_TRUE(same.streak_defined && turned.streak_defined);
  EXPECT_LT(same.streak_angle_diff_deg, 3) << same.streak_angle_diff_deg;
  EXPECT_NEAR(turned.streak_angle_diff_deg, 70, 8) << turned.streak_angle_diff_deg;
  std::printf("streak: clean coherence %.3f, scratch@30 %.3f at %.1f deg, scratch@100 at %.1f deg\n",
              clean.streak_coherence, s30.streak_coherence, s30.streak_deg, s100.streak_deg);
}

}  // namespace
}  // namespace flarerig

namespace flarerig {
namespace {

// The one dark model (psf analyze and calibration runs): a dark frame becomes a rate and comes off every
// exposure in proportion to its time. Stray light of 0.05 / s, a spot of 100 / s, darks at the longest
// exposure: the merged background is ~0 at every pixel, the spot keeps its rate.
TEST(PsfFieldInput, ADarkFrameIsARateSubtractedFromEveryExposure) {
  cv::Mat spot(96, 96, CV_32F, cv::Scalar(0));
  cv::circle(spot, {48, 48}, 2, cv::Scalar(100.0), cv::FILLED);
  const float stray = 0.05f;
  std::vector<BracketFrame> bracket;
  for (double t : {0.1, 0.001, 0.01}) {  // any order
    cv::Mat f = (spot + stray) * t;
    bracket.push_back({cv::min(f, 1.0f), t});
  }
  const cv::Mat dark(96, 96, CV_32F, cv::Scalar(stray * 0.1));
  auto pt = make_field_point(bracket, dark_rate(dark, 0.1), std::nullopt, 30);
  ASSERT_TRUE(pt) << pt.error().message;
  ASSERT_TRUE(*pt) << "the spot is found in the shortest exposure";
  EXPECT_NEAR((*pt)->expected.x, 48, 0.5);
  EXPECT_NEAR((*pt)->bracket.front().exposure_s, 0.001, 1e-12) << "sorted by exposure";
  auto hdr = merge_hdr((*pt)->bracket, (*pt)->dark_per_s);
  ASSERT_TRUE(hdr);
  const cv::Point c{48 - (*pt)->offset.x, 48 - (*pt)->offset.y};
  EXPECT_NEAR(hdr->radiance.at<double>(c), 100.0, 1.0);
  double lo = 0, hi = 0;
  cv::Mat background = hdr->radiance.clone();
  cv::circle(background, c, 4, cv::Scalar(0), cv::FILLED);
  cv::minMaxLoc(background, &lo, &hi);
  EXPECT_LT(std::max(std::abs(lo), std::abs(hi)), 1e-3)
      << "stray light removed at every exposure, none over-subtracted";

  auto none = make_field_point({{cv::Mat(96, 96, CV_32F, cv::Scalar(0)), 0.01}}, {}, std::nullopt, 30);
  ASSERT_TRUE(none);
  EXPECT_FALSE(*none) << "an all-dark bracket has no source: reported, not scored";
  EXPECT_FALSE(make_field_point({}, {}, std::nullopt, 30)) << "an empty bracket is bad input";
}

TEST(PsfFieldInput, PlateHomographyNeedsFourPointsAndReportsItsError) {
  std::vector<cv::Point2f> mm{{0, 0}, {10, 0}, {0, 10}, {10, 10}, {5, 5}}, px;
  for (const auto& p : mm) px.emplace_back(100 + 2.8f * p.x, 50 + 2.8f * p.y);
  const auto fit = fit_plate_homography(mm, px);
  ASSERT_FALSE(fit.matrix.empty());
  EXPECT_LT(fit.rms_px, 1e-3);
  EXPECT_EQ(fit.to_json()["points"], 5);
  EXPECT_TRUE(fit_plate_homography({{0, 0}, {1, 1}}, {{0, 0}, {1, 1}}).matrix.empty());
}

}  // namespace
}  // namespace flarerig
