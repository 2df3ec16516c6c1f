#include "daemon/api/engine_api.h"

#include <cstdlib>

namespace flarerig {
namespace {

Result<std::string> string_param(const nlohmann::json& p, const char* key, bool required) {
  if (!p.contains(key)) {
    if (required) return fail(ErrorCode::BadInput, std::string("missing parameter '") + key + "'");
    return std::string();
  }
  if (!p[key].is_string()) return fail(ErrorCode::BadInput, std::string("parameter '") + key + "' must be a string");
  return p[key].get<std::string>();
}

bool capture_open(const CaptureEngine& e) {
  const auto s = e.state();
  return s != EngineState::Idle && s != EngineState::Done && s != EngineState::Aborted;
}

}  // namespace

std::string default_socket_path(const std::string& root) {
  if (const char* xdg = std::getenv("XDG_RUNTIME_DIR"); xdg && *xdg) return std::string(xdg) + "/flarerigd.sock";
  return root.empty() ? std::string() : root + "/flarerigd.sock";
}

nlohmann::json daemon_status(const Engines& en) {
  nlohmann::json s = en.capture.status();
  s["mode"] = en.calibration.active() ? "calibration" : "capture";
  s["calibration"] = en.calibration.state() == EngineState::Idle ? nlohmann::json(nullptr) : en.calibration.status();
  return s;
}

Result<nlohmann::json> handle_request(Engines& en, const std::string& method, const nlohmann::json& p, bool& subscribe) {
  CaptureEngine& e = en.capture;
  CalibrationEngine& cal = en.calibration;
  auto done = [&](Status s) -> Result<nlohmann::json> {
    if (!s) return std::unexpected(s.error());
    return daemon_status(en);
  };
  if (method == "ping") return nlohmann::json{{"pong", true}};
  if (method == "status") return daemon_status(en);
  if (method == "subscribe") {
    subscribe = true;
    return daemon_status(en);
  }
  if (method == "calibrate") {
    if (!p.contains("plan")) return fail(ErrorCode::BadInput, "calibrate needs a 'plan' object");
    if (capture_open(e)) return fail(ErrorCode::BadInput, "a capture session is open: finish or abort it before a calibration run");
    auto plan = calibration_plan_from_json(p["plan"]);
    if (!plan) return std::unexpected(plan.error());
    return done(cal.start(*plan));
  }
  if (cal.active()) {
    if (method == "pause") {
      if (p.contains("immediate") && !p["immediate"].is_boolean()) return fail(ErrorCode::BadInput, "parameter 'immediate' must be true or false");
      return done(cal.pause(p.value("immediate", false)));
    }
    if (method == "resume") return done(cal.resume());
    if (method == "abort") {
      auto reason = string_param(p, "reason", true);
      if (!reason) return std::unexpected(reason.error());
      return done(cal.abort(*reason));
    }
    if (method == "start" || method == "confirm" || method == "retake" || method == "skip" || method == "regt")
      return fail(ErrorCode::BadInput, "a calibration run is open: '" + method + "' is for capture sessions (pause, resume or abort the run)");
  }
  if (method == "start") {
    if (!p.contains("plan")) return fail(ErrorCode::BadInput, "start needs a 'plan' object");
    auto plan = plan_from_json(p["plan"]);
    if (!plan) return std::unexpected(plan.error());
    return done(e.start(*plan));
  }
  if (method == "confirm") {
    auto kind = string_param(p, "degradation", false);
    if (!kind) return std::unexpected(kind.error());
    auto note = string_param(p, "note", false);
    if (!note) return std::unexpected(note.error());
    return done(e.confirm({*kind, *note}));
  }
  if (method == "retake") return done(e.retake());
  if (method == "skip") return done(e.skip());
  if (method == "regt") return done(e.regt());
  if (method == "pause") {
    if (p.contains("immediate") && !p["immediate"].is_boolean()) return fail(ErrorCode::BadInput, "parameter 'immediate' must be true or false");
    return done(e.pause(p.value("immediate", false)));
  }
  if (method == "resume") return done(e.resume());
  if (method == "abort") {
    auto reason = string_param(p, "reason", true);
    if (!reason) return std::unexpected(reason.error());
    return done(e.abort(*reason));
  }
  return fail(ErrorCode::BadInput, "unknown method '" + method +
                                       "' (status, start, confirm, retake, skip, regt, calibrate, pause, resume, abort, subscribe, ping)");
}

}  // namespace flarerig
