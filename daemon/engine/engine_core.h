// EngineCore: the state machine every session kind runs on. It owns the states, the legal transitions
// (pause / pause now / resume / abort / suspend on a device fault), persistence and restore, events and
// the crash-safety order; a SessionKind supplies the plan, the cursor and the steps.
//
// The rule, by construction: every decision is a function of the durable cursor. running,
// awaiting_operator and done are derived from the kind's cursor; only paused, suspended and aborted are
// kept beside it (and persisted). A step's rows, its cursor advance (phase change included) and its state
// commit in one transaction; memory (cursor, caches, events) changes only after the commit succeeded.
//
//   idle --start--> (derived) --step/answer--> (derived) ... --last step--> done
//   running|awaiting --pause now--> paused --resume--> (derived);  deferred pause: at the next boundary
//   running --device fault--> suspended --resume (devices re-opened)--> (derived)
//   any open state --abort [reason]--> aborted
//
// Single-threaded: EngineHost runs it on its worker; tests call it directly. interrupt() is the one
// method another thread may call.
#pragma once
#include <functional>
#include <memory>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "daemon/catalog/catalog.h"
#include "daemon/engine/session_kind.h"

namespace flarerig {

class EngineCore {
 public:
  using EventSink = std::function<void(const nlohmann::json& event)>;

  EngineCore(Catalog& catalog, EventSink sink = {});

  // Adopts a kind restored from the catalogue (its durable record: `persisted_state`, `durable_cursor`).
  void restore(std::unique_ptr<SessionKind> kind, const std::string& persisted_state,
               const nlohmann::json& durable_cursor);
  // Starts a new session of `kind`: `first` is its opening step (session rows + first cursor).
  Status start(std::unique_ptr<SessionKind> kind, Step first);

  Status answer(const std::string& method, const nlohmann::json& params);  // confirm | retake | skip | regt
  Status pause(bool immediate);
  Status resume();
  Status abort(const std::string& reason);

  bool open() const;  // a session is open (not idle, done or aborted)
  bool wants_work() const { return state() == EngineState::Running; }
  void step();  // the next step's device work, then its commit

  EngineState state() const;
  const SessionKind* kind() const { return kind_.get(); }
  nlohmann::json status() const;

  // From any thread: cut the current device wait short (pause now, abort). The step commits nothing.
  void interrupt() { interrupt_.raise(); }
  void clear_interrupt() { interrupt_.clear(); }

 private:
  Status record_overlay(EngineState overlay, const std::string& event,
                        const nlohmann::json& detail = nlohmann::json::object());
  void suspend(const Error& error);
  void emit(nlohmann::json event) const;
  void emit_state(nlohmann::json extra = nlohmann::json::object()) const;

  Catalog& catalog_;
  EventSink sink_;
  std::unique_ptr<SessionKind> kind_;
  std::optional<EngineState> overlay_;  // paused | suspended | aborted: kept beside the cursor
  bool pause_requested_ = false;        // deferred pause: lands at the next step boundary (persisted)
  bool devices_ready_ = false;
  std::string fault_, end_reason_;
  Interrupt interrupt_;
};

std::string persisted_state_name(EngineState state);

}  // namespace flarerig
