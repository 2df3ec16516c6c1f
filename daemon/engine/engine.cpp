// Operator-facing transitions of the capture engine; shooting is in engine_shoot.cpp.
#include "daemon/engine/engine.h"

#include <fmt/format.h>

#include "daemon/catalog/progress.h"
#include "daemon/engine/session_log.h"
#include "drivers/core/image_io.h"

namespace flarerig {
namespace {

const char* kStateNames[] = {"idle", "running", "awaiting_operator", "paused", "suspended", "done", "aborted"};

bool valid_kind(const std::string& k) {
  return k == "oil" || k == "dust" || k == "fingerprint" || k == "scratch" || k == "other";
}

Error illegal(const std::string& what, EngineState s) {
  return {ErrorCode::BadInput, fmt::format("cannot {} while the engine is {}", what, to_string(s)), false};
}

}  // namespace

std::string to_string(EngineState s) { return kStateNames[static_cast<int>(s)]; }

CaptureEngine::CaptureEngine(Catalog& catalog, Camera& camera, LensOperator& lens, EventSink sink)
    : catalog_(catalog), camera_(camera), lens_(lens), sink_(std::move(sink)) {}

void CaptureEngine::emit(nlohmann::json event) {
  event["session_id"] = session_id_;
  event["at"] = utc_now_iso8601();
  if (sink_) sink_(event);
}

void CaptureEngine::set_state(EngineState s) {
  const bool changed = s != state_;
  state_ = s;
  if (changed) emit({{"event", "state"}, {"state", to_string(s)}, {"prompt", prompt()}, {"progress", progress()}});
}

std::string CaptureEngine::persisted_name(EngineState state) {
  switch (state) {
    case EngineState::Running: return "running";
    case EngineState::AwaitingOperator: return "awaiting_operator";
    case EngineState::Paused: return "paused";
    case EngineState::Suspended: return "suspended";
    case EngineState::Done: return "done";
    case EngineState::Aborted: return "aborted";
    case EngineState::Idle: break;
  }
  return "awaiting_operator";
}

Status CaptureEngine::save(const std::string& state_override) {
  nlohmann::json c = cursor_to_json(cursor_);
  if (state_ == EngineState::Paused) c["paused_from"] = to_string(paused_from_);
  return save_progress(catalog_, session_id_, state_override.empty() ? persisted_state() : state_override, c.dump());
}

Status CaptureEngine::save_as(const Cursor& cursor, EngineState state) {
  return save_progress(catalog_, session_id_, persisted_name(state), cursor_to_json(cursor).dump());
}

std::string CaptureEngine::scene_dir() const {
  return fmt::format("sessions/s{:04d}/scene-{:02d}", session_id_, cursor_.scene + 1);
}

Status CaptureEngine::open_camera() {
  if (auto s = camera_.open(); !s) return s;
  if (auto s = camera_.lock(settings_); !s) return s;
  auto back = camera_.settings();
  if (!back) return std::unexpected(back.error());
  if (!(*back == settings_))
    return fail(ErrorCode::Protocol, "the camera did not keep the locked settings: " + describe_settings_difference(settings_, *back));
  return {};
}

Status CaptureEngine::load_gt() {
  if (cursor_.gt_capture_id == 0) return {};
  auto stored = load_capture(catalog_, cursor_.gt_capture_id);
  if (!stored) return std::unexpected(stored.error());
  auto img = load_linear_image(catalog_.root() / stored->path);
  if (!img) return std::unexpected(img.error());
  gt_linear_ = img->linear;
  gt_exposure_ = stored->exposure;
  return {};
}

Status CaptureEngine::start(const SessionPlan& plan) {
  if (state_ != EngineState::Idle && state_ != EngineState::Done && state_ != EngineState::Aborted)
    return std::unexpected(illegal("start a session", state_));
  auto open = load_open_session(catalog_);
  if (!open) return std::unexpected(open.error());
  if (*open) return fail(ErrorCode::BadInput, fmt::format("session {} of this dataset is still open: resume or abort it first", (*open)->session_id));
  if (auto s = camera_.open(); !s) return s;
  auto info = camera_.info();
  if (!info) return std::unexpected(info.error());
  auto current = camera_.settings();
  if (!current) return std::unexpected(current.error());
  settings_ = plan.settings.value_or(*current);
  if (auto s = open_camera(); !s) return s;
  auto camera_id = catalog_.ensure_camera(info->model, info->serial);
  if (!camera_id) return std::unexpected(camera_id.error());

  SessionPlan stored = plan;
  stored.settings = settings_;
  auto tx = Transaction::begin(catalog_.db());
  if (!tx) return std::unexpected(tx.error());
  auto session = catalog_.create_session(plan.operator_name, plan.notes, plan_to_json(stored).dump(), *camera_id, std::nullopt);
  if (!session) return std::unexpected(session.error());
  session_id_ = *session;
  plan_ = stored;
  cursor_ = Cursor{};
  pause_requested_ = false;
  fault_.clear();
  last_shot_ = nullptr;
  state_ = EngineState::AwaitingOperator;
  if (auto s = save(); !s) return s;
  if (auto e = catalog_.append_event(session_id_, "session_started", plan_to_json(stored).dump()); !e) return std::unexpected(e.error());
  if (auto c = tx->commit(); !c) return c;
  emit({{"event", "state"}, {"state", to_string(state_)}, {"prompt", prompt()}, {"progress", progress()}});
  return {};
}

Status CaptureEngine::restore() {
  auto open = load_open_session(catalog_);
  if (!open) return std::unexpected(open.error());
  if (!*open) return {};
  auto plan = plan_from_json(nlohmann::json::parse((*open)->plan_json, nullptr, false));
  if (!plan) return std::unexpected(plan.error());
  const auto cj = nlohmann::json::parse((*open)->cursor_json, nullptr, false);
  auto cursor = cursor_from_json(cj);
  if (!cursor) return std::unexpected(cursor.error());
  plan_ = *plan;
  settings_ = plan_->settings.value_or(ExposureSettings{});
  cursor_ = *cursor;
  session_id_ = (*open)->session_id;
  if (auto s = load_gt(); !s) return s;
  const std::string st = (*open)->state;
  if (st == "paused") {
    state_ = EngineState::Paused;
    paused_from_ = cj.value("paused_from", "running") == "running" ? EngineState::Running : EngineState::AwaitingOperator;
  } else if (st == "suspended") {
    state_ = EngineState::Suspended;
    fault_ = "the daemon restarted while the session was suspended";
  } else {
    state_ = st == "running" ? EngineState::Running : EngineState::AwaitingOperator;
  }
  // Sim world / lens: replay what the operator had done in this scene.
  lens_.start_scene(cursor_.scene);
  lens_.clean_lens();
  if ((cursor_.phase == Phase::Shoot || (cursor_.phase == Phase::Degrade && cursor_.degradation_id != 0)) && !cursor_.degradation_kind.empty())
    lens_.apply_degradation(cursor_.degradation_kind, cursor_.degradation);
  if (auto s = open_camera(); !s) suspend(s.error());
  (void)catalog_.append_event(session_id_, "session_restored", nlohmann::json{{"state", to_string(state_)}, {"cursor", cursor_to_json(cursor_)}}.dump());
  emit({{"event", "state"}, {"state", to_string(state_)}, {"prompt", prompt()}, {"progress", progress()}, {"restored", true}});
  return {};
}

Status CaptureEngine::confirm(const ConfirmArgs& a) {
  if (state_ != EngineState::AwaitingOperator) return std::unexpected(illegal("confirm", state_));
  if (cursor_.awaiting_decision)
    return fail(ErrorCode::BadInput, "the last shot was rejected: answer with retake, skip or regt, not confirm");
  Cursor next = cursor_;
  auto tx = Transaction::begin(catalog_.db());
  if (!tx) return std::unexpected(tx.error());
  nlohmann::json ev = {{"phase", to_string(cursor_.phase)}, {"scene", cursor_.scene + 1}};
  switch (cursor_.phase) {
    case Phase::Clean: {
      if (next.scene_id == 0) {
        auto scene = catalog_.add_scene(session_id_, next.scene, fmt::format("scene {}", next.scene + 1));
        if (!scene) return std::unexpected(scene.error());
        next.scene_id = *scene;
        lens_.start_scene(next.scene);
      }
      lens_.clean_lens();
      next.phase = Phase::Position;
      break;
    }
    case Phase::Position:
      if (auto s = open_camera(); !s) return s;  // lock and read back the settings before every GT series
      next.phase = Phase::Gt;
      next.gt_shot = 0;
      next.gt_take += 1;
      break;
    case Phase::Degrade: {
      std::string kind = a.degradation_kind.empty() && next.degradation_id != 0 ? next.degradation_kind : a.degradation_kind;
      if (!valid_kind(kind))
        return fail(ErrorCode::BadInput, kind.empty() ? "say what you applied: confirm with a degradation kind (oil, dust, fingerprint, scratch, other)"
                                                      : "unknown degradation kind '" + kind + "' (oil, dust, fingerprint, scratch, other)");
      if (next.degradation_id == 0) {
        auto deg = catalog_.add_degradation(next.scene_id, next.degradation, kind, a.note);
        if (!deg) return std::unexpected(deg.error());
        next.degradation_id = *deg;
        next.degradation_kind = kind;
      }
      lens_.apply_degradation(next.degradation_kind, next.degradation);
      ev["degradation"] = next.degradation_kind;
      ev["note"] = a.note;
      next.phase = Phase::Shoot;
      break;
    }
    case Phase::ClosingClean:
      lens_.clean_lens();
      next.phase = Phase::ClosingGt;
      break;
    default:
      return std::unexpected(illegal("confirm", state_));
  }
  cursor_ = next;
  state_ = phase_needs_operator(next.phase) ? EngineState::AwaitingOperator : EngineState::Running;
  if (auto s = save(); !s) return s;
  if (auto e = catalog_.append_event(session_id_, "confirmed", ev.dump()); !e) return std::unexpected(e.error());
  if (auto c = tx->commit(); !c) return c;
  emit({{"event", "state"}, {"state", to_string(state_)}, {"prompt", prompt()}, {"progress", progress()}});
  return {};
}

Status CaptureEngine::retake() {
  if (state_ != EngineState::AwaitingOperator || !cursor_.awaiting_decision) return fail(ErrorCode::BadInput, "nothing to retake: no shot is waiting for a decision");
  cursor_.awaiting_decision = false;
  cursor_.take += 1;
  state_ = EngineState::Running;
  if (auto s = save(); !s) return s;
  set_state(EngineState::Running);
  return {};
}

Status CaptureEngine::skip() {
  if (state_ != EngineState::AwaitingOperator || !cursor_.awaiting_decision) return fail(ErrorCode::BadInput, "nothing to skip: no shot is waiting for a decision");
  cursor_.awaiting_decision = false;
  cursor_.take = 1;
  cursor_.shot += 1;
  state_ = EngineState::Running;
  if (cursor_.shot >= plan_->shots) { after_series(); return {}; }
  if (auto s = save(); !s) return s;
  emit({{"event", "state"}, {"state", to_string(state_)}, {"prompt", prompt()}, {"progress", progress()}});
  return {};
}

Status CaptureEngine::regt() {
  if (state_ != EngineState::AwaitingOperator || !cursor_.awaiting_decision) return fail(ErrorCode::BadInput, "regt answers a rejected shot; none is waiting");
  // The camera moved: earlier pairs of this scene stay valid, later shots pair with a new GT. The glass has
  // to be clean for it, and the degradation is applied again afterwards.
  cursor_.awaiting_decision = false;
  cursor_.take += 1;  // the shot is taken again after the new GT; its earlier takes keep their files
  cursor_.phase = Phase::Clean;
  state_ = EngineState::AwaitingOperator;
  if (auto s = save(); !s) return s;
  emit({{"event", "state"}, {"state", to_string(state_)}, {"prompt", prompt()}, {"progress", progress()}});
  return {};
}

Status CaptureEngine::pause(bool immediate) {
  if (state_ != EngineState::Running && state_ != EngineState::AwaitingOperator) return std::unexpected(illegal("pause", state_));
  if (!immediate && state_ == EngineState::Running) {
    pause_requested_ = true;
    emit({{"event", "pause_requested"}, {"progress", progress()}});
    return {};
  }
  paused_from_ = state_;
  pause_requested_ = false;
  state_ = EngineState::Paused;
  if (auto s = save(); !s) return s;
  (void)catalog_.append_event(session_id_, "paused", "{}");
  emit({{"event", "state"}, {"state", to_string(state_)}, {"prompt", prompt()}, {"progress", progress()}});
  return {};
}

Status CaptureEngine::resume() {
  if (state_ == EngineState::Paused) {
    state_ = paused_from_;
  } else if (state_ == EngineState::Suspended) {
    camera_.close();
    if (auto s = open_camera(); !s) {
      fault_ = s.error().message;
      return fail(s.error().code, "still failing: " + s.error().message, s.error().retryable);
    }
    fault_.clear();
    state_ = phase_needs_operator(cursor_.phase) || cursor_.awaiting_decision ? EngineState::AwaitingOperator : EngineState::Running;
  } else {
    return std::unexpected(illegal("resume", state_));
  }
  if (auto s = save(); !s) return s;
  (void)catalog_.append_event(session_id_, "resumed", "{}");
  emit({{"event", "state"}, {"state", to_string(state_)}, {"prompt", prompt()}, {"progress", progress()}});
  return {};
}

Status CaptureEngine::abort(const std::string& reason) {
  if (state_ == EngineState::Idle || state_ == EngineState::Done || state_ == EngineState::Aborted)
    return std::unexpected(illegal("abort", state_));
  if (reason.empty()) return fail(ErrorCode::BadInput, "an abort needs a reason (it is stored with the session)");
  const EngineState before = state_;
  state_ = EngineState::Aborted;  // what save() writes inside the abort's transaction
  if (auto s = commit_abort(catalog_, session_id_, reason, [&] { return save(); }); !s) {
    state_ = before;  // nothing was written: the session is still open
    return s;
  }
  end_reason_ = reason;
  emit({{"event", "state"}, {"state", to_string(state_)}, {"reason", reason}, {"progress", progress()}});
  return {};
}

void CaptureEngine::suspend(const Error& e) {
  fault_ = e.message;
  state_ = EngineState::Suspended;
  record_suspend(catalog_, session_id_, e, [&] { return save(); });
  emit({{"event", "state"}, {"state", to_string(state_)}, {"prompt", prompt()}, {"fault", fault_}, {"progress", progress()}});
}

}  // namespace flarerig
