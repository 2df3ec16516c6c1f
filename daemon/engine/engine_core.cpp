// The engine core's transitions and the one place that commits: write_step() is the crash-safety order.
#include "daemon/engine/engine_core.h"

#include <filesystem>

#include <fmt/format.h>

#include "daemon/engine/reconcile.h"
#include "drivers/core/crash_point.h"

namespace flarerig {
namespace {

const char* kStateNames[] = {"idle", "running", "awaiting_operator", "paused", "suspended", "done", "aborted"};

EngineState derived(Activity a) {
  switch (a) {
    case Activity::Operator:
      return EngineState::AwaitingOperator;
    case Activity::Work:
      return EngineState::Running;
    case Activity::Finished:
      break;
  }
  return EngineState::Done;
}

Error illegal(const std::string& what, EngineState s) {
  return {ErrorCode::BadInput, fmt::format("cannot {} while the session is {}", what, to_string(s)), false};
}

// The current cursor again: a step that only changes the kept state (pause, suspend, resume, abort).
Step standstill(const SessionKind& k, const std::string& event, nlohmann::json detail = nlohmann::json::object()) {
  Step s;
  s.cursor = k.cursor();
  s.activity = k.activity();
  if (!event.empty()) s.log.emplace_back(event, std::move(detail));
  return s;
}

// The crash-safety order, in one transaction: the step's rows, its durable record (cursor + state), its
// events, the session's end. `forced`: paused / suspended / aborted, kept beside the cursor; otherwise the
// state is derived from the step's cursor, and a deferred pause lands on a boundary step. Returns the
// state that committed; nothing in memory has changed when this returns.
// `pause_requested`: a deferred pause is pending; it is persisted with the cursor until it lands.
Result<EngineState> write_step(Catalog& catalog, SessionKind& k, Step& step, std::optional<EngineState> forced,
                               bool pause_requested = false, const std::string& reason = "") {
  auto tx = Transaction::begin(catalog.db());
  if (!tx) return std::unexpected(tx.error());
  if (step.write)
    if (auto s = step.write(catalog, step); !s) return std::unexpected(s.error());
  EngineState next = forced ? *forced : derived(step.activity);
  if (!forced && pause_requested && step.boundary && next != EngineState::Done) {
    next = EngineState::Paused;
    step.log.emplace_back("paused", nlohmann::json::object());
  }
  nlohmann::json durable = step.cursor.to_json();  // persisted: the kind's cursor, plus the core's one decision
  if (pause_requested && next != EngineState::Paused && next != EngineState::Aborted && next != EngineState::Done)
    durable["pause_requested"] = true;
  if (auto s = k.persist(catalog, persisted_state_name(next), durable); !s) return std::unexpected(s.error());
  for (const auto& [kind, detail] : step.log)
    if (auto e = catalog.append_event(k.session_id(), kind, detail.dump()); !e) return std::unexpected(e.error());
  if (next == EngineState::Done || next == EngineState::Aborted) {
    const bool done = next == EngineState::Done;
    if (auto s = catalog.end_session(k.session_id(), done ? "done" : "aborted", reason); !s)
      return std::unexpected(s.error());
    const auto detail = done ? nlohmann::json::object() : nlohmann::json{{"reason", reason}};
    if (auto e = catalog.append_event(k.session_id(), done ? "session_done" : "aborted", detail.dump()); !e)
      return std::unexpected(e.error());
  }
  crash_point(step.shot ? "shot-in-transaction" : "step-in-transaction");
  if (auto c = tx->commit(); !c) return std::unexpected(c.error());
  crash_point(step.shot ? "shot-committed" : "step-committed");
  return next;
}

// The reason a suspended session was suspended with, from its last "suspended" event.
std::string last_fault(Catalog& catalog, RowId session_id) {
  const std::string fallback = "the daemon restarted while the session was suspended";
  auto st = catalog.db().prepare(
      "SELECT payload FROM event WHERE session_id = ?1 AND kind = 'suspended' ORDER BY id DESC LIMIT 1");
  if (!st) return fallback;
  st->bind(1, session_id);
  auto row = st->step();
  if (!row || !*row) return fallback;
  const auto j = nlohmann::json::parse(st->column_text(0), nullptr, false);
  return j.is_object() && j.contains("error") ? j.value("error", fallback) + " (before the daemon restarted)"
                                              : fallback;
}

}  // namespace

std::string to_string(EngineState s) { return kStateNames[static_cast<int>(s)]; }

std::string persisted_state_name(EngineState s) { return s == EngineState::Idle ? "awaiting_operator" : to_string(s); }

EngineCore::EngineCore(Catalog& catalog, EventSink sink) : catalog_(catalog), sink_(std::move(sink)) {}

EngineState EngineCore::state() const {
  if (!kind_) return EngineState::Idle;
  if (overlay_) return *overlay_;
  return derived(kind_->activity());
}

bool EngineCore::open() const {
  const auto s = state();
  return s != EngineState::Idle && s != EngineState::Done && s != EngineState::Aborted;
}

void EngineCore::emit(nlohmann::json event) const {
  if (kind_) {
    event["mode"] = kind_->name();
    event["session_id"] = kind_->session_id();
    const auto tags = kind_->event_tags();  // named: items() of a temporary would dangle
    for (const auto& [k, v] : tags.items()) event[k] = v;
  }
  event["at"] = utc_now_iso8601();
  if (sink_) sink_(event);
}

void EngineCore::emit_state(nlohmann::json extra) const {
  nlohmann::json e = {{"event", "state"},
                      {"state", to_string(state())},
                      {"prompt", kind_ ? kind_->prompt(state(), fault_) : nullptr},
                      {"progress", kind_ ? kind_->progress() : nullptr}};
  if (!fault_.empty()) e["fault"] = fault_;
  for (const auto& [k, v] : extra.items()) e[k] = v;
  emit(std::move(e));
}

void EngineCore::restore(std::unique_ptr<SessionKind> kind, const std::string& persisted,
                         const nlohmann::json& durable_cursor) {
  kind_ = std::move(kind);
  kind_->watch(&interrupt_);
  overlay_.reset();
  if (persisted == "paused") overlay_ = EngineState::Paused;
  if (persisted == "suspended") {
    overlay_ = EngineState::Suspended;
    fault_ = last_fault(catalog_, kind_->session_id());
  }
  devices_ready_ = false;  // the first step (or resume) opens them
  pause_requested_ = durable_cursor.is_object() && durable_cursor.value("pause_requested", false);
  // Best effort: the event only records the restart, the durable record is already the truth.
  (void)catalog_.append_event(
      kind_->session_id(), kind_->restored_event(),
      nlohmann::json{{"state", to_string(state())}, {"cursor", kind_->cursor().to_json()}}.dump());
  emit_state({{"restored", true}});
}

Status EngineCore::start(std::unique_ptr<SessionKind> kind, Step first) {
  if (open()) return std::unexpected(illegal("start a new session", state()));
  auto committed = write_step(catalog_, *kind, first, std::nullopt);
  if (!committed) return std::unexpected(committed.error());  // the kind is dropped
  kind_ = std::move(kind);
  kind_->watch(&interrupt_);
  overlay_.reset();
  pause_requested_ = false;
  devices_ready_ = true;  // the kind opened and locked them to start
  fault_.clear();
  end_reason_.clear();
  if (first.adopt) first.adopt(first.cursor);
  for (auto& e : first.announce) emit(e);
  emit_state();
  return {};
}

Status EngineCore::answer(const std::string& method, const nlohmann::json& params) {
  if (state() != EngineState::AwaitingOperator) return std::unexpected(illegal(method, state()));
  auto step = kind_->answer(method, params);
  if (!step) return std::unexpected(step.error());
  auto committed = write_step(catalog_, *kind_, *step, std::nullopt);
  if (!committed) return std::unexpected(committed.error());
  if (step->adopt) step->adopt(step->cursor);
  if (*committed == EngineState::Done) kind_->on_end();
  for (auto& e : step->announce) emit(e);
  emit_state();
  return {};
}

Status EngineCore::record_overlay(EngineState overlay, const std::string& event, const nlohmann::json& detail) {
  Step still = standstill(*kind_, event, detail);
  if (auto s = write_step(catalog_, *kind_, still, overlay); !s) return std::unexpected(s.error());
  overlay_ = overlay;
  return {};
}

Status EngineCore::pause(bool immediate) {
  const auto s = state();
  if (s != EngineState::Running && s != EngineState::AwaitingOperator) return std::unexpected(illegal("pause", s));
  if (!immediate && s == EngineState::Running) {
    Step still = standstill(*kind_, "pause_requested");  // acknowledged only once it is durable
    if (auto w = write_step(catalog_, *kind_, still, std::nullopt, true); !w) return std::unexpected(w.error());
    pause_requested_ = true;
    emit({{"event", "pause_requested"}, {"progress", kind_->progress()}});
    return {};
  }
  if (auto r = record_overlay(EngineState::Paused, "paused"); !r) return r;
  pause_requested_ = false;
  emit_state();
  return {};
}

Status EngineCore::resume() {
  const auto s = state();
  if (s != EngineState::Paused && s != EngineState::Suspended) return std::unexpected(illegal("resume", s));
  if (s == EngineState::Suspended) {
    // A step that failed after its file was in place (a commit refused: disk full, a lock held too long)
    // left a file without a row: quarantine it now, as a restart would, so the step is shot again.
    if (auto r = reconcile_dataset(catalog_); !r) {
      fault_ = r.error().message;
      return fail(r.error().code, "still failing: " + r.error().message, r.error().retryable);
    }
    kind_->release_devices();
    if (auto p = kind_->prepare_devices(); !p) {
      fault_ = p.error().message;
      return fail(p.error().code, "still failing: " + p.error().message, p.error().retryable);
    }
    devices_ready_ = true;
  }
  // A deferred pause survives a fault and its resume; a paused session's resume ends it.
  const bool keep_request = s == EngineState::Suspended && pause_requested_;
  Step still = standstill(*kind_, "resumed");
  if (auto w = write_step(catalog_, *kind_, still, std::nullopt, keep_request); !w) return std::unexpected(w.error());
  overlay_.reset();
  pause_requested_ = keep_request;
  fault_.clear();
  emit_state();
  return {};
}

Status EngineCore::abort(const std::string& reason) {
  if (!open()) return std::unexpected(illegal("abort", state()));
  Step still = standstill(*kind_, "");
  still.write = kind_->abort_write();  // e.g. a pipelined shot that will never be checked
  if (auto s = write_step(catalog_, *kind_, still, EngineState::Aborted, false, reason); !s)
    return std::unexpected(s.error());
  overlay_ = EngineState::Aborted;  // nothing changes in memory unless the abort committed
  end_reason_ = reason;
  kind_->on_end();
  emit_state({{"reason", reason}});
  return {};
}

void EngineCore::suspend(const Error& e) {
  fault_ = e.message;
  devices_ready_ = false;
  // Best effort: the fault may be the catalogue's own. Memory says suspended either way, and a restart
  // derives the state from the durable cursor, which the failed step never advanced.
  Step still = standstill(*kind_, "suspended", {{"error", e.describe()}});
  (void)write_step(catalog_, *kind_, still, EngineState::Suspended, pause_requested_);
  overlay_ = EngineState::Suspended;
  emit_state();
}

void EngineCore::step() {
  if (!wants_work()) return;
  if (!devices_ready_) {
    if (auto p = kind_->prepare_devices(); !p) {
      if (p.error().code != ErrorCode::Interrupted) suspend(p.error());
      return;
    }
    devices_ready_ = true;
  }
  auto step = kind_->work();
  if (!step) {
    if (step.error().code == ErrorCode::Interrupted) {
      devices_ready_ = false;  // a stopped plate is somewhere between two points
      return;                  // nothing committed: the command that interrupted comes next
    }
    suspend(step.error());
    return;
  }
  auto committed = write_step(catalog_, *kind_, *step, std::nullopt, pause_requested_);
  if (!committed) {
    suspend(committed.error());
    return;
  }
  if (step->adopt) step->adopt(step->cursor);
  if (*committed == EngineState::Paused) {
    overlay_ = EngineState::Paused;
    pause_requested_ = false;
  }
  if (*committed == EngineState::Done) kind_->on_end();
  for (auto& e : step->announce) emit(e);
  emit_state();
}

nlohmann::json EngineCore::status() const {
  nlohmann::json j = {{"state", to_string(state())},
                      {"mode", kind_ ? nlohmann::json(kind_->name()) : nlohmann::json(nullptr)},  // idle: no kind
                      {"session_id", kind_ ? nlohmann::json(kind_->session_id()) : nlohmann::json(nullptr)},
                      {"prompt", kind_ ? kind_->prompt(state(), fault_) : nullptr},
                      {"progress", kind_ ? kind_->progress() : nullptr},
                      {"pause_requested", pause_requested_},
                      {"fault", fault_.empty() ? nlohmann::json(nullptr) : nlohmann::json(fault_)},
                      {"root", std::filesystem::absolute(catalog_.root()).lexically_normal().string()}};
  if (kind_) {
    const auto own = kind_->status(), tags = kind_->event_tags();  // named: items() of a temporary would dangle
    for (const auto& [k, v] : own.items()) j[k] = v;
    for (const auto& [k, v] : tags.items()) j[k] = v;
  }
  if (!end_reason_.empty() || state() == EngineState::Aborted) j["reason"] = end_reason_;
  return j;
}

}  // namespace flarerig
