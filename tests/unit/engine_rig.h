// Test helper: the sim rig and an engine core on a dataset root, with the operator's calls spelled as
// the socket API spells them (confirm / retake / skip / regt / pause / resume / abort).
#pragma once
#include <filesystem>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "compose/backends.h"
#include "daemon/catalog/catalog_location.h"
#include "daemon/engine/engine_core.h"
#include "daemon/engine/session_start.h"

namespace flarerig {

struct ConfirmArgs {
  std::string degradation_kind, note;
};

class EngineRig {
 public:
  EngineRig(const std::filesystem::path& root, const std::string& faults, bool plate = false, int capture_ms = 0)
      : EngineRig(CatalogLocation{root, ""}, faults, plate, capture_ms) {}
  // where.url: the rig's catalogue on a PostgreSQL server (daemon/catalog/catalog_location.h).
  // sim_state_on_root: the sim camera keeps its shot count (and so its noise) across restarts, as flarerigd's does.
  EngineRig(const CatalogLocation& where, const std::string& faults, bool plate = false, int capture_ms = 0,
            bool sim_state_on_root = false)
      : catalog_(*open_catalog(where)) {
    SimRigOptions o;
    o.width = plate ? 640 : 512;
    o.height = plate ? 427 : 384;
    o.seed = 3;
    o.faults = faults;
    o.plate = plate;
    o.capture_ms = capture_ms;
    if (sim_state_on_root) o.state_file = where.root / ".sim" / "camera.txt";
    rig_ = std::move(*make_sim_rig(o));
    core_ = std::make_unique<EngineCore>(catalog_, [this](const nlohmann::json& e) { events.push_back(e); });
  }
  EngineCore& core() { return *core_; }
  Catalog& catalog() { return catalog_; }
  Rig& rig() { return rig_; }

  Status restore() { return restore_open_session(*core_, catalog_, rig_); }
  Status start(const SessionPlan& p) { return start_capture(*core_, catalog_, rig_, p); }
  Status calibrate(const CalibrationPlan& p) { return start_calibration(*core_, catalog_, rig_, p); }
  Status multiview(const MultiviewPlan& p) { return start_multiview(*core_, catalog_, rig_, p); }
  Status confirm(const ConfirmArgs& a) {
    nlohmann::json p = nlohmann::json::object();
    if (!a.degradation_kind.empty()) p["degradation"] = a.degradation_kind;
    if (!a.note.empty()) p["note"] = a.note;
    return core_->answer("confirm", p);
  }
  Status retake() { return core_->answer("retake", nlohmann::json::object()); }
  Status skip() { return core_->answer("skip", nlohmann::json::object()); }
  Status regt() { return core_->answer("regt", nlohmann::json::object()); }
  Status pause(bool now) { return core_->pause(now); }
  Status resume() { return core_->resume(); }
  Status abort(const std::string& reason) { return core_->abort(reason); }
  void step() { core_->step(); }
  bool wants_work() const { return core_->wants_work(); }
  EngineState state() const { return core_->state(); }
  nlohmann::json status() const { return core_->status(); }

  void drive() {
    for (int i = 0; i < 200 && core_->wants_work(); ++i) core_->step();
  }
  // CLEAN -> POSITION -> the GT series: the session then waits at the DEGRADE prompt.
  void shoot_gt() {
    ASSERT_TRUE(confirm({}));
    ASSERT_TRUE(confirm({}));
    drive();
    ASSERT_EQ(prompt_kind(), "degrade");
  }
  // Runs the open session (a multi-view sequence) to its end, confirming every prompt and retaking a
  // blurred view; returns the prompt kinds it answered.
  std::vector<std::string> run_to_end() {
    std::vector<std::string> prompts;
    for (int i = 0; i < 100 && core_->open(); ++i) {
      if (state() == EngineState::Running) {
        step();
        continue;
      }
      if (state() != EngineState::AwaitingOperator) {
        ADD_FAILURE() << "the session stopped in state " << to_string(state()) << ": " << status().dump();
        break;
      }
      prompts.push_back(prompt_kind());
      EXPECT_TRUE(prompts.back() == "blurred" ? retake() : confirm({}));
    }
    return prompts;
  }
  std::string prompt_kind() const {
    const auto p = core_->status()["prompt"];
    return p.is_null() ? "" : p["kind"].get<std::string>();
  }
  std::int64_t count(const char* sql) {
    auto n = catalog_.db().query_int(sql);
    if (!n) ADD_FAILURE() << sql << ": " << n.error().message;
    return n ? *n : -1;
  }
  std::vector<nlohmann::json> events;

 private:
  Catalog catalog_;
  Rig rig_;
  std::unique_ptr<EngineCore> core_;
};

}  // namespace flarerig
