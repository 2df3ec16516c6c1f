#include "daemon/api/engine_api.h"

#include <cstdlib>

namespace flarerig {
namespace {

Status check_string(const nlohmann::json& p, const char* key, bool required) {
  if (!p.contains(key)) {
    if (required) return fail(ErrorCode::BadInput, std::string("missing parameter '") + key + "'");
    return {};
  }
  if (!p[key].is_string()) return fail(ErrorCode::BadInput, std::string("parameter '") + key + "' must be a string");
  return {};
}

Status check_params(const std::string& method, const nlohmann::json& p) {
  if (method == "start" || method == "calibrate") {
    if (!p.contains("plan") || !p["plan"].is_object()) return fail(ErrorCode::BadInput, method + " needs a 'plan' object");
    return {};
  }
  if (method == "confirm") {
    if (auto s = check_string(p, "degradation", false); !s) return s;
    return check_string(p, "note", false);
  }
  if (method == "pause") {
    if (p.contains("immediate") && !p["immediate"].is_boolean()) return fail(ErrorCode::BadInput, "parameter 'immediate' must be true or false");
    return {};
  }
  if (method == "abort") return check_string(p, "reason", false);
  if (method == "retake" || method == "skip" || method == "regt" || method == "resume") return {};
  return fail(ErrorCode::BadInput, "unknown method '" + method +
                                       "' (status, start, confirm, retake, skip, regt, calibrate, pause, resume, abort, subscribe, ping)");
}

}  // namespace

std::string default_socket_path(const std::string& root) {
  if (const char* xdg = std::getenv("XDG_RUNTIME_DIR"); xdg && *xdg) return std::string(xdg) + "/flarerigd.sock";
  return root.empty() ? std::string() : root + "/flarerigd.sock";
}

std::optional<Result<nlohmann::json>> handle_request(EngineHost& host, const std::string& method, const nlohmann::json& p, bool& subscribe,
                                                     JsonLineServer::Respond later) {
  if (method == "ping") return nlohmann::json{{"pong", true}};
  if (method == "status") return host.status();
  if (method == "subscribe") {
    subscribe = true;
    return host.status();
  }
  if (auto s = check_params(method, p); !s) return std::unexpected(s.error());
  host.post(method, p, std::move(later));
  return std::nullopt;
}

}  // namespace flarerig
