// flarerig synth --backgrounds catalog:ROOT: the accepted pairs' GT captures of a sim-session dataset as
// backgrounds — listed once each in capture order, composed as linear light under the exposure law (the
// gt/ output is the normalised crop, encoded), recorded with capture id and hash, equal to a folder
// holding their sRGB encode (no second linearisation), deterministic across shards, and refused clearly
// when the catalogue has nothing to give.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <set>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "daemon/catalog/queries.h"
#include "daemon/synth/backgrounds.h"
#include "drivers/core/image_io.h"
#include "drivers/core/sha256.h"
#include "tests/unit/synth_catalog_fixture.h"

namespace flarerig::synth {
namespace fs = std::filesystem;
namespace {
using namespace synth_test;

class SynthBackgrounds : public SimCatalogSuite {};

struct GtRow {
  std::int64_t id = 0;
  std::string path, sha256;
};

// The catalogue's own answer: distinct GT captures of accepted pairs, by id.
std::vector<GtRow> accepted_gts(const fs::path& root) {
  auto cat = Catalog::open_read_only(root);
  EXPECT_TRUE(cat);
  std::vector<GtRow> out;
  if (!cat) return out;
  auto st = cat->db().prepare(
      "SELECT DISTINCT c.id, c.path, c.sha256 FROM pair p JOIN capture c ON c.id = p.gt_capture_id WHERE p.verdict = "
      "'accepted' ORDER BY c.id");
  EXPECT_TRUE(st);
  for (auto r = st->step(); r && *r; r = st->step())
    out.push_back({st->column_int(0), st->column_text(1), st->column_text(2)});
  return out;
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

nlohmann::json read_json(const fs::path& p) {
  std::ifstream f(p);
  return nlohmann::json::parse(f);
}

// The capture as the law normalises it, computed here from the file and the law's constants (not from
// the source under test): linear x clamp(target / P90(Y)), clipped at white.
cv::Mat normalised_capture(const fs::path& file, double* scale_out = nullptr) {
  auto img = load_linear_image(file);
  EXPECT_TRUE(img);
  cv::Mat lin = img->linear;
  if (lin.channels() == 1) cv::cvtColor(lin, lin, cv::COLOR_GRAY2BGR);
  cv::Mat y;
  cv::transform(lin, y, cv::Matx13f(0.0722f, 0.7152f, 0.2126f));
  std::vector<float> v(y.begin<float>(), y.end<float>());
  const size_t at = static_cast<size_t>(ExposureLaw::kPercentile * static_cast<double>(v.size()));
  std::nth_element(v.begin(), v.begin() + static_cast<long>(at), v.end());
  const double scale = std::clamp(ExposureLaw::kTarget / std::max<double>(v[at], ExposureLaw::kFloor),
                                  ExposureLaw::kMinScale, ExposureLaw::kMaxScale);
  if (scale_out) *scale_out = scale;
  cv::Mat out;
  lin.convertTo(out, CV_32FC3, scale);
  return cv::min(out, 1.0);
}

// 16-bit sRGB encode of a linear image (what a user's folder of "the same" backgrounds would hold).
cv::Mat srgb16(const cv::Mat& linear) {
  cv::Mat out(linear.size(), CV_16UC3);
  for (int y = 0; y < linear.rows; ++y)
    for (int x = 0; x < linear.cols; ++x)
      for (int c = 0; c < 3; ++c) {
        const double v = std::clamp<double>(linear.at<cv::Vec3f>(y, x)[c], 0.0, 1.0);
        const double e = v <= 0.0031308 ? 12.92 * v : 1.055 * std::pow(v, 1.0 / 2.4) - 0.055;
        out.at<cv::Vec3w>(y, x)[c] = static_cast<std::uint16_t>(std::lround(65535 * e));
      }
  return out;
}

double max_abs_diff(const cv::Mat& a, const cv::Mat& b) {
  double worst = 0;
  cv::minMaxLoc(cv::Mat(cv::abs(a - b)).reshape(1), nullptr, &worst);
  return worst;
}

TEST_F(SynthBackgrounds, TheCatalogueGivesEachAcceptedGtOnceInCaptureOrderAsNormalisedLinearLight) {
  const auto gts = accepted_gts(*root_);
  ASSERT_GE(gts.size(), 1u);
  auto cat = Catalog::open_read_only(*root_);
  ASSERT_TRUE(cat);
  const auto accepted = *cat->db().query_int("SELECT count(*) FROM pair WHERE verdict = 'accepted'");
  ASSERT_GT(accepted, static_cast<std::int64_t>(gts.size())) << "the fixture's GT serves several flare pairs";
  auto source = open_background_source(spec());
  ASSERT_TRUE(source) << source.error().message;
  ASSERT_EQ((*source)->count(), gts.size()) << "one background per GT capture, however many pairs it has";
  for (size_t i = 0; i < gts.size(); ++i) {
    auto bg = (*source)->load(i);
    ASSERT_TRUE(bg) << bg.error().message;
    EXPECT_EQ(bg->encoding, PixelEncoding::Linear);
    EXPECT_EQ(bg->record["capture_id"], gts[i].id);
    EXPECT_EQ(bg->record["path"], gts[i].path);
    EXPECT_EQ(bg->record["sha256"], gts[i].sha256);
    EXPECT_EQ(bg->record["encoding"], "linear");
    double scale = 0;
    const cv::Mat expected = normalised_capture(*root_ / gts[i].path, &scale);
    EXPECT_NEAR(bg->record["exposure"]["scale"].get<double>(), scale, 1e-9 * scale);
    std::printf("catalogue background: capture %lld, P%.0f(Y) = %.5f, mean Y = %.5f, scale %.2f\n",
                static_cast<long long>(gts[i].id), 100 * ExposureLaw::kPercentile,
                bg->record["exposure"]["percentile_luminance"].get<double>(),
                cv::mean(to_luminance(load_linear_image(*root_ / gts[i].path)->linear))[0], scale);
    EXPECT_GT(scale, 1.0) << "a night GT is lifted";
    ASSERT_EQ(bg->pixels.type(), CV_32FC3);
    EXPECT_LT(max_abs_diff(bg->pixels, expected), 1e-6);
  }
}

// The law on frames of known luminance: a dark night frame is lifted until its 90th percentile is middle
// grey, a black one stops at the clamp (six stops), a bright one comes down at most two stops.
TEST(SynthExposureLaw, TheLitTenthOfAFrameGoesToMiddleGreyWithinTheClamp) {
  cv::Mat night(100, 100, CV_32FC3, cv::Scalar::all(0.002));  // sky
  night(cv::Rect(0, 0, 100, 15)) = cv::Scalar::all(0.01);     // lit facades: 15 % of the frame
  night(cv::Rect(0, 0, 2, 2)) = cv::Scalar::all(1.0);         // a lamp core
  Exposure e = normalising_exposure(night);
  EXPECT_NEAR(e.percentile_luminance, 0.01, 1e-6);
  EXPECT_NEAR(e.scale, 18.0, 1e-3);
  e = normalising_exposure(cv::Mat(50, 50, CV_32FC3, cv::Scalar::all(0)));
  EXPECT_EQ(e.scale, ExposureLaw::kMaxScale);
  e = normalising_exposure(cv::Mat(50, 50, CV_32FC3, cv::Scalar::all(0.9)));
  EXPECT_EQ(e.scale, ExposureLaw::kMinScale);
}

// (a) + (b): w/oL, so gt/ is the background alone: the normalised GT crop, flipped, x gain, + noise,
// clipped, encoded with the item's curve — rebuilt here from the file and the meta, within 1 LSB.
TEST_F(SynthBackgrounds, GtOutputIsTheNormalisedCaptureCropEncodedAndTheMetaNamesTheCapture) {
  const auto gts = accepted_gts(*root_);
  auto o = sim_options(spec(), Variant::Rp);
  o.size = 192;
  o.count = 4;
  o.keep_light_source = false;
  o.out = fresh_dir("catbg_gt");
  auto r = run_synth(o);
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ(r->written, 4);
  EXPECT_TRUE(r->skipped.empty());
  const auto manifest = read_json(o.out / "manifest.json");
  EXPECT_EQ(manifest["backgrounds"], spec());
  EXPECT_EQ(manifest["background_files"], gts.size());
  for (int k = 0; k < 4; ++k) {
    char name[32];
    std::snprintf(name, sizeof name, "%06d", k);
    const auto meta = read_json(o.out / "meta" / (std::string(name) + ".json"));
    const auto& b = meta["background"];
    ASSERT_EQ(b["encoding"], "linear") << b.dump();
    const auto id = b["capture_id"].get<std::int64_t>();
    auto row = std::find_if(gts.begin(), gts.end(), [&](const GtRow& g) { return g.id == id; });
    ASSERT_NE(row, gts.end()) << "capture " << id << " is not an accepted pair's GT";
    EXPECT_EQ(b["path"], row->path);
    EXPECT_EQ(b["sha256"], row->sha256);
    EXPECT_EQ(*sha256_file(*root_ / row->path), b["sha256"].get<std::string>()) << "the recorded hash is the file's";

    double scale = 0;
    const cv::Mat capture = normalised_capture(*root_ / row->path, &scale);
    EXPECT_NEAR(b["exposure"]["scale"].get<double>(), scale, 1e-9 * scale);
    const auto& a = meta["augmentation"];
    const cv::Point crop(meta["background_crop"][0].get<int>(), meta["background_crop"][1].get<int>());
    cv::Mat bg = capture(cv::Rect(crop, cv::Size(o.size, o.size))).clone();
    if (a["flip_horizontal"].get<bool>()) cv::flip(bg, bg, 1);
    if (a["flip_vertical"].get<bool>()) cv::flip(bg, bg, 0);
    bg *= a["background_gain"].get<double>();
    if (a["noise_sigma"].get<double>() > 0) {
      cv::Mat noise(bg.size(), CV_32FC3);
      cv::RNG rng(a["noise_seed"].get<std::uint64_t>());
      rng.fill(noise, cv::RNG::NORMAL, 0.0, a["noise_sigma"].get<double>());
      bg += noise;
    }
    bg = cv::min(cv::max(bg, 0.0), 1.0);
    Transfer t;
    t.gamma = a["transfer"]["gamma"].get<double>();
    const cv::Mat expected = encode_8bit(bg, t);
    const cv::Mat written = cv::imread((o.out / "gt" / (std::string(name) + ".png")).string(), cv::IMREAD_UNCHANGED);
    ASSERT_EQ(written.size(), expected.size());
    cv::Mat diff;
    cv::absdiff(written, expected, diff);
    double worst = 0;
    cv::minMaxLoc(diff.reshape(1), nullptr, &worst);
    EXPECT_LE(worst, 1.0) << "item " << k << ": gt/ is the normalised GT crop, encoded";
    EXPECT_GT(cv::mean(written)[1], 4.0) << "item " << k << ": not a black backdrop";
    const cv::Mat input = cv::imread((o.out / "input" / (std::string(name) + ".png")).string(), cv::IMREAD_UNCHANGED);
    EXPECT_GT(cv::sum(input)[1], cv::sum(written)[1]) << "item " << k << ": the flare is added on top";
  }
}

// (c) A folder holding the sRGB encode (16-bit) of the same normalised captures, composed with
// --transfer srgb, gives the catalogue's composition: the linear path decodes nothing a second time.
// The control (the linear values written as if they were sRGB) shows how far off a double decode lands.
TEST_F(SynthBackgrounds, AFolderOfTheSrgbEncodeComposesAsTheCatalogueDoes) {
  const auto gts = accepted_gts(*root_);
  const fs::path folder = fresh_dir("catbg_srgb"), control = fresh_dir("catbg_twice");
  for (size_t i = 0; i < gts.size(); ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "gt_%03zu.png", i);  // name order = capture order
    const cv::Mat linear = normalised_capture(*root_ / gts[i].path);
    ASSERT_TRUE(cv::imwrite((folder / name).string(), srgb16(linear)));
    cv::Mat as_is;
    linear.convertTo(as_is, CV_16UC3, 65535.0);
    ASSERT_TRUE(cv::imwrite((control / name).string(), as_is));
  }
  auto cat_options = sim_options(spec(), Variant::Mrp);
  cat_options.size = 192;
  cat_options.srgb = true;
  auto folder_options = cat_options, control_options = cat_options;
  folder_options.backgrounds = folder;
  control_options.backgrounds = control;
  auto from_catalog = open_context(cat_options), from_folder = open_context(folder_options),
       twice = open_context(control_options);
  ASSERT_TRUE(from_catalog && from_folder && twice);
  for (size_t k = 0; k < 4; ++k) {
    SynthReport report;
    auto a = from_catalog->make_pair(k, report), b = from_folder->make_pair(k, report), c = twice->make_pair(k, report);
    ASSERT_TRUE(a && b && c);
    EXPECT_EQ(a->composed.crop_origin, b->composed.crop_origin);
    EXPECT_LT(max_abs_diff(a->composed.background, b->composed.background), 2e-4) << "item " << k;
    EXPECT_LT(max_abs_diff(a->composed.input, b->composed.input), 2e-4) << "item " << k;
    EXPECT_LT(max_abs_diff(a->composed.gt, b->composed.gt), 2e-4) << "item " << k;
    EXPECT_GT(max_abs_diff(a->composed.background, c->composed.background), 0.02)
        << "item " << k << ": decoding linear pixels again is visibly wrong";
    EXPECT_TRUE(report.skipped.empty());
  }
}

TEST_F(SynthBackgrounds, ShardsUnionToTheWholeRunWithCatalogueBackgrounds) {
  auto o = sim_options(spec(), Variant::Mrp);
  o.size = 192;
  o.count = 6;
  o.out = fresh_dir("catbg_whole");
  ASSERT_TRUE(run_synth(o).has_value());
  const auto whole = item_files(o.out);
  EXPECT_EQ(whole.size(), 30u);
  o.out = fresh_dir("catbg_sharded");
  o.shard_count = 3;
  for (int i = 0; i < 3; ++i) {
    o.shard_index = i;
    ASSERT_TRUE(run_synth(o).has_value());
  }
  EXPECT_EQ(item_files(o.out), whole);
}

// Two more GTs in a copy of the dataset: one a copy of the file (usable), one whose file is gone
// (skipped, listed with its reason, the next capture stands in); later its file comes back changed.
TEST_F(SynthBackgrounds, AMissingOrChangedGtIsSkippedAndListedTheNextOneStandsIn) {
  const fs::path root = fresh_dir("catbg_missing");
  fs::copy(*root_, root, fs::copy_options::recursive | fs::copy_options::overwrite_existing);
  const auto gts = accepted_gts(root);
  ASSERT_EQ(gts.size(), 1u) << "the fixture: one scene, one GT";
  const fs::path original = root / gts[0].path;
  const std::string copy_path = fs::path(gts[0].path).replace_filename("gt-copy.png").string();
  const std::string gone_path = fs::path(gts[0].path).replace_filename("gt-gone.png").string();
  fs::copy_file(original, root / copy_path);
  {
    auto cat = Catalog::open(root);
    ASSERT_TRUE(cat);
    auto& db = cat->db();
    const auto pairs = *db.query_int("SELECT count(*) FROM pair WHERE verdict = 'accepted'");
    ASSERT_GE(pairs, 3);
    const std::string g = std::to_string(gts[0].id);
    for (const auto& [path, nth] : {std::pair{copy_path, 1}, std::pair{gone_path, 2}}) {
      ASSERT_TRUE(db.exec("CREATE TEMP TABLE t AS SELECT * FROM capture WHERE id = " + g));
      ASSERT_TRUE(db.exec("UPDATE t SET id = (SELECT max(id) + 1 FROM capture), seq = seq + 100 + " +
                          std::to_string(nth) + ", path = '" + path + "'"));
      ASSERT_TRUE(db.exec("INSERT INTO capture SELECT * FROM t"));
      ASSERT_TRUE(db.exec("DROP TABLE t"));
      ASSERT_TRUE(
          db.exec("UPDATE pair SET gt_capture_id = (SELECT max(id) FROM capture) WHERE id = (SELECT id FROM pair WHERE "
                  "verdict = 'accepted' "
                  "ORDER BY id LIMIT 1 OFFSET " +
                  std::to_string(nth) + ")"));
    }
  }
  const auto three = accepted_gts(root);
  ASSERT_EQ(three.size(), 3u);
  EXPECT_EQ(three[2].path, gone_path);
  auto o = sim_options("catalog:" + root.string(), Variant::Base);
  o.size = 192;
  o.count = 12;
  o.out = fresh_dir("catbg_missing_out");
  auto r = run_synth(o);
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ(r->written, 12);
  ASSERT_EQ(r->skipped.size(), 1u);
  EXPECT_EQ(r->skipped[0].file, (root / gone_path).string());
  EXPECT_NE(r->skipped[0].reason.find("missing"), std::string::npos) << r->skipped[0].reason;
  const auto manifest = read_json(o.out / "manifest.json");
  ASSERT_EQ(manifest["skipped"].size(), 1u);
  EXPECT_EQ(manifest["skipped"][0]["file"], (root / gone_path).string());
  std::set<std::int64_t> used;
  for (int k = 0; k < 12; ++k) {
    char name[32];
    std::snprintf(name, sizeof name, "%06d.json", k);
    used.insert(read_json(o.out / "meta" / name)["background"]["capture_id"].get<std::int64_t>());
  }
  EXPECT_FALSE(used.contains(three[2].id));
  EXPECT_TRUE(used.contains(three[0].id) && used.contains(three[1].id)) << "12 items over 2 usable GTs";

  // The file comes back with other bytes than catalogued: skipped as changed.
  cv::Mat other = cv::imread(original.string(), cv::IMREAD_UNCHANGED);
  other.data[0] ^= 1;
  ASSERT_TRUE(cv::imwrite((root / gone_path).string(), other));
  o.out = fresh_dir("catbg_changed_out");
  r = run_synth(o);
  ASSERT_TRUE(r) << r.error().message;
  ASSERT_EQ(r->skipped.size(), 1u);
  EXPECT_NE(r->skipped[0].reason.find("SHA-256"), std::string::npos) << r->skipped[0].reason;
  fs::remove_all(root);
}

// (d) and the other refusals, before any work.
TEST_F(SynthBackgrounds, AnEmptyOrMissingCatalogueOrATooLargeSizeIsRefusedBeforeAnyWork) {
  const fs::path empty = fresh_dir("catbg_empty");
  ASSERT_TRUE(Catalog::open(empty));  // a fresh catalogue: no pair at all
  auto o = sim_options("catalog:" + empty.string(), Variant::Base);
  o.out = fresh_dir("catbg_refused") / "never";
  auto r = run_synth(o);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::BadInput);
  EXPECT_NE(r.error().message.find("has no accepted pair"), std::string::npos) << r.error().message;
  EXPECT_NE(r.error().message.find("--backgrounds DIR"), std::string::npos) << r.error().message;
  EXPECT_FALSE(fs::exists(o.out));
  o.backgrounds = "catalog:" + (empty / "nowhere").string();
  r = run_synth(o);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::NotFound);
  EXPECT_NE(r.error().message.find("no catalogue at"), std::string::npos) << r.error().message;
  o.backgrounds = spec();
  o.size = 512;  // the sim GTs are 384x256
  r = run_synth(o);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::BadInput);
  EXPECT_NE(r.error().message.find("is larger than the backgrounds"), std::string::npos) << r.error().message;
  EXPECT_FALSE(fs::exists(o.out));
  fs::remove_all(empty);
}

}  // namespace
}  // namespace flarerig::synth
