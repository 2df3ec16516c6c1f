// The capture kind's start, restore, durable record and the operator's answers.
#include "daemon/engine/kinds/capture/capture_kind.h"

#include <algorithm>

#include <fmt/format.h>

#include "daemon/engine/camera_lock.h"
#include "daemon/engine/kinds/sensor/sensor_store.h"
#include "drivers/core/image_io.h"

namespace flarerig {
namespace {

bool valid_kind(const std::string& k) {
  return k == "oil" || k == "dust" || k == "fingerprint" || k == "scratch" || k == "other";
}

Result<std::string> string_param(const nlohmann::json& p, const char* key) {
  if (!p.contains(key)) return std::string();
  if (!p[key].is_string()) return fail(ErrorCode::BadInput, std::string("parameter '") + key + "' must be a string");
  return p[key].get<std::string>();
}

}  // namespace

Activity CaptureKind::activity_of(const Cursor& c) {
  if (c.phase == Phase::Done) return Activity::Finished;
  if (c.awaiting_decision || phase_needs_operator(c.phase)) return Activity::Operator;
  return Activity::Work;
}

Result<std::pair<std::unique_ptr<CaptureKind>, Step>> CaptureKind::begin(Catalog& catalog, Camera& camera,
                                                                         LensOperator& lens, const SessionPlan& plan) {
  auto open = load_open_session(catalog);
  if (!open) return std::unexpected(open.error());
  if (*open)
    return fail(ErrorCode::BadInput,
                fmt::format("session {} of this dataset is still open: resume or abort it first", (*open)->session_id));
  if (auto s = camera.open(); !s) return std::unexpected(s.error());
  auto info = camera.info();
  if (!info) return std::unexpected(info.error());
  auto current = camera.settings();
  if (!current) return std::unexpected(current.error());
  const ExposureSettings settings = apply_request(plan.requested, *current);  // the camera's own values by default
  if (auto s = open_and_lock(camera, settings); !s) return std::unexpected(s.error());
  auto camera_id = catalog.ensure_camera(info->model, info->serial);
  if (!camera_id) return std::unexpected(camera_id.error());

  std::unique_ptr<CaptureKind> kind(new CaptureKind(catalog, camera, lens, plan));
  kind->plan_.locked = settings;
  kind->settings_ = settings;
  kind->settings_checked_ = true;
  if (auto s = kind->load_sensor_noise(); !s) return std::unexpected(s.error());
  CaptureKind* k = kind.get();
  const nlohmann::json plan_json = plan_to_json(k->plan_);
  Step first;
  first.cursor = Cursor{};
  first.activity = Activity::Operator;
  first.write = [k, plan_json, id = *camera_id](Catalog& c, Step&) -> Status {
    auto session = c.create_session(k->plan_.operator_name, k->plan_.notes, plan_json.dump(), id, std::nullopt);
    if (!session) return std::unexpected(session.error());
    k->session_id_ = *session;  // the kind is dropped if the start does not commit
    return {};
  };
  first.log.emplace_back("session_started", plan_json);
  first.adopt = [k](const DurableCursor& c) { k->cursor_ = c.as<Cursor>(); };
  return std::pair{std::move(kind), std::move(first)};
}

Result<std::unique_ptr<CaptureKind>> CaptureKind::restore(Catalog& catalog, Camera& camera, LensOperator& lens,
                                                          const SessionProgress& open) {
  auto plan = plan_from_json(nlohmann::json::parse(open.plan_json, nullptr, false));
  if (!plan) return fail(plan.error().code, fmt::format("session {}: {}", open.session_id, plan.error().message));
  auto cursor = Cursor::from_json(nlohmann::json::parse(open.cursor_json, nullptr, false));
  if (!cursor) return fail(cursor.error().code, fmt::format("session {}: {}", open.session_id, cursor.error().message));
  std::unique_ptr<CaptureKind> kind(new CaptureKind(catalog, camera, lens, *plan));
  kind->cursor_ = *cursor;
  kind->session_id_ = open.session_id;
  kind->settings_ = plan->locked.value_or(apply_request(plan->requested, ExposureSettings{}));
  if (auto s = kind->load_gt(); !s) return std::unexpected(s.error());
  // Sim lens: what the operator had done in this scene (a real rig: nothing to replay).
  lens.start_scene(cursor->scene);
  lens.clean_lens();
  if (cursor->phase == Phase::Shoot && !cursor->degradation_kind.empty())
    lens.apply_degradation(cursor->degradation_kind, cursor->degradation);
  return kind;
}

Status CaptureKind::persist(Catalog& catalog, const std::string& state, const nlohmann::json& cursor) {
  return save_progress(catalog, session_id_, state, cursor.dump());
}

Status CaptureKind::prepare_devices() {
  if (auto s = open_and_lock(camera_, settings_); !s) return s;
  settings_checked_ = true;
  return load_sensor_noise();
}

// The newest finished sensor calibration of this body at this ISO. It is the same after any restart of this
// session: only one session of a root is open at a time, so none can finish while this one is open. A
// failure to ask (the body's identity, the catalogue) is an error, never a quiet fallback to per-frame
// noise: a pending shot must be judged with the same weights before and after a fault.
Status CaptureKind::load_sensor_noise() {
  sensor_noise_ = {};
  auto info = camera_.info();
  if (!info)
    return fail(info.error().code, "the camera's identity (for its sensor calibration): " + info.error().message,
                info.error().retryable);
  auto calibration = sensor_calibration_for(catalog_, info->model, info->serial, settings_.iso);
  if (!calibration) return std::unexpected(calibration.error());
  if (!*calibration) return {};  // none: the check measures each frame's noise
  const auto& c = **calibration;
  // Luminance, image units (1.0 = white): var(I) = read + gain * (I - black); below the black level the
  // read noise alone (SensorNoise follows its table between its ends, the line beyond).
  sensor_noise_.gain = c.luminance_gain;
  sensor_noise_.read_variance = std::max(0.0, c.luminance_read_variance - c.luminance_gain * c.black_level);
  sensor_noise_.table_signal = {c.black_level, 1.0};
  sensor_noise_.table_variance = {c.luminance_read_variance,
                                  c.luminance_read_variance + c.luminance_gain * (1.0 - c.black_level)};
  sensor_noise_.measured = true;
  return {};
}

StaticCheckOptions CaptureKind::check_options() const {
  StaticCheckOptions o = plan_.check;
  if (!o.sensor_noise.measured && sensor_noise_.measured) o.sensor_noise = sensor_noise_;
  return o;
}

Status CaptureKind::load_gt() {
  if (cursor_.gt_capture_id == 0) return {};
  auto stored = load_capture(catalog_, cursor_.gt_capture_id);
  if (!stored) return std::unexpected(stored.error());
  auto img = check_input(catalog_.root() / stored->path, cv::Mat());
  if (!img) return std::unexpected(img.error());
  gt_linear_ = *img;
  gt_exposure_ = stored->exposure;
  return {};
}

Step CaptureKind::advance_to(const Cursor& next) {
  Step s;
  s.cursor = next;
  s.activity = activity_of(next);
  s.adopt = [this](const DurableCursor& c) { cursor_ = c.as<Cursor>(); };
  return s;
}

std::function<Status(Catalog&, Step&)> CaptureKind::abort_write() {
  const RowId pending = cursor_.pending_capture_id;
  if (pending == 0) return {};
  return [pending](Catalog& c, Step& st) -> Status {
    // Shot, committed, never checked against its GT: it must not look like a good frame.
    if (auto s = set_capture_status(c, pending, "rejected"); !s) return s;
    st.log.emplace_back(
        "shot_unchecked",
        nlohmann::json{{"capture_id", pending}, {"reason", "the session was aborted before its static check"}});
    return {};
  };
}

Result<Step> CaptureKind::answer(const std::string& method, const nlohmann::json& params) {
  if (method == "confirm") return confirm(params);
  if (!cursor_.awaiting_decision)
    return fail(ErrorCode::BadInput, "nothing to " + method + ": no shot is waiting for a decision");
  Cursor next = cursor_;
  if (method == "retake") {
    next.awaiting_decision = false;
    next.take += 1;
  } else if (method == "skip") {
    next = after_skip(plan_, cursor_);
  } else if (method == "regt") {
    // The camera moved: earlier pairs of this scene stay valid, later shots pair with a new GT. The glass
    // has to be clean for it; the degradation is applied again afterwards.
    next.awaiting_decision = false;
    next.same_motion_rejects = 0;
    next.take += 1;  // the shot is taken again after the new GT; its earlier takes keep their files
    next.phase = Phase::Clean;
  } else {
    return fail(ErrorCode::BadInput, "unknown answer '" + method + "' (confirm, retake, skip, regt)");
  }
  Step s = advance_to(next);
  s.log.emplace_back(
      method, nlohmann::json{{"shot", cursor_.shot + 1}, {"take", cursor_.take}, {"reason", cursor_.rejected_reason}});
  return s;
}

Result<Step> CaptureKind::confirm(const nlohmann::json& params) {
  if (cursor_.awaiting_decision)
    return fail(ErrorCode::BadInput, "the last shot was rejected: answer with retake, skip or regt, not confirm");
  auto kind_param = string_param(params, "degradation");
  if (!kind_param) return std::unexpected(kind_param.error());
  auto note = string_param(params, "note");
  if (!note) return std::unexpected(note.error());
  Cursor next = cursor_;
  nlohmann::json ev = {{"phase", to_string(cursor_.phase)}, {"scene", cursor_.scene + 1}};
  std::function<Status(Catalog&, Step&)> write;
  std::function<void()> hands;  // what the operator's hands did, for the sim lens (after the commit)
  switch (cursor_.phase) {
    case Phase::Clean: {
      const bool new_scene = next.scene_id == 0;
      if (new_scene)
        write = [this, scene = next.scene](Catalog& c, Step& st) -> Status {
          auto id = c.add_scene(session_id_, scene, fmt::format("scene {}", scene + 1));
          if (!id) return std::unexpected(id.error());
          st.cursor.as<Cursor>().scene_id = *id;
          return {};
        };
      hands = [this, new_scene, scene = next.scene] {
        if (new_scene) lens_.start_scene(scene);
        lens_.clean_lens();
      };
      next.phase = Phase::Position;
      break;
    }
    case Phase::Position:
      next.phase = Phase::Gt;  // the GT series starts by locking and reading back the settings
      next.gt_shot = 0;
      next.gt_take += 1;
      hands = [this] { settings_checked_ = false; };
      break;
    case Phase::Degrade: {
      const bool again = next.degradation_id != 0;
      const std::string kind = again && kind_param->empty() ? next.degradation_kind : *kind_param;
      if (again &&
          kind !=
              next.degradation_kind)  // the pairs shot so far are of this kind: it is the same degradation, applied again
        return fail(
            ErrorCode::BadInput,
            fmt::format("degradation {} is {}: apply the {} again and confirm (or confirm --degradation {})",
                        next.degradation + 1, next.degradation_kind, next.degradation_kind, next.degradation_kind));
      if (!valid_kind(kind))
        return fail(
            ErrorCode::BadInput,
            kind.empty()
                ? "say what you applied: confirm with a degradation kind (oil, dust, fingerprint, scratch, other)"
                : "unknown degradation kind '" + kind + "' (oil, dust, fingerprint, scratch, other)");
      if (!again) {
        next.degradation_kind = kind;
        write = [this, scene_id = next.scene_id, idx = next.degradation, kind, n = *note](Catalog& c,
                                                                                          Step& st) -> Status {
          auto id = c.add_degradation(scene_id, idx, kind, n);
          if (!id) return std::unexpected(id.error());
          st.cursor.as<Cursor>().degradation_id = *id;
          return {};
        };
      }
      hands = [this, kind = next.degradation_kind, idx = next.degradation] { lens_.apply_degradation(kind, idx); };
      ev["degradation"] = next.degradation_kind;
      ev["note"] = *note;
      next.phase = Phase::Shoot;
      break;
    }
    case Phase::ClosingClean:
      hands = [this] { lens_.clean_lens(); };
      next.phase = Phase::ClosingGt;
      break;
    default:
      return fail(ErrorCode::BadInput, "nothing to confirm: the session is shooting");
  }
  Step s = advance_to(next);
  s.write = write;
  s.log.emplace_back("confirmed", ev);
  s.adopt = [this, hands](const DurableCursor& c) {
    cursor_ = c.as<Cursor>();
    if (hands) hands();
  };
  return s;
}

}  // namespace flarerig
