// CaptureKind: the capture protocol of DESIGN.md as a session kind on the engine core.
//
//   CLEAN --confirm--> POSITION --confirm--> GT shots --> DEGRADE --confirm kind--> SHOOT (each checked)
//   SHOOT rejected --> retake | skip | regt;  series done --> next degradation, closing GT, next scene, done
//
// Every decision reads the cursor; every step hands the core the advanced cursor (plan.h's protocol
// arithmetic) with its rows, and memory (GT cache, sim lens) follows in adopt() after the commit.
#pragma once
#include <filesystem>
#include <memory>
#include <optional>
#include <string>

#include <opencv2/core.hpp>

#include "daemon/analysis/light_sources.h"
#include "daemon/catalog/progress.h"
#include "daemon/engine/kinds/capture/plan.h"
#include "daemon/engine/session_kind.h"
#include "drivers/camera.h"
#include "drivers/lens_operator.h"

namespace flarerig {

class CaptureKind final : public SessionKind {
 public:
  // Opens and locks the camera and returns the kind with its opening step (session row + first cursor).
  static Result<std::pair<std::unique_ptr<CaptureKind>, Step>> begin(Catalog& catalog, Camera& camera,
                                                                     LensOperator& lens, const SessionPlan& plan);
  // The open session of the catalogue, as it was committed (the sim lens replays the scene).
  static Result<std::unique_ptr<CaptureKind>> restore(Catalog& catalog, Camera& camera, LensOperator& lens,
                                                      const SessionProgress& open);

  std::string name() const override { return "capture"; }
  std::string restored_event() const override { return "session_restored"; }
  RowId session_id() const override { return session_id_; }
  Status persist(Catalog& catalog, const std::string& state, const nlohmann::json& cursor) override;
  Activity activity() const override { return activity_of(cursor_); }
  DurableCursor cursor() const override { return cursor_; }
  Status prepare_devices() override;
  void release_devices() override { camera_.close(); }
  void watch(const Interrupt* interrupt) override { camera_.watch(interrupt); }
  Result<Step> work() override;
  Result<Step> answer(const std::string& method, const nlohmann::json& params) override;
  std::function<Status(Catalog&, Step&)> abort_write() override;
  nlohmann::json prompt(EngineState state, const std::string& fault) const override;
  nlohmann::json progress() const override { return progress_of(cursor_); }
  nlohmann::json status() const override;

  static Activity activity_of(const Cursor& c);

 private:
  CaptureKind(Catalog& catalog, Camera& camera, LensOperator& lens, SessionPlan plan)
      : catalog_(catalog), camera_(camera), lens_(lens), plan_(std::move(plan)) {}
  Result<Step> confirm(const nlohmann::json& params);
  Result<Step> shoot_gt();
  Result<Step> shoot_flare();
  struct PendingCheck {
    StaticCheckResult result;
    std::vector<LightSource> sources;
  };
  // The pending frame (decoded from `file` when `frame` is empty) against the GT, and its light sources.
  // Runs on the check's thread: reads only the GT and its arguments.
  Result<PendingCheck> check_pending(const std::filesystem::path& file, cv::Mat frame,
                                     const ExposureSettings& exposure) const;
  Result<Step> shoot_closing_gt();
  static Result<cv::Mat> check_input(const std::filesystem::path& file, const cv::Mat& in_memory);
  Step advance_to(const Cursor& next);  // a step with the cursor, its activity and the announcements
  Status load_gt();
  // The sensor's noise from the newest sensor calibration of this camera at the locked ISO, if any (the
  // static check then weighs pixels by it instead of measuring each frame's own).
  Status load_sensor_noise();
  StaticCheckOptions check_options() const;
  nlohmann::json progress_of(const Cursor& c) const;
  std::string scene_dir(const Cursor& c) const;

  Catalog& catalog_;
  Camera& camera_;
  LensOperator& lens_;
  SessionPlan plan_;
  Cursor cursor_;
  RowId session_id_ = 0;
  ExposureSettings settings_;      // the locked settings
  bool settings_checked_ = false;  // locked and read back for this GT series
  SensorNoise sensor_noise_;       // measured = false: no sensor calibration for this camera and ISO
  cv::Mat gt_linear_;              // the series' GT as the check reads it (check_input: luminance)
  ExposureSettings gt_exposure_;
  // The pending shot's pixels when the camera handed them over (the sim), by capture id; otherwise the
  // check's thread decodes the file (always after a restart).
  std::int64_t pending_cached_id_ = 0;
  cv::Mat pending_linear_;
  nlohmann::json last_shot_ = nullptr;
  // The session's tally, for the summary at the end (counted from the catalogue when asked).
  nlohmann::json summary() const;
};

}  // namespace flarerig
