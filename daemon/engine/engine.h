// CaptureEngine: the capture protocol of DESIGN.md as explicit states and transitions, with a checkpoint
// in the catalogue at every step. Single-threaded: the daemon calls the operator methods when a request
// arrives and step() whenever wants_work() says there is a shot to take.
//
//   idle --start--> awaiting_operator (CLEAN) --confirm--> (POSITION) --confirm--> running (GT shots)
//   running --series done--> awaiting_operator (DEGRADE) --confirm kind--> running (SHOOT, each checked)
//   running --shot rejected--> awaiting_operator (retake | skip | regt)
//   running --device fault--> suspended --resume--> running (same step)
//   any open state --pause--> paused --resume--> where it was;  --abort reason--> aborted;  last shot --> done
#pragma once
#include <functional>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "daemon/catalog/catalog.h"
#include "daemon/engine/plan.h"
#include "drivers/camera.h"
#include "drivers/lens_operator.h"

namespace flarerig {

enum class EngineState { Idle, Running, AwaitingOperator, Paused, Suspended, Done, Aborted };
std::string to_string(EngineState state);

struct ConfirmArgs {
  std::string degradation_kind;  // DEGRADE only: oil | dust | fingerprint | scratch | other
  std::string note;              // free text recorded with the degradation
};

class CaptureEngine {
 public:
  using EventSink = std::function<void(const nlohmann::json& event)>;

  // `lens` is told what the operator did (the sim applies it to its lens; a real rig ignores it).
  CaptureEngine(Catalog& catalog, Camera& camera, LensOperator& lens, EventSink sink = {});

  // Resumes the open session of this dataset root, if there is one (after a restart or a crash).
  Status restore();

  Status start(const SessionPlan& plan);
  Status confirm(const ConfirmArgs& args);
  Status retake();
  Status skip();
  Status regt();
  // Deferred: pause when the current series (GT shots, or one degradation's shots) is done.
  // Immediate: pause now, between two shots.
  Status pause(bool immediate);
  Status resume();
  Status abort(const std::string& reason);

  bool wants_work() const { return state_ == EngineState::Running; }
  void step();  // takes the next shot

  EngineState state() const { return state_; }
  nlohmann::json status() const;

 private:
  Status open_camera();
  Status load_gt();
  void shoot_gt();
  void shoot_flare();
  void shoot_closing_gt();
  void after_series();      // a series ended: next operator prompt, next scene, or done
  void next_scene_or_done(Cursor& c);
  void suspend(const Error& e);
  Status save(const std::string& state_override = "");  // progress row (call inside a transaction or alone)
  Status save_as(const Cursor& cursor, EngineState state);
  static std::string persisted_name(EngineState state);
  std::string persisted_state() const { return persisted_name(state_); }
  void set_state(EngineState s);
  void emit(nlohmann::json event);
  nlohmann::json prompt() const;
  nlohmann::json progress() const;
  std::string scene_dir() const;

  Catalog& catalog_;
  Camera& camera_;
  LensOperator& lens_;
  EventSink sink_;

  EngineState state_ = EngineState::Idle;
  EngineState paused_from_ = EngineState::Idle;
  bool pause_requested_ = false;
  std::optional<SessionPlan> plan_;
  Cursor cursor_;
  RowId session_id_ = 0;
  ExposureSettings settings_;
  cv::Mat gt_linear_;
  ExposureSettings gt_exposure_;
  std::string fault_;
  nlohmann::json last_shot_;
  std::string end_reason_;
};

}  // namespace flarerig
