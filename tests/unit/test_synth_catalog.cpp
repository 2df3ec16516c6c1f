// flarerig synth from the captured dataset: scattering templates extracted from a sim session's
// catalogue (catalog:ROOT), every variant rendered from them, reflective templates from its stored ghost
// analyses (refused without one), and mrp's share radius read from a calibration run's field similarity (#19).
#include <cmath>
#include <filesystem>
#include <map>
#include <set>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "daemon/analysis/ghost_analysis.h"
#include "daemon/catalog/calibration_store.h"
#include "daemon/catalog/ghost_store.h"
#include "daemon/catalog/queries.h"
#include "daemon/synth/template_extraction.h"
#include "drivers/core/image_io.h"
#include "tests/unit/synth_catalog_fixture.h"

namespace flarerig::synth {
namespace fs = std::filesystem;
namespace {
using namespace synth_test;

class SynthCatalog : public SimCatalogSuite {};

cv::Mat three(const cv::Mat& m) {
  if (m.channels() == 3) return m;
  cv::Mat out;
  cv::cvtColor(m, out, cv::COLOR_GRAY2BGR);
  return out;
}

cv::Mat luminance_of_template(const cv::Mat& bgr) {
  cv::Mat y;
  cv::transform(bgr, y, cv::Matx13f(0.0722f, 0.7152f, 0.2126f));
  return y;
}

// The pair's flare layer as the extraction measures it: flare - GT aligned by the stored motion, denoised.
cv::Mat extracted_of(const fs::path& root, const nlohmann::json& row) {
  const cv::Mat gt = three(load_linear_image(root / row["gt_path"].get<std::string>())->linear);
  const cv::Mat fl = three(load_linear_image(root / row["flare_path"].get<std::string>())->linear);
  return extract_added_flare(
             gt, fl,
             PairMotion{row["dx_px"].get<double>(), row["dy_px"].get<double>(), row["rotation_deg"].get<double>()})
      .added;
}

TEST_F(SynthCatalog, TemplatesAreTheFlareMinusGtAroundEachSourceOfAcceptedPairs) {
  auto source = open_template_source(spec(), 256 << 20, true, false, false, /*keep_clipped=*/true);
  ASSERT_TRUE(source.has_value()) << source.error().message;
  auto cat = Catalog::open_read_only(*root_);
  ASSERT_TRUE(cat);
  auto pairs = query_pairs(*cat, PairFilter{});
  ASSERT_TRUE(pairs);
  const auto rows = table_to_json(*pairs);
  ASSERT_GE(rows.size(), 2u);
  std::map<std::int64_t, nlohmann::json> accepted;
  for (const auto& r : rows) accepted[r["pair_id"].get<std::int64_t>()] = r;
  const std::int64_t sources = *cat->db().query_int(
      "SELECT count(*) FROM pair p JOIN light_source ls ON ls.capture_id = p.gt_capture_id WHERE p.verdict = "
      "'accepted'");
  ASSERT_EQ(static_cast<std::int64_t>((*source)->scattering_count()), sources);
  EXPECT_EQ((*source)->reflective_count(), 0u);

  std::map<std::int64_t, cv::Mat> painted;  // per pair: every template's flare layer put back in its window
  for (size_t i = 0; i < (*source)->scattering_count(); ++i) {
    auto t = (*source)->scattering(i);
    ASSERT_TRUE(t.has_value()) << t.error().message;
    const ScatteringTemplate& s = **t;
    const auto pair_id = s.origin["pair_id"].get<std::int64_t>();
    ASSERT_TRUE(accepted.contains(pair_id)) << "template from a pair that is not accepted: " << s.id;
    const auto& row = accepted[pair_id];
    EXPECT_EQ(s.hash, row["flare_sha256"].get<std::string>());
    EXPECT_EQ(s.light_source_hash, row["gt_sha256"].get<std::string>());
    EXPECT_EQ(s.origin["flare"]["sha256"], row["flare_sha256"]);
    EXPECT_EQ(s.origin["gt"]["path"], row["gt_path"]);
    EXPECT_TRUE(s.linear);
    const auto w = s.origin["window"];
    const cv::Rect window(w[0].get<int>(), w[1].get<int>(), w[2].get<int>(), w[3].get<int>());
    ASSERT_EQ(window.size(), s.compound.size());

    const cv::Mat added = extracted_of(*root_, row);
    const cv::Mat gt = three(load_linear_image(*root_ / row["gt_path"].get<std::string>())->linear);
    EXPECT_TRUE(s.origin["flare_clipped_px"].is_number_integer()) << s.id;
    EXPECT_EQ(s.origin["motion"]["dx_px"].get<double>(), row["dx_px"].get<double>()) << s.id;
    const cv::Mat layer = s.compound - s.light_source;
    double below = 0, above = 0;
    cv::minMaxLoc(layer.reshape(1), &below, nullptr);
    cv::minMaxLoc(cv::Mat(layer - added(window)).reshape(1), nullptr, &above);
    EXPECT_GE(below, 0.0) << s.id << ": negatives are clipped";
    EXPECT_LE(above, 1e-5) << s.id << ": a template holds no more than the pair's extracted flare layer";
    if (!painted.contains(pair_id)) painted[pair_id] = cv::Mat(gt.size(), CV_32FC3, cv::Scalar::all(0));
    painted[pair_id](window) += layer;
    const double detected_radius = std::max(1.0, std::sqrt(s.origin["light_source"]["area_px"].get<double>() / CV_PI));
    EXPECT_GT(cv::sum(layer)[0], 0.0) << s.id << ": the degraded lens added light";
    // The light-source counterpart: the GT's core, centred on the detection, nothing far from it.
    const cv::Moments m = cv::moments(luminance_of_template(s.light_source), false);
    ASSERT_GT(m.m00, 0) << s.id;
    EXPECT_LT(cv::norm(cv::Point2d(m.m10 / m.m00, m.m01 / m.m00) - s.source_at), 1.0) << s.id;
    cv::Mat far(window.size(), CV_8U, cv::Scalar(255));
    cv::circle(far, cv::Point(cvRound(s.source_at.x), cvRound(s.source_at.y)), cvCeil(3 * detected_radius + 4),
               cv::Scalar(0), cv::FILLED);
    EXPECT_EQ(cv::sum(cv::mean(s.light_source, far))[0], 0.0) << s.id;
  }
  // The sources' shares partition flare - GT: painted back together they never exceed it.
  for (const auto& [pair_id, sum] : painted) {
    double worst = 0;
    cv::minMaxLoc(cv::Mat(sum - extracted_of(*root_, accepted[pair_id])).reshape(1), nullptr, &worst);
    EXPECT_LE(worst, 1e-5) << "pair " << pair_id;
  }
}

TEST_F(SynthCatalog, AllTenVariantsRenderFromCatalogTemplatesWithTheirProvenance) {
  const fs::path bg = fresh_dir("catalog_bg");
  cv::Mat texture(560, 600, CV_8UC3);
  cv::randu(texture, 0, 50);
  cv::imwrite((bg / "night.png").string(), texture);
  for (Variant v : {Variant::Base, Variant::R, Variant::Rp, Variant::Mr, Variant::Mrp})
    for (bool keep : {true, false}) {
      auto o = sim_options(bg, v);
      o.scattering = spec();
      o.keep_light_source = keep;
      o.keep_clipped = true;  // the sim session's single exposures clip around every bright source
      o.count = 2;
      o.out = fresh_dir("catalog_out_" + to_string(v) + (keep ? "_keep" : "_wol"));
      auto r = run_synth(o);
      ASSERT_TRUE(r.has_value()) << to_string(v) << ": " << r.error().message;
      EXPECT_EQ(r->written, 2);
      EXPECT_TRUE(r->skipped.empty());
      auto ctx = open_context(o);
      SynthReport report;
      auto made = ctx->make_pair(1, report);
      ASSERT_TRUE(made.has_value());
      const auto& meta = made->meta;
      ASSERT_TRUE(meta["templates"][0]["id"].get<std::string>().starts_with("catalog:pair:"))
          << meta["templates"][0].dump();
      EXPECT_TRUE(meta["templates"][0]["origin"]["pair_id"].is_number_integer());
      EXPECT_EQ(meta["templates"][0]["origin"]["flare"]["sha256"].get<std::string>().size(), 64u);
      const auto& p = made->composed;
      EXPECT_GT(cv::sum(p.flare)[0], 1.0) << to_string(v) << ": the real flare shows";
      EXPECT_GT(cv::countNonZero(p.mask), 0) << to_string(v);
      cv::Mat added;
      cv::transform(cv::Mat(p.gt - p.background), added, cv::Matx13f(1, 1, 1));
      if (keep)
        EXPECT_GT(cv::mean(added, p.mask)[0], 0.05) << to_string(v);
      else
        EXPECT_EQ(cv::countNonZero(cv::abs(added) > 0), 0) << to_string(v);
      EXPECT_EQ(meta["ghosts"].empty(), v == Variant::Base) << to_string(v);
    }
}

TEST_F(SynthCatalog, ReflectiveTemplatesFromACatalogueWithoutGhostAnalysesAreRefusedBeforeAnyWork) {
  auto o = sim_options(black_backgrounds("catalog_refl"), Variant::Rp);
  o.scattering = spec();
  o.reflective = spec();
  o.out = fresh_dir("catalog_refl_out") / "never";
  auto r = run_synth(o);
  ASSERT_FALSE(r.has_value());
  EXPECT_EQ(r.error().code, ErrorCode::BadInput);
  EXPECT_NE(r.error().message.find("no stored ghost analysis"), std::string::npos) << r.error().message;
  EXPECT_NE(r.error().message.find("flarerig ghosts analyze --capture"), std::string::npos) << r.error().message;
  EXPECT_FALSE(fs::exists(o.out));
  o.variant = Variant::Base;  // base needs no reflective templates: the same catalogue is fine
  o.reflective.clear();
  o.count = 1;
  EXPECT_TRUE(run_synth(o).has_value());
  o.scattering = "catalog:" + (*root_ / "nowhere").string();
  r = run_synth(o);
  ASSERT_FALSE(r.has_value());
  EXPECT_EQ(r.error().code, ErrorCode::NotFound);
}

double distance_to_line(cv::Point2d p, cv::Point2d a, cv::Point2d b) {
  const cv::Point2d d = b - a;
  return std::abs(d.x * (p.y - a.y) - d.y * (p.x - a.x)) / cv::norm(d);
}

// The user's way: `flarerig ghosts analyze --capture` on the GT of every accepted pair (its ghosts are the
// lens's own: in the GT as in the flare frames), then --reflective catalog:ROOT.
TEST(SynthCatalogGhosts, ReflectiveTemplatesAreTheStoredGhostsOfAcceptedPairsPlacedByTheRule) {
  const fs::path root = fresh_dir("catalog_ghost_root");
  ASSERT_TRUE(make_sim_dataset(root, ""));
  std::int64_t explained = 0;
  std::set<std::pair<std::int64_t, std::int64_t>> groups;  // (capture, source) with ghosts
  {
    auto cat = Catalog::open(root);
    ASSERT_TRUE(cat);
    auto pairs = query_pairs(*cat, PairFilter{});
    ASSERT_TRUE(pairs);
    std::set<std::int64_t> analysed;
    for (const auto& row : table_to_json(*pairs)) {
      const auto gt_id = row["gt_capture_id"].get<std::int64_t>();
      if (!analysed.insert(gt_id).second) continue;
      auto gt = load_linear_image(root / row["gt_path"].get<std::string>());
      ASSERT_TRUE(gt);
      auto analysis = analyze_ghosts_image(gt->linear);
      ASSERT_TRUE(analysis) << analysis.error().message;
      ASSERT_TRUE(store_ghost_analysis(*cat, gt_id, std::nullopt, *analysis));
    }
    explained = *cat->db().query_int(
        "SELECT count(*) FROM ghost gh JOIN ghost_analysis ga ON ga.capture_id = gh.capture_id "
        "WHERE gh.source_idx IS NOT NULL AND ga.centre_constraint != 'none'");
    auto st = cat->db().prepare(
        "SELECT DISTINCT ga.capture_id, gh.source_idx FROM ghost gh JOIN ghost_analysis ga ON ga.capture_id = "
        "gh.capture_id "
        "WHERE gh.source_idx IS NOT NULL AND ga.centre_constraint != 'none'");
    ASSERT_TRUE(st);
    for (auto r = st->step(); r && *r; r = st->step()) groups.insert({st->column_int(0), st->column_int(1)});
  }
  ASSERT_GT(explained, 0) << "the sim lens's ghosts are found in its GT frames";
  auto source = open_template_source("catalog:" + root.string(), 64 << 20, false, true);
  ASSERT_TRUE(source) << source.error().message;
  ASSERT_EQ((*source)->reflective_count(), groups.size());
  size_t sprites = 0;
  for (size_t i = 0; i < (*source)->reflective_count(); ++i) {
    auto t = (*source)->reflective(i);
    ASSERT_TRUE(t) << t.error().message;
    const auto& origin = (*t)->origin;
    ASSERT_TRUE(origin.contains("capture_id"));
    EXPECT_EQ(origin["mode"], "image");
    ASSERT_EQ((*t)->ghosts.size(), origin["ghosts"].size());
    for (size_t g = 0; g < (*t)->ghosts.size(); ++g) {
      EXPECT_DOUBLE_EQ((*t)->ghosts[g].k, origin["ghosts"][g]["k"].get<double>());  // the measured ratio, as stored
      EXPECT_GT(cv::sum((*t)->ghosts[g].patch)[1], 0.0) << "a ghost sprite holds the ghost's light";
      ++sprites;
    }
  }
  EXPECT_EQ(static_cast<std::int64_t>(sprites), explained);

  // rp: every catalogued ghost lands at c + k (c - s) of the new source, and its light is centred there.
  auto o = sim_options(black_backgrounds("catalog_ghost_bg"), Variant::Rp);
  o.reflective = "catalog:" + root.string();
  auto ctx = open_context(o);
  ASSERT_TRUE(ctx);
  const cv::Point2d c(255.5, 255.5);
  int measured = 0;
  std::vector<double> line_px, placed_px;  // each isolated ghost's light centroid: off the line, off its placement
  for (size_t item = 0; item < 12; ++item) {
    SynthReport report;
    auto made = ctx->make_pair(item, report);
    ASSERT_TRUE(made) << made.error().message;
    const auto& p = made->composed;
    const auto& r = made->plan.reflectives[0];
    auto strip = (*source)->reflective(r.reflective);
    ASSERT_TRUE(strip);
    ASSERT_EQ(p.ghosts.size(), (*strip)->ghosts.size());
    const cv::Point2d s = p.sources[0].at;
    for (size_t i = 0; i < p.ghosts.size(); ++i) {
      const auto& g = p.ghosts[i];
      EXPECT_LT(cv::norm(g.at - (c + g.k * (c - s))), 1e-6);
      const double half = ((*strip)->ghosts[i].patch.cols / 2.0) * r.scale + 2;
      const cv::Rect box(int(std::floor(g.at.x - half)), int(std::floor(g.at.y - half)), int(2 * half + 2),
                         int(2 * half + 2));
      bool alone = (box & cv::Rect(0, 0, 512, 512)) == box && cv::norm(g.at - s) > 2 * half;
      for (size_t j = 0; j < p.ghosts.size(); ++j)
        alone = alone && (j == i || cv::norm(p.ghosts[j].at - g.at) > 2 * half);
      if (!alone) continue;
      cv::Mat y;
      cv::transform(p.reflective(box), y, cv::Matx13f(1, 1, 1));
      const cv::Moments m = cv::moments(y, false);
      if (!(m.m00 > 0)) continue;
      const cv::Point2d centroid(box.x + m.m10 / m.m00, box.y + m.m01 / m.m00);
      line_px.push_back(distance_to_line(centroid, s, c));
      placed_px.push_back(cv::norm(centroid - g.at));
      ++measured;
    }
    ASSERT_TRUE(made->meta["templates"].back().contains("origin")) << "a catalogue template records its pair";
  }
  EXPECT_GE(measured, 3);
  auto median = [](std::vector<double> v) {
    std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
    return v[v.size() / 2];
  };
  // A sprite is what the analysis saw around its detected centre: its light is centred on the placement as
  // well as the detection is (sim ghosts at 384x256 are often in touching pairs the detector splits).
  std::printf(
      "catalog ghosts: %d isolated placements, light centroid off the source-centre line median %.2f px, off its "
      "placement median %.2f px\n",
      measured, median(line_px), median(placed_px));
  // The analysis's own bound for where it puts a ghost is <= 1 px for ghosts of >= 2 % of white and <= 2 px
  // for fainter ones (docs/reflective.md); the sprites here are of both kinds. Measured: 0.94 px over 19
  // placements with the full-frame FFT renderer, 1.01 px over 16 with the low-rank splat (#13 part 4).
  EXPECT_LT(median(line_px), 1.5);
  EXPECT_LT(median(placed_px), 2.0);
  fs::remove_all(root);
}

// A calibration run with the summary another part of #19 stores: field_similarity with radius_px.
RowId insert_calibration(Catalog& cat, const nlohmann::json& summary) {
  auto tx = Transaction::begin(cat.db());
  auto session = cat.create_session("ana", "", "{}", std::nullopt, std::nullopt);
  auto run = create_calibration_run(cat, *session, "oil", "{}", {{0, 0}});
  EXPECT_TRUE(tx->commit());
  EXPECT_TRUE(store_calibration_results(cat, *run, nlohmann::json::array({nlohmann::json::object()}),
                                        nlohmann::json::array(), 0.1, summary, "c1"));
  return *run;
}

TEST(SynthShare, TheShareRadiusComesFromACalibrationRunsFieldSimilarity) {
  const fs::path root = fresh_dir("share_root");
  RowId with_radius = 0, unlimited = 0, old = 0;
  {
    auto cat = Catalog::open(root);
    ASSERT_TRUE(cat);
    with_radius =
        insert_calibration(*cat, {{"min_log_ncc", 0.9},
                                  {"field_similarity",
                                   {{"threshold", 0.95},
                                    {"radius_px", 180.0},
                                    {"radius_mm", 2.1},
                                    {"shift_px_per_deg", 12.0},
                                    {"fitted_d_mm", 3.0},
                                    {"curve", nlohmann::json::array({{{"field_px", 0}, {"similarity", 1.0}}})}}}});
    unlimited = insert_calibration(*cat, {{"field_similarity", {{"threshold", 0.95}, {"radius_px", nullptr}}}});
    old = insert_calibration(*cat, {{"min_log_ncc", 0.99}});
  }
  auto o = sim_options(black_backgrounds("share_bg"), Variant::Mrp);
  o.root = root;
  o.calibration = with_radius;
  auto ctx = open_context(o);
  ASSERT_TRUE(ctx);
  EXPECT_EQ(ctx->share_radius().px, 180.0);
  EXPECT_EQ(ctx->share_radius().from, "calibration");
  SynthReport report;
  auto made = ctx->make_pair(0, report);
  ASSERT_TRUE(made.has_value());
  EXPECT_EQ(made->meta["similarity"]["share_radius_px"], 180.0);
  EXPECT_EQ(made->meta["similarity"]["calibration"]["run"], with_radius);
  EXPECT_EQ(made->meta["similarity"]["calibration"]["field_similarity"]["fitted_d_mm"], 3.0);
  o.calibration = unlimited;
  ctx = open_context(o);
  ASSERT_TRUE(ctx);
  EXPECT_TRUE(std::isinf(ctx->share_radius().px));
  o.calibration = old;
  auto bad = SynthContext::open(o);
  ASSERT_FALSE(bad.has_value());
  EXPECT_EQ(bad.error().code, ErrorCode::BadInput);
  EXPECT_NE(bad.error().message.find("field_similarity"), std::string::npos);
  o.calibration = 99;
  bad = SynthContext::open(o);
  ASSERT_FALSE(bad.has_value());
  EXPECT_EQ(bad.error().code, ErrorCode::NotFound);
  o.calibration = with_radius;
  o.share_radius_px = 100;
  bad = SynthContext::open(o);
  ASSERT_FALSE(bad.has_value());
  EXPECT_NE(bad.error().message.find("not both"), std::string::npos);
  EXPECT_FALSE(share_radius_from_summary({{"field_similarity", {{"radius_px", -3}}}}, 1).has_value());
}

TEST(SynthShare, ClustersHoldOnlySourcesWithinTheRadiusOfEachOther) {
  const std::vector<cv::Point2d> line = {{0, 0}, {100, 0}, {200, 0}, {1000, 0}};
  EXPECT_EQ(similarity_clusters(line, 150), (std::vector<std::vector<size_t>>{{0, 1}, {2}, {3}}));
  EXPECT_EQ(similarity_clusters(line, 250), (std::vector<std::vector<size_t>>{{0, 1, 2}, {3}}));
  EXPECT_EQ(similarity_clusters(line, 50), (std::vector<std::vector<size_t>>{{0}, {1}, {2}, {3}}));
  EXPECT_EQ(similarity_clusters(line, std::numeric_limits<double>::infinity()).size(), 1u);
}

TEST(SynthShare, MrpSourcesWithinTheRadiusShareATemplateSourcesBeyondDoNot) {
  auto o = sim_options(black_backgrounds("share_mrp"), Variant::Mrp);
  o.share_radius_px = 260;
  o.count = 24;
  auto ctx = open_context(o);
  std::vector<double> within, beyond;
  for (size_t item = 0; item < 24; ++item) {
    SynthReport report;
    auto made = ctx->make_pair(item, report);
    ASSERT_TRUE(made.has_value());
    const auto& plan = made->plan;
    for (size_t a = 0; a < plan.sources.size(); ++a)
      for (size_t b = a + 1; b < plan.sources.size(); ++b) {
        const double d = cv::norm(plan.sources[a].at - plan.sources[b].at);
        const bool together = plan.sources[a].cluster == plan.sources[b].cluster;
        if (together) {
          EXPECT_LE(d, 260.0) << "item " << item;
        }
        if (d > 260) {
          EXPECT_FALSE(together) << "item " << item;
        }
        if (!both_inside(plan, a, b)) continue;
        (together ? within : beyond).push_back(flare_similarity(made->composed, plan, a, b));
      }
    EXPECT_EQ(made->meta["similarity"]["clusters"].size(), plan.clusters.size());
  }
  ASSERT_GE(within.size(), 3u);
  ASSERT_GE(beyond.size(), 3u);
  for (double r : within) EXPECT_GE(r, 0.95);
  int dissimilar = 0;
  for (double r : beyond) dissimilar += r < 0.95 ? 1 : 0;
  EXPECT_GE(dissimilar,
            static_cast<int>(beyond.size()) - 1);  // one template drawn twice at one rotation is the rare exception
}

}  // namespace
}  // namespace flarerig::synth
