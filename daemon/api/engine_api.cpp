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

Result<nlohmann::json> done(CaptureEngine& e, Status s) {
  if (!s) return std::unexpected(s.error());
  return e.status();
}

}  // namespace

std::string default_socket_path(const std::string& root) {
  if (const char* xdg = std::getenv("XDG_RUNTIME_DIR"); xdg && *xdg) return std::string(xdg) + "/flarerigd.sock";
  return root.empty() ? std::string() : root + "/flarerigd.sock";
}

Result<nlohmann::json> handle_request(CaptureEngine& e, const std::string& method, const nlohmann::json& p, bool& subscribe) {
  if (method == "ping") return nlohmann::json{{"pong", true}};
  if (method == "status") return e.status();
  if (method == "subscribe") {
    subscribe = true;
    return e.status();
  }
  if (method == "start") {
    if (!p.contains("plan")) return fail(ErrorCode::BadInput, "start needs a 'plan' object");
    auto plan = plan_from_json(p["plan"]);
    if (!plan) return std::unexpected(plan.error());
    return done(e, e.start(*plan));
  }
  if (method == "confirm") {
    auto kind = string_param(p, "degradation", false);
    if (!kind) return std::unexpected(kind.error());
    auto note = string_param(p, "note", false);
    if (!note) return std::unexpected(note.error());
    return done(e, e.confirm({*kind, *note}));
  }
  if (method == "retake") return done(e, e.retake());
  if (method == "skip") return done(e, e.skip());
  if (method == "regt") return done(e, e.regt());
  if (method == "pause") {
    if (p.contains("immediate") && !p["immediate"].is_boolean()) return fail(ErrorCode::BadInput, "parameter 'immediate' must be true or false");
    return done(e, e.pause(p.value("immediate", false)));
  }
  if (method == "resume") return done(e, e.resume());
  if (method == "abort") {
    auto reason = string_param(p, "reason", true);
    if (!reason) return std::unexpected(reason.error());
    return done(e, e.abort(*reason));
  }
  return fail(ErrorCode::BadInput, "unknown method '" + method +
                                       "' (status, start, confirm, retake, skip, regt, pause, resume, abort, subscribe, ping)");
}

}  // namespace flarerig
