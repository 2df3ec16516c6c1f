// The registry's lookups, the one restore path and the start guard every kind shares.
#include <algorithm>

#include "daemon/engine/kind_registry.h"

namespace flarerig {

std::vector<KindRegistration> registered_kinds();  // kinds/kind_list.cpp

const std::vector<KindRegistration>& session_kinds() {
  static const std::vector<KindRegistration> kinds = registered_kinds();
  return kinds;
}

const KindRegistration* find_kind(const std::string& name) {
  for (const auto& k : session_kinds())
    if (k.name == name) return &k;
  return nullptr;
}

const KindRequest* find_kind_request(const std::string& method) {
  for (const auto& k : session_kinds())
    for (const auto& r : k.requests)
      if (r.method == method) return &r;
  return nullptr;
}

std::vector<std::string> kind_methods() {
  std::vector<std::string> out;
  for (const auto& k : session_kinds())
    for (const auto& r : k.requests)
      if (std::find(out.begin(), out.end(), r.method) == out.end()) out.push_back(r.method);
  return out;
}

Status start_kind(KindContext& ctx, const KindRegistration& kind, const std::function<Result<BegunKind>()>& begin) {
  if (ctx.core.open()) {
    const KindRegistration* open = find_kind(ctx.core.kind()->name());
    const std::string what = open ? open->noun : ctx.core.kind()->name() + " session";
    return fail(ErrorCode::BadInput, "a " + what + " is open: finish or abort it before a " + kind.noun);
  }
  auto begun = begin();
  if (!begun) return std::unexpected(begun.error());
  return ctx.core.start(std::move(begun->first), std::move(begun->second));
}

KindRequest answer_request(std::string method, std::function<Status(const nlohmann::json&)> check) {
  KindRequest r;
  r.method = method;
  r.check = check ? std::move(check) : [](const nlohmann::json&) -> Status { return {}; };
  r.handle = [method](KindContext& ctx, const nlohmann::json& p) { return ctx.core.answer(method, p); };
  return r;
}

Status restore_open_session(KindContext& ctx) {
  for (const auto& k : session_kinds()) {
    auto found = k.restore(ctx);
    if (!found) return std::unexpected(found.error());
    if (*found) return {};
  }
  return {};
}

nlohmann::json daemon_status_of(const nlohmann::json& s) {
  nlohmann::json out = s;
  // Idle, the daemon has always said "capture": the first registered kind.
  if (!s.contains("mode") || s.at("mode").is_null()) out["mode"] = session_kinds().front().name;
  const std::string mode = out["mode"].is_string() ? out["mode"].get<std::string>() : std::string();
  for (const auto& k : session_kinds())
    if (!k.status_key.empty()) out[k.status_key] = mode == k.name ? s : nlohmann::json(nullptr);
  return out;
}

}  // namespace flarerig
