#include "daemon/api/engine_api.h"

#include <algorithm>
#include <cstdlib>

#include "daemon/api/request_line.h"
#include "daemon/engine/kind_registry.h"

namespace flarerig {
namespace {

const KindRequestChecks& kind_request_checks() {
  static const KindRequestChecks checks = [] {
    KindRequestChecks out;
    for (const auto& k : session_kinds())
      for (const auto& r : k.requests)
        if (std::find_if(out.begin(), out.end(), [&](const auto& c) { return c.first == r.method; }) == out.end())
          out.emplace_back(r.method, r.check);
    return out;
  }();
  return checks;
}

}  // namespace

std::string default_socket_path(const std::string& root) {
  if (const char* xdg = std::getenv("XDG_RUNTIME_DIR"); xdg && *xdg) return std::string(xdg) + "/flarerigd.sock";
  return root.empty() ? std::string() : root + "/flarerigd.sock";
}

std::optional<Result<nlohmann::json>> handle_request(EngineHost& host, const std::string& method,
                                                     const nlohmann::json& p, bool& subscribe,
                                                     JsonLineServer::Respond later) {
  if (method == "ping") return nlohmann::json{{"pong", true}};
  if (method == "status") return host.status();
  if (method == "subscribe") {
    subscribe = true;
    return host.status();
  }
  if (auto s = check_request_params(method, p, kind_request_checks()); !s) return std::unexpected(s.error());
  host.post(method, p, std::move(later));
  return std::nullopt;
}

}  // namespace flarerig
