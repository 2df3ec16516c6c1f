// What a session kind (capture session, calibration run, ...) supplies to the engine core: its plan and
// cursor, the steps that advance the cursor, its durable record and what the operator sees. The core
// owns states, transitions, persistence order, events and the worker; a kind never commits on its own.
#pragma once
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "daemon/catalog/catalog.h"
#include "daemon/engine/durable_cursor.h"
#include "drivers/core/interrupt.h"

namespace flarerig {

enum class EngineState { Idle, Running, AwaitingOperator, Paused, Suspended, Done, Aborted };
std::string to_string(EngineState state);

// What the durable cursor waits for. Running / awaiting_operator / done are derived from it, never kept.
enum class Activity { Operator, Work, Finished };

// One durable step: everything it writes, the advanced cursor (phase change included) and what memory
// does once the commit has succeeded. The core runs write() inside the step's transaction — it may fill
// in the ids of the rows it inserted (cursor, log, announce, activity) — persists the cursor, commits,
// and only then calls adopt() with the committed cursor.
struct Step {
  DurableCursor cursor;                                              // the advanced cursor (the kind's struct)
  Activity activity = Activity::Work;                                // of that cursor
  std::function<Status(Catalog&, Step&)> write;                      // the step's rows, inside the transaction
  std::vector<std::pair<std::string, nlohmann::json>> log;           // catalogue events of the step
  std::function<void(const DurableCursor& committed_cursor)> adopt;  // memory follows the commit
  std::vector<nlohmann::json> announce;                              // client events, sent after the commit
  bool boundary = false;                                             // a deferred pause lands here (end of a series)
  bool shot = false;                                                 // carries a shot: crash points shot-*, else step-*
};

class SessionKind {
 public:
  virtual ~SessionKind() = default;
  virtual std::string name() const = 0;  // the kind's registered name (kind_registry.h)
  virtual std::string restored_event() const { return name() + "_restored"; }  // logged when a restart resumes it
  virtual RowId session_id() const = 0;
  // The kind's durable record (state name + cursor), written inside the caller's transaction.
  virtual Status persist(Catalog& catalog, const std::string& state, const nlohmann::json& cursor) = 0;
  virtual Activity activity() const = 0;  // of the cursor in memory (= the durable one)
  virtual DurableCursor cursor() const = 0;

  // Devices: open, lock, home as the cursor needs (after start, restore and a fault); close for a re-open.
  virtual Status prepare_devices() = 0;
  virtual void release_devices() = 0;
  virtual void watch(const Interrupt* interrupt) = 0;
  // The next step's device work (on the engine's worker). A device error suspends the session; an
  // Interrupted error commits nothing (the command that interrupted is handled next).
  virtual Result<Step> work() = 0;
  // An operator's answer (confirm, retake, skip, regt) as a step, decided from the cursor alone.
  virtual Result<Step> answer(const std::string& method, const nlohmann::json& params) = 0;
  // The session ended (done or aborted): LEDs off, the lens operator told.
  virtual void on_end() {}
  // Rows an abort writes in its own transaction (a shot committed but never checked is marked so).
  virtual std::function<Status(Catalog&, Step&)> abort_write() { return {}; }

  virtual nlohmann::json prompt(EngineState state, const std::string& fault) const = 0;
  virtual nlohmann::json progress() const = 0;
  virtual nlohmann::json status() const = 0;  // the kind's own fields (plan, cursor, last shot, ...)
  virtual nlohmann::json event_tags() const { return nlohmann::json::object(); }  // ids every event carries
};

}  // namespace flarerig
