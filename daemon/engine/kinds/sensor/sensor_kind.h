// SensorKind: a sensor calibration as a session kind on the engine core.
//
//   CAP LENS (operator) --> darks, one per step --> LIGHT PANEL (operator) --> flat pairs up the ladder,
//   one frame per step --> the analysis step (black level, read noise, gain, hot pixels, PTC) --> done
//
// At the night's settings, as the camera lock holds them (the flats change only the shutter). The
// cursor (phase, frame) is the truth; the lens operator is told what covers the lens after each confirm
// and again on restore.
#pragma once
#include <memory>
#include <string>

#include "daemon/engine/kinds/sensor/sensor_plan.h"
#include "daemon/engine/session_kind.h"
#include "drivers/camera.h"
#include "drivers/lens_operator.h"

namespace flarerig {

class SensorKind final : public SessionKind {
 public:
  static Result<std::pair<std::unique_ptr<SensorKind>, Step>> begin(Catalog& catalog, Camera& camera,
                                                                    LensOperator& lens, const SensorPlan& plan);
  static Result<std::unique_ptr<SensorKind>> restore(Catalog& catalog, Camera& camera, LensOperator& lens, RowId id,
                                                     RowId session_id, const SensorPlan& plan,
                                                     const SensorCursor& cursor);
  ~SensorKind() override;

  std::string name() const override { return "sensor"; }
  RowId session_id() const override { return session_id_; }
  Status persist(Catalog& catalog, const std::string& state, const nlohmann::json& cursor) override;
  Activity activity() const override { return activity_of(cursor_); }
  DurableCursor cursor() const override { return cursor_; }
  Status prepare_devices() override;
  void release_devices() override { camera_.close(); }
  void watch(const Interrupt* interrupt) override { camera_.watch(interrupt); }
  Result<Step> work() override;
  Result<Step> answer(const std::string& method, const nlohmann::json& params) override;
  void on_end() override;
  nlohmann::json prompt(EngineState state, const std::string& fault) const override;
  nlohmann::json progress() const override { return progress_of(cursor_); }
  nlohmann::json status() const override;
  nlohmann::json event_tags() const override { return {{"sensor_calibration_id", id_}}; }

  static Activity activity_of(const SensorCursor& c);

 private:
  SensorKind(Catalog& catalog, Camera& camera, LensOperator& lens, SensorPlan plan)
      : catalog_(catalog), camera_(camera), lens_(lens), plan_(std::move(plan)) {}
  Result<Step> shoot();
  Result<Step> analyse();
  void cover_for(const SensorCursor& c);  // tells the lens operator what the cursor's phase has on the lens
  nlohmann::json progress_of(const SensorCursor& c) const;
  std::string frames_dir() const;

  Catalog& catalog_;
  Camera& camera_;
  LensOperator& lens_;
  SensorPlan plan_;
  SensorCursor cursor_;
  RowId id_ = 0, session_id_ = 0;
  bool lens_session_ = false;
  nlohmann::json last_frame_ = nullptr, result_ = nullptr;
};

}  // namespace flarerig
