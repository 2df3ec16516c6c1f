// flarerig synth: each variant's rule on black backgrounds (flare layer = output), w/oL GTs, determinism,
// shard-union identity and the merge of shards, a tiny folder in Flare7K's layout, and the bad inputs refused before any work.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <unistd.h>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "daemon/synth/synth_context.h"
#include "daemon/synth/synth_merge.h"
#include "tests/unit/test_synth_helpers.h"

namespace flarerig::synth {
namespace fs = std::filesystem;
namespace {
using namespace synth_test;

double distance_to_line(cv::Point2d p, cv::Point2d a, cv::Point2d b) {
  const cv::Point2d d = b - a;
  return std::abs(d.x * (p.y - a.y) - d.y * (p.x - a.x)) / cv::norm(d);
}

TEST(Synth, RpGhostCentroidsLieOnTheSourceCentreLineAtTheirRatios) {
  auto ctx = open_context(sim_options(black_backgrounds("rp"), Variant::Rp));
  auto sim = make_sim_template_source(64 << 20);
  const cv::Point2d c(255.5, 255.5);
  int measured = 0;
  for (size_t item = 0; item < 8; ++item) {
    SynthReport report;
    auto made = ctx->make_pair(item, report);
    ASSERT_TRUE(made.has_value());
    const auto& p = made->composed;
    const auto& r = made->plan.reflectives[0];
    auto strip = sim->reflective(r.reflective);
    ASSERT_TRUE(strip.has_value());
    const cv::Point2d s = p.sources[0].at;
    ASSERT_EQ(p.ghosts.size(), (*strip)->ghosts.size());
    // Each ghost's footprint: its sprite's half-size at the placement's scale.
    std::vector<cv::Rect> footprint;
    for (size_t i = 0; i < p.ghosts.size(); ++i) {
      const double half = ((*strip)->ghosts[i].patch.cols / 2.0) * r.scale + 2;
      footprint.emplace_back(int(std::floor(p.ghosts[i].at.x - half)), int(std::floor(p.ghosts[i].at.y - half)),
                             int(2 * half + 2), int(2 * half + 2));
    }
    for (size_t i = 0; i < p.ghosts.size(); ++i) {
      const auto& g = p.ghosts[i];
      ASSERT_TRUE(g.centrosymmetric);
      EXPECT_LT(cv::norm(g.at - (c + g.k * (c - s))), 1e-6);  // the record says what the rule says
      bool alone = (footprint[i] & cv::Rect(0, 0, 512, 512)) == footprint[i];
      for (size_t j = 0; j < p.ghosts.size(); ++j)
        alone = alone && (j == i || (footprint[i] & footprint[j]).area() == 0);
      if (!alone) continue;  // overlapping ghosts (a source near the centre) have no centroid of their own
      cv::Mat y;
      cv::transform(p.reflective(footprint[i]), y, cv::Matx13f(1, 1, 1));
      const cv::Moments m = cv::moments(y, false);
      ASSERT_GT(m.m00, 0);
      const cv::Point2d centroid(footprint[i].x + m.m10 / m.m00, footprint[i].y + m.m01 / m.m00);
      EXPECT_LT(distance_to_line(centroid, s, c), 1.0) << "item " << item << " ghost " << i;
      EXPECT_LT(cv::norm(centroid - g.at), 1.0) << "item " << item << " ghost " << i << " k " << g.k;
      ++measured;
    }
  }
  EXPECT_GE(measured, 6);
}

std::vector<double> similarities(Variant v) {
  auto ctx = open_context(sim_options(black_backgrounds(to_string(v)), v));
  std::vector<double> out;
  for (size_t item = 0; item < 8; ++item) {
    SynthReport report;
    auto made = ctx->make_pair(item, report);
    EXPECT_TRUE(made.has_value());
    const auto& plan = made->plan;
    for (size_t a = 0; a < plan.sources.size(); ++a)
      for (size_t b = a + 1; b < plan.sources.size(); ++b) {
        if (both_inside(plan, a, b)) out.push_back(flare_similarity(made->composed, plan, a, b));
      }
  }
  return out;
}

TEST(Synth, MrpFlaresShareOneTemplateMrFlaresDoNot) {
  const auto mrp = similarities(Variant::Mrp), mr = similarities(Variant::Mr);
  ASSERT_GE(mrp.size(), 3u);
  ASSERT_GE(mr.size(), 3u);
  for (double r : mrp) EXPECT_GE(r, 0.95);
  int dissimilar = 0;
  for (double r : mr) dissimilar += r < 0.95 ? 1 : 0;
  EXPECT_GE(dissimilar,
            static_cast<int>(mr.size()) - 1);  // two draws of one template at one rotation are the rare exception
}

TEST(Synth, WithoutLightSourceTheGtHoldsNoSourcePixels) {
  for (bool keep : {false, true}) {
    auto o = sim_options(black_backgrounds(keep ? "keep" : "wol"), Variant::Mr);
    o.keep_light_source = keep;
    auto ctx = open_context(o);
    SynthReport report;
    auto made = ctx->make_pair(3, report);
    ASSERT_TRUE(made.has_value());
    const auto& p = made->composed;
    ASSERT_GT(cv::countNonZero(p.mask), 10);
    cv::Mat added;
    cv::transform(cv::Mat(p.gt - p.background), added, cv::Matx13f(1, 1, 1));
    if (keep) {
      EXPECT_GT(cv::mean(added, p.mask)[0], 0.3);
    } else {
      double worst = 0;
      cv::minMaxLoc(cv::abs(added), nullptr, &worst);
      EXPECT_EQ(worst, 0.0);
    }
  }
}

std::map<std::string, std::string> item_files(const fs::path& root) {
  std::map<std::string, std::string> out;
  for (const char* dir : {"input", "gt", "flare", "mask", "meta"})
    for (const auto& e : fs::directory_iterator(root / dir)) {
      std::ifstream f(e.path(), std::ios::binary);
      out[std::string(dir) + "/" + e.path().filename().string()] = std::string(std::istreambuf_iterator<char>(f), {});
    }
  return out;
}

TEST(Synth, RunsAreDeterministicAndShardsUnionToTheWholeRun) {
  const fs::path bg = black_backgrounds("shards", 600);
  cv::Mat texture(600, 640, CV_8UC3);
  cv::randu(texture, 0, 60);
  cv::imwrite((bg / "texture.png").string(), texture);
  auto o = sim_options(bg, Variant::Mrp);
  o.count = 6;
  o.out = fresh_dir("whole_a");
  ASSERT_TRUE(run_synth(o).has_value());
  const auto whole = item_files(o.out);
  EXPECT_EQ(whole.size(), 30u);
  o.out = fresh_dir("whole_b");
  ASSERT_TRUE(run_synth(o).has_value());
  EXPECT_EQ(item_files(o.out), whole);
  o.out = fresh_dir("sharded");
  o.shard_count = 4;
  for (int i = 0; i < 4; ++i) {
    o.shard_index = i;
    ASSERT_TRUE(run_synth(o).has_value());
  }
  EXPECT_EQ(item_files(o.out), whole);
  auto again = run_synth(o);  // resuming a complete shard writes nothing
  ASSERT_TRUE(again.has_value());
  EXPECT_EQ(again->written, 0);
  EXPECT_EQ(again->already_complete, 1);
}

std::string file_text(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
}

TEST(Synth, MergeJoinsCompleteShardsIntoTheUnshardedManifestAndRefusesAnythingElse) {
  auto o = sim_options(black_backgrounds("merge", 600), Variant::Rp);
  o.count = 5;
  o.out = fresh_dir("merge_whole");
  ASSERT_TRUE(run_synth(o).has_value());
  const std::string whole = file_text(o.out / "manifest.json");
  o.out = fresh_dir("merge_sharded");
  o.shard_count = 3;
  for (int i = 0; i < 2; ++i) {
    o.shard_index = i;
    ASSERT_TRUE(run_synth(o).has_value());
  }
  auto r = merge_shards(o.out);
  ASSERT_FALSE(r.has_value());
  EXPECT_EQ(r.error().code, ErrorCode::BadInput);
  EXPECT_NE(r.error().message.find("--shard 2/3"), std::string::npos) << r.error().message;  // what to run
  EXPECT_FALSE(fs::exists(o.out / "manifest.json"));
  o.shard_index = 2;
  ASSERT_TRUE(run_synth(o).has_value());
  r = merge_shards(o.out);
  ASSERT_TRUE(r.has_value()) << r.error().message;
  EXPECT_EQ(r->shards, 3);
  EXPECT_EQ(r->items, 5);
  EXPECT_EQ(file_text(o.out / "manifest.json"), whole) << "the merge is the unsharded run's manifest, byte for byte";
  EXPECT_TRUE(merge_shards(o.out).has_value()) << "merging again is the same result";
  // A shard whose item lost its meta (a crash mid-item) is incomplete: re-run it.
  fs::remove(o.out / "manifest.json");
  fs::rename(o.out / "meta" / "000004.json", o.out / "meta-000004.json");
  r = merge_shards(o.out);
  ASSERT_FALSE(r.has_value());
  EXPECT_NE(r.error().message.find("000004"), std::string::npos) << r.error().message;
  fs::rename(o.out / "meta-000004.json", o.out / "meta" / "000004.json");
  // A shard made with another seed does not belong to this run.
  auto other = o;
  other.seed = o.seed + 1;
  other.shard_index = 1;
  other.out = fresh_dir("merge_other");
  ASSERT_TRUE(run_synth(other).has_value());
  fs::copy_file(other.out / "manifest-shard-1-of-3.json", o.out / "manifest-shard-1-of-3.json",
                fs::copy_options::overwrite_existing);
  r = merge_shards(o.out);
  ASSERT_FALSE(r.has_value());
  EXPECT_NE(r.error().message.find("seed"), std::string::npos) << r.error().message;
  EXPECT_EQ(merge_shards(fresh_dir("merge_empty")).error().code, ErrorCode::NotFound);
}

fs::path tiny_flare7k() {
  const fs::path root = fresh_dir("flare7k");
  fs::create_directories(root / "Scattering_Flare" / "Compound_Flare");
  fs::create_directories(root / "Scattering_Flare" / "Light_Source");
  fs::create_directories(root / "Reflective_Flare");
  for (int i = 0; i < 2; ++i) {
    cv::Mat compound(200, 200, CV_8UC3, cv::Scalar::all(0)), light = compound.clone();
    cv::GaussianBlur(cv::Mat(compound.size(), CV_8UC3, cv::Scalar::all(0)), compound, cv::Size(), 1);
    cv::circle(compound, {100, 100}, 40 + 10 * i, cv::Scalar(60, 80, 120), -1, cv::LINE_AA);
    cv::GaussianBlur(compound, compound, cv::Size(), 12);
    cv::line(compound, {20, 100}, {180, 100}, cv::Scalar(90, 90, 90), 2, cv::LINE_AA);
    cv::circle(light, {100, 100}, 6, cv::Scalar::all(255), -1, cv::LINE_AA);
    compound = cv::max(compound, light);
    const std::string name = "flare_" + std::to_string(i) + ".png";
    cv::imwrite((root / "Scattering_Flare" / "Compound_Flare" / name).string(), compound);
    cv::imwrite((root / "Scattering_Flare" / "Light_Source" / name).string(), light);
  }
  std::ofstream(root / "Scattering_Flare" / "Compound_Flare" / "broken.png") << "not a png";
  std::ofstream(root / "Scattering_Flare" / "Light_Source" / "broken.png")
      << "not a png";  // named, so paired: unreadable at draw time
  cv::Mat strip(60, 300, CV_8UC3, cv::Scalar::all(0));
  for (int x : {60, 150, 240}) cv::circle(strip, {x, 30}, 9, cv::Scalar(120, 200, 90), -1, cv::LINE_AA);
  cv::imwrite((root / "Reflective_Flare" / "ghosts.png").string(), strip);
  return root;
}

TEST(Synth, Flare7kFolderTemplatesPlaceCentrosymmetricallyAndSkipBrokenFiles) {
  const fs::path folder = tiny_flare7k();
  auto o = sim_options(black_backgrounds("folder"), Variant::Rp);
  o.scattering = o.reflective = folder.string();
  o.count = 6;
  o.out = fresh_dir("folder_out");
  auto r = run_synth(o);
  ASSERT_TRUE(r.has_value()) << r.error().message;
  EXPECT_EQ(r->written, 6);
  ASSERT_EQ(r->skipped.size(), 1u);  // broken.png, once, whichever item met it
  EXPECT_NE(r->skipped[0].file.find("broken.png"), std::string::npos);
  auto ctx = open_context(o);
  for (size_t item = 0; item < 6; ++item) {
    SynthReport report;
    auto made = ctx->make_pair(item, report);
    ASSERT_TRUE(made.has_value());
    const auto& p = made->composed;
    ASSERT_EQ(p.ghosts.size(), 1u);  // a folder strip: its centroid, placed at c + k0 (c - s)
    EXPECT_LT(distance_to_line(p.ghosts[0].at, p.sources[0].at, {255.5, 255.5}), 1e-6);
    EXPECT_GE(p.ghosts[0].k, 0.4);
    EXPECT_LE(p.ghosts[0].k, 1.0);
    EXPECT_NE(made->meta["templates"][0]["sha256"].get<std::string>().size(), 0u);
  }
}

// A template folder is read as Flare7K's loaders read it (basicsr/data/flare7k*_dataset.py): the same
// extensions, pairs by name, else by sorted index (Flare7K++) with a warning; a missing light source is an
// error naming the file, or with allow_missing a warning and the flare is never drawn.
TEST(Synth, TemplateFoldersPairLikeFlare7kAndNameWhatIsMissing) {
  const fs::path root = fresh_dir("f7k_rules");
  const fs::path compound = root / "Scattering_Flare" / "Compound_Flare",
                 light = root / "Scattering_Flare" / "Light_Source";
  fs::create_directories(compound);
  fs::create_directories(light);
  cv::Mat flare(64, 64, CV_8UC3, cv::Scalar::all(0)), source = flare.clone();
  cv::circle(flare, {32, 32}, 20, cv::Scalar::all(120), -1);
  cv::circle(source, {32, 32}, 4, cv::Scalar::all(255), -1);
  for (const char* n : {"f000.png", "f001.bmp", "f002.png"}) cv::imwrite((compound / n).string(), flare);
  for (const char* n : {"f000.png", "f001.bmp", "f002.png"}) cv::imwrite((light / n).string(), source);
  cv::imwrite((compound / "upper.PNG").string(), flare);  // Flare7K's glob is lower case: never read
  cv::imwrite((compound / "wide.tiff").string(), flare);  // .tif only
  auto by_name = open_template_source(root.string(), 16 << 20, true, false);
  ASSERT_TRUE(by_name.has_value()) << by_name.error().message;
  EXPECT_EQ((*by_name)->scattering_count(), 3u) << ".bmp read, .PNG and .tiff left out";
  ASSERT_EQ((*by_name)->warnings().size(), 1u);
  EXPECT_NE((*by_name)->warnings()[0].find("upper.PNG"), std::string::npos) << (*by_name)->warnings()[0];
  EXPECT_NE((*by_name)->warnings()[0].find("wide.tiff"), std::string::npos);
  fs::remove(compound / "upper.PNG");
  fs::remove(compound / "wide.tiff");

  // Other names, same count: sorted index, said.
  for (const char* n : {"f000.png", "f001.bmp", "f002.png"}) fs::remove(light / n);
  for (const char* n : {"l0.png", "l1.png", "l2.png"}) cv::imwrite((light / n).string(), source);
  auto by_index = open_template_source(root.string(), 16 << 20, true, false);
  ASSERT_TRUE(by_index.has_value()) << by_index.error().message;
  EXPECT_EQ((*by_index)->scattering_count(), 3u);
  ASSERT_EQ((*by_index)->warnings().size(), 1u);
  EXPECT_NE((*by_index)->warnings()[0].find("sorted index"), std::string::npos) << (*by_index)->warnings()[0];
  auto t = (*by_index)->scattering(1);
  ASSERT_TRUE(t.has_value()) << t.error().message;
  EXPECT_EQ(t->get()->id, "flare7k:f001.bmp");

  // A light source missing (counts differ): an error naming the flare, or left out with allow_missing.
  for (const char* n : {"l0.png", "l1.png", "l2.png"}) fs::remove(light / n);
  for (const char* n : {"f000.png", "f002.png"}) cv::imwrite((light / n).string(), source);
  auto missing = open_template_source(root.string(), 16 << 20, true, false);
  ASSERT_FALSE(missing.has_value());
  EXPECT_EQ(missing.error().code, ErrorCode::BadInput);
  EXPECT_NE(missing.error().message.find("f001.bmp"), std::string::npos) << missing.error().message;
  EXPECT_NE(missing.error().message.find("--allow-missing"), std::string::npos) << missing.error().message;
  auto allowed = open_template_source(root.string(), 16 << 20, true, false, true);
  ASSERT_TRUE(allowed.has_value()) << allowed.error().message;
  EXPECT_EQ((*allowed)->scattering_count(), 2u) << "left out, so never drawn in anyone's place";
  ASSERT_EQ((*allowed)->warnings().size(), 1u);
  EXPECT_NE((*allowed)->warnings()[0].find("f001.bmp"), std::string::npos);
}

TEST(Synth, BadInputIsRefusedBeforeAnyWork) {
  const fs::path empty = fresh_dir("empty");
  auto o = sim_options(empty, Variant::Base);
  o.out = fresh_dir("bad_out") / "never";
  auto r = run_synth(o);
  ASSERT_FALSE(r.has_value());
  EXPECT_EQ(r.error().code, ErrorCode::BadInput);
  o.backgrounds = black_backgrounds("small", 300);
  r = run_synth(o);
  ASSERT_FALSE(r.has_value());
  EXPECT_NE(r.error().message.find("larger than the backgrounds"), std::string::npos);
  o.size = 256;
  o.variant = Variant::Rp;
  o.reflective.clear();
  r = run_synth(o);
  ASSERT_FALSE(r.has_value());
  EXPECT_NE(r.error().message.find("needs reflective templates"), std::string::npos);
  EXPECT_FALSE(fs::exists(o.out));
}

}  // namespace
}  // namespace flarerig::synth
