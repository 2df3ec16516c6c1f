// The catalogued reflective pair (issue #15): a sim multi-view sequence run on the engine, its reference
// view fused and catalogued — the row's hashes are the files', a second fusion is refused — and, on a sim
// sequence with a ghost-free truth catalogued by hand, the catalogued ground truth measurably ghost-free.
#include <filesystem>
#include <fstream>

#include <unistd.h>

#include <gtest/gtest.h>

#include "daemon/catalog/fused_ground_truth.h"
#include "daemon/catalog/reflective_pair_store.h"
#include "daemon/catalog/verify.h"
#include "daemon/catalog/view_store.h"
#include "drivers/core/image_io.h"
#include "drivers/core/sha256.h"
#include "mocks/sim/multiview_sequence.h"
#include "tests/unit/engine_rig.h"

namespace flarerig {
namespace {

namespace fs = std::filesystem;

struct TempRoot {
  fs::path path = fs::temp_directory_path() / ("flarerig-rp-" + std::to_string(::getpid()) + "-" +
                                               ::testing::UnitTest::GetInstance()->current_test_info()->name());
  TempRoot() { fs::remove_all(path); }
  ~TempRoot() { fs::remove_all(path); }
};

MultiviewPlan sim_slider_plan(int views) {
  MultiviewPlan p;
  p.operator_name = "ana";
  p.views = views;
  p.slider = "sim";
  p.step_mm = 40;
  return p;
}

std::string file_hash(const fs::path& p) {
  auto h = sha256_file(p);
  return h ? *h : "(" + h.error().message + ")";
}

TEST(ReflectivePair, ASimSequenceIsFusedAndCataloguedOnce) {
  TempRoot root;
  EngineRig r(root.path, "");
  ASSERT_TRUE(r.multiview(sim_slider_plan(4)));
  r.run_to_end();
  ASSERT_EQ(r.state(), EngineState::Done);

  auto p = catalog_reflective_pair(r.catalog(), 1, std::nullopt);
  ASSERT_TRUE(p) << p.error().describe();
  const ReflectivePairRow& row = p->row;
  EXPECT_EQ(row.view_idx, 2) << "the middle of 4 views";
  EXPECT_EQ(row.views_fused, 4);
  EXPECT_EQ(row.fused_path, "fused/sequence-0001/fused-02.tiff");
  EXPECT_EQ(row.estimator, "median");
  EXPECT_EQ(row.fused_sha256, file_hash(root.path / row.fused_path));
  EXPECT_EQ(row.support_sha256, file_hash(root.path / row.support_path));
  EXPECT_EQ(row.report_sha256, file_hash(root.path / row.report_path));
  EXPECT_GT(row.mean_support, 1.0);
  EXPECT_LE(row.mean_support, 4.0);
  // The slider scene's clean lens shows no ghost lines at this size: no centre, and the row says so.
  EXPECT_EQ(row.centre.has_value(), p->fusion.lens_source != "none") << p->fusion.lens_source;
  EXPECT_EQ(
      r.count("SELECT count(*) FROM reflective_pair p JOIN view_capture v ON v.capture_id = p.reference_capture_id "
              "WHERE v.view_idx = 2 AND v.accepted = 1 AND p.views_fused = 4"),
      1);
  EXPECT_EQ(r.count("SELECT count(*) FROM event WHERE kind = 'reflective_pair'"), 1);
  auto fused = load_linear_image(root.path / row.fused_path);
  ASSERT_TRUE(fused);
  EXPECT_EQ(cv::norm(fused->linear, p->fusion.fused, cv::NORM_INF), 0.0);

  // What the catalogue lists is what was catalogued.
  auto listed = list_reflective_pairs(r.catalog());
  ASSERT_TRUE(listed);
  ASSERT_EQ(listed->size(), 1u);
  EXPECT_EQ(to_json(listed->front()), to_json(row));

  // A second fusion of the same reference is refused and replaces nothing.
  auto again = catalog_reflective_pair(r.catalog(), 1, 2);
  ASSERT_FALSE(again);
  EXPECT_EQ(again.error().code, ErrorCode::BadInput);
  EXPECT_NE(again.error().message.find("already fused: reflective pair 1"), std::string::npos) << again.error().message;
  EXPECT_EQ(file_hash(root.path / row.fused_path), row.fused_sha256);
  EXPECT_EQ(r.count("SELECT count(*) FROM reflective_pair"), 1);

  // Another view of the same sequence is a pair of its own.
  auto other = catalog_reflective_pair(r.catalog(), 1, 0);
  ASSERT_TRUE(other) << other.error().describe();
  EXPECT_EQ(other->row.fused_path, "fused/sequence-0001/fused-00.tiff");
  EXPECT_EQ(r.count("SELECT count(*) FROM reflective_pair"), 2);

  // catalog verify re-hashes the fused files with the captures and names what no row names under fused/.
  auto clean = verify_dataset(r.catalog(), 1);
  ASSERT_TRUE(clean) << clean.error().describe();
  EXPECT_TRUE(clean->ok()) << clean->to_json().dump();
  EXPECT_EQ(clean->files_checked, 4 + 2 * 3);
  { std::ofstream(root.path / row.support_path, std::ios::app) << 'x'; }
  { std::ofstream(root.path / "fused" / "stray.tiff") << 'x'; }
  auto spoiled = verify_dataset(r.catalog(), 1);
  ASSERT_TRUE(spoiled);
  EXPECT_EQ(spoiled->altered, std::vector<std::string>{row.support_path});
  EXPECT_EQ(spoiled->orphans, std::vector<std::string>{"fused/stray.tiff"});
}

TEST(ReflectivePair, BadInputIsRefusedBeforeAnyFileIsWritten) {
  TempRoot root;
  EngineRig r(root.path, "");
  auto unknown = catalog_reflective_pair(r.catalog(), 9, std::nullopt);
  ASSERT_FALSE(unknown);
  EXPECT_EQ(unknown.error().code, ErrorCode::NotFound);
  EXPECT_NE(unknown.error().message.find("no multi-view sequence 9"), std::string::npos) << unknown.error().message;

  ASSERT_TRUE(r.multiview(sim_slider_plan(3)));
  auto running = catalog_reflective_pair(r.catalog(), 1, std::nullopt);
  ASSERT_FALSE(running);
  EXPECT_EQ(running.error().code, ErrorCode::BadInput);
  EXPECT_NE(running.error().message.find("not done"), std::string::npos) << running.error().message;

  r.run_to_end();
  ASSERT_EQ(r.state(), EngineState::Done);
  auto out_of_range = catalog_reflective_pair(r.catalog(), 1, 3);
  ASSERT_FALSE(out_of_range);
  EXPECT_EQ(out_of_range.error().code, ErrorCode::BadInput);
  EXPECT_NE(out_of_range.error().message.find("view 4 is not an accepted view of sequence 1 (views 1 to 3)"),
            std::string::npos)
      << out_of_range.error().message;
  auto missing = catalog_reflective_pair(r.catalog(), 2, std::nullopt);
  ASSERT_FALSE(missing);
  EXPECT_NE(missing.error().message.find("its sequences: 1"), std::string::npos) << missing.error().message;
  EXPECT_FALSE(fs::exists(root.path / "fused"));
  EXPECT_EQ(r.count("SELECT count(*) FROM reflective_pair"), 0);
}

// A sim sequence (ghost-free truth known) catalogued as the engine would: session, scene, view captures
// with their files and hashes, the sequence done.
class CataloguedSimSequence : public ::testing::Test {
 protected:
  void SetUp() override {
    sim::SequenceSpec spec;
    spec.size = {512, 384};
    spec.views = 5;
    spec.step_px = 30;
    sequence_ = sim::render_sequence(spec);
    auto c = Catalog::open(root_.path);
    ASSERT_TRUE(c) << c.error().describe();
    catalog_.emplace(std::move(*c));
  }

  // Catalogues the first `accepted` views of the sim sequence as a done sequence of `views_planned`.
  RowId catalogue(int views_planned, int accepted) {
    Catalog& c = *catalog_;
    auto session = c.create_session("ana", "sim sequence", "{}", std::nullopt, std::nullopt);
    EXPECT_TRUE(session);
    auto scene = c.add_scene(*session, 0, "sim sequence");
    EXPECT_TRUE(scene);
    auto seq = create_view_sequence(c, *session, *scene, views_planned, 40, "sim", "{}");
    EXPECT_TRUE(seq) << seq.error().describe();
    for (int i = 0; i < accepted; ++i) {
      const fs::path rel =
          fs::path("sessions") / ("s" + std::to_string(*session)) / "views" / ("view-" + std::to_string(i) + ".tiff");
      fs::create_directories((root_.path / rel).parent_path());
      EXPECT_TRUE(write_fused_image(root_.path / rel, sequence_.views[static_cast<size_t>(i)]));
      CaptureRow row;
      row.scene_id = *scene;
      row.kind = "view";
      row.seq = i;
      row.path = rel.generic_string();
      row.sha256 = file_hash(root_.path / rel);
      row.bytes = static_cast<std::int64_t>(fs::file_size(root_.path / rel));
      row.width = sequence_.views[0].cols;
      row.height = sequence_.views[0].rows;
      row.exposure = sequence_.settings;
      row.captured_at = utc_now_iso8601();
      auto id = c.insert_capture(row);
      EXPECT_TRUE(id) << id.error().describe();
      EXPECT_TRUE(insert_view_take(c, {*id, *seq, i, 0, 40.0 * i, 100.0, true}));
    }
    EXPECT_TRUE(save_view_sequence_state(c, *seq, "done", "{}"));
    return *seq;
  }

  TempRoot root_;
  sim::SimSequence sequence_;
  std::optional<Catalog> catalog_;
};

TEST_F(CataloguedSimSequence, TheCataloguedGroundTruthIsGhostFree) {
  const RowId seq = catalogue(5, 5);
  auto p = catalog_reflective_pair(*catalog_, seq, std::nullopt);
  ASSERT_TRUE(p) << p.error().describe();
  EXPECT_EQ(p->row.view_idx, sequence_.reference);
  auto fused = load_linear_image(root_.path / p->row.fused_path);
  ASSERT_TRUE(fused);
  const sim::FusionScore score = sim::score_fusion(sequence_, fused->linear);
  std::printf(
      "catalogued fused GT: PSNR in the ghosts %.1f -> %.1f dB, outside %.1f -> %.1f dB, residual ghost energy %.3f\n",
      score.psnr_ghost_before, score.psnr_ghost_after, score.psnr_outside_before, score.psnr_outside_after,
      score.residual_ghost_energy);
  EXPECT_GE(score.psnr_ghost_after, score.psnr_ghost_before + 10);
  // 90 % of the ghosts' excess flux gone (measured: 5.7 % left at 512 x 384, 30 px apart; test_multiview_fusion
  // holds 5 % on the larger 1024 x 683 sequence, 45 px apart).
  EXPECT_LT(std::abs(score.residual_ghost_energy), 0.10);
  EXPECT_GE(score.psnr_outside_after, score.psnr_outside_before - 0.5);
  ASSERT_TRUE(p->row.centre);
  EXPECT_LT(cv::norm(*p->row.centre - sequence_.world.ghost_centre()), 3.0) << *p->row.centre;
}

TEST_F(CataloguedSimSequence, FewerThanThreeAcceptedViewsAreRefused) {
  const RowId seq = catalogue(3, 2);
  auto p = catalog_reflective_pair(*catalog_, seq, std::nullopt);
  ASSERT_FALSE(p);
  EXPECT_EQ(p.error().code, ErrorCode::BadInput);
  EXPECT_NE(p.error().message.find("2 accepted view(s): fusion needs at least 3"), std::string::npos)
      << p.error().message;
}

// The row cannot be inserted (a trigger refuses it here): the files the fusion wrote are not left behind.
TEST_F(CataloguedSimSequence, ARowThatCannotBeInsertedLeavesNoFiles) {
  const RowId seq = catalogue(3, 3);
  ASSERT_TRUE(catalog_->db().exec(
      "CREATE TEMP TRIGGER refuse BEFORE INSERT ON reflective_pair BEGIN SELECT RAISE(ABORT, 'disk full'); END"));
  auto p = catalog_reflective_pair(*catalog_, seq, std::nullopt);
  ASSERT_FALSE(p);
  EXPECT_NE(p.error().message.find("disk full"), std::string::npos) << p.error().message;
  EXPECT_NE(p.error().message.find("the files it wrote were removed"), std::string::npos) << p.error().message;
  EXPECT_TRUE(fs::is_empty(root_.path / "fused" / fused_directory_name(seq)));
  EXPECT_EQ(*catalog_->db().query_int("SELECT count(*) FROM reflective_pair"), 0);
  ASSERT_TRUE(catalog_->db().exec("DROP TRIGGER temp.refuse"));
  auto retried = catalog_reflective_pair(*catalog_, seq, std::nullopt);
  EXPECT_TRUE(retried) << "nothing was left to refuse the retry: " << retried.error().describe();
}

// The schema's own guard: a reflective pair's reference is an accepted view of its sequence.
TEST_F(CataloguedSimSequence, TheSchemaRefusesAReferenceThatIsNotAnAcceptedViewOfTheSequence) {
  const RowId seq = catalogue(3, 3);
  auto st = catalog_->db().prepare(
      "INSERT INTO reflective_pair(sequence_id, reference_capture_id, view_idx, fused_path, fused_sha256, "
      "support_path, support_sha256, "
      "report_path, report_sha256, views_fused, estimator, mean_support, unsupported_pixels, created_at) "
      "VALUES (?1, ?2, ?3, 'fused/x.tiff', ?4, 'fused/x.png', ?4, 'fused/x.json', ?4, 3, 'median', 2.5, 0, 'now')");
  ASSERT_TRUE(st);
  st->bind(1, seq).bind(2, 1).bind(3, 1).bind(4, std::string(64, 'a'));  // capture 1 is view 0, not view 1
  auto s = st->run();
  ASSERT_FALSE(s);
  EXPECT_NE(s.error().message.find("accepted view capture of its sequence"), std::string::npos) << s.error().message;
}

}  // namespace
}  // namespace flarerig
