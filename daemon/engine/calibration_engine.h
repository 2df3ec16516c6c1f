// CalibrationEngine: a PSF similarity calibration run as explicit states, with a checkpoint in the
// catalogue at every frame (the frame's capture row, its link to the grid point and the advanced cursor
// commit in one transaction). Same contract as CaptureEngine: single-threaded, step() when wants_work().
//
//   idle --start--> running: per grid point: move + settle, dark (source off), bracket (source on)
//   running --device fault--> suspended --resume--> running (re-homes, moves back, same frame)
//   running --pause--> paused (deferred: after the current point; immediate: between frames) --resume-->
//   running --last frame--> analysis --> done;  any open state --abort reason--> aborted
#pragma once
#include <functional>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "daemon/catalog/catalog.h"
#include "daemon/engine/calibration_plan.h"
#include "daemon/engine/engine.h"
#include "drivers/camera.h"
#include "drivers/lens_operator.h"
#include "drivers/plate.h"

namespace flarerig {

class CalibrationEngine {
 public:
  using EventSink = std::function<void(const nlohmann::json& event)>;

  // `plate` may be null: the rig has no plate, and start() says so.
  CalibrationEngine(Catalog& catalog, Camera& camera, Plate* plate, LensOperator& lens, EventSink sink = {});

  Status restore();  // resumes the open calibration run of this dataset root, if there is one
  Status start(const CalibrationPlan& plan);
  Status pause(bool immediate);
  Status resume();
  Status abort(const std::string& reason);

  bool wants_work() const { return state_ == EngineState::Running; }
  bool active() const { return state_ == EngineState::Running || state_ == EngineState::Paused || state_ == EngineState::Suspended; }
  void step();  // one frame (or the final analysis)

  EngineState state() const { return state_; }
  nlohmann::json status() const;

 private:
  Status prepare_devices();          // open camera + plate, home; the plate position is unknown after this
  Status shoot_frame();
  void finish();                     // analysis + done
  void suspend(const Error& e);
  Status save();
  void emit(nlohmann::json event);
  nlohmann::json progress() const;
  std::string run_dir() const;

  Catalog& catalog_;
  Camera& camera_;
  Plate* plate_;
  LensOperator& lens_;
  EventSink sink_;

  EngineState state_ = EngineState::Idle;
  bool pause_requested_ = false;
  std::optional<CalibrationPlan> plan_;
  std::vector<PlatePoint> positions_;
  CalibrationCursor cursor_;
  RowId run_id_ = 0, session_id_ = 0;
  ExposureSettings base_;
  bool positioned_ = false;          // the plate is at positions_[cursor_.point] and settled
  int lit_ = -1;                     // -1 unknown, 0 off, 1 on
  std::string fault_, end_reason_;
  nlohmann::json last_frame_ = nullptr, result_ = nullptr;
};

}  // namespace flarerig
