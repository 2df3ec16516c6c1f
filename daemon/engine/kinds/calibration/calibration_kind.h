// CalibrationKind: a PSF similarity calibration run as a session kind on the engine core.
//
//   per grid point: move + settle, dark (source off), bracket (source on) — one frame per step
//   after the last frame: the analysis step (report files, metrics) --> done
//
// The cursor (point, slot, analysed) is the truth; where the plate stands and whether the LED is lit
// are device state, forgotten after a fault or a restart (the run re-homes and moves back).
#pragma once
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "daemon/catalog/calibration_store.h"
#include "daemon/engine/kinds/calibration/calibration_plan.h"
#include "daemon/engine/session_kind.h"
#include "drivers/camera.h"
#include "drivers/lens_operator.h"
#include "drivers/plate.h"

namespace flarerig {

class CalibrationKind final : public SessionKind {
 public:
  // `plate` may be null: the rig has no plate, and begin() says so.
  static Result<std::pair<std::unique_ptr<CalibrationKind>, Step>> begin(Catalog& catalog, Camera& camera, Plate* plate,
                                                                         LensOperator& lens,
                                                                         const CalibrationPlan& plan);
  static Result<std::unique_ptr<CalibrationKind>> restore(Catalog& catalog, Camera& camera, Plate* plate,
                                                          LensOperator& lens, const CalibrationRunRow& open);

  ~CalibrationKind() override;
  std::string name() const override { return "calibration"; }
  RowId session_id() const override { return session_id_; }
  Status persist(Catalog& catalog, const std::string& state, const nlohmann::json& cursor) override;
  Activity activity() const override { return cursor_.analysed ? Activity::Finished : Activity::Work; }
  DurableCursor cursor() const override { return cursor_; }
  Status prepare_devices() override;
  void release_devices() override;
  void watch(const Interrupt* interrupt) override;
  Result<Step> work() override;
  Result<Step> answer(const std::string& method, const nlohmann::json&) override;
  void on_end() override;
  nlohmann::json prompt(EngineState state, const std::string& fault) const override;
  nlohmann::json progress() const override { return progress_of(cursor_); }
  nlohmann::json status() const override;
  nlohmann::json event_tags() const override;

 private:
  CalibrationKind(Catalog& catalog, Camera& camera, Plate* plate, LensOperator& lens, CalibrationPlan plan);
  Result<Step> shoot_frame();
  Result<Step> analyse();
  nlohmann::json progress_of(const CalibrationCursor& c) const;
  std::string run_dir() const;

  Catalog& catalog_;
  Camera& camera_;
  Plate* plate_;
  LensOperator& lens_;
  CalibrationPlan plan_;
  std::vector<PlatePoint> positions_;
  CalibrationCursor cursor_;
  RowId run_id_ = 0, session_id_ = 0;
  ExposureSettings base_;
  bool positioned_ = false;    // device state: the plate is at positions_[cursor_.point] and settled
  int lit_ = -1;               // device state: -1 unknown, 0 off, 1 on
  bool lens_session_ = false;  // the lens operator was told the run began (told it ended on end, or when dropped)
  nlohmann::json last_frame_ = nullptr, result_ = nullptr;
};

}  // namespace flarerig
