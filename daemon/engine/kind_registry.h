// The session kinds the engine knows, each registered once (kinds/kind_list.cpp): its name, what the
// operator calls it, the requests it answers (its start request parses the plan and begins the session)
// and how it finds and rebuilds its open record after a restart. Nothing outside the registry compares a
// kind's or a method's name: the API, the host and restore ask the registry.
#pragma once
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "daemon/engine/rig.h"
#include "daemon/engine/engine_core.h"

namespace flarerig {

// What a kind's handlers work with: the engine core, its catalogue and the rig it drives.
struct KindContext {
  EngineCore& core;
  Catalog& catalog;
  Rig& rig;
};

struct KindRequest {
  std::string method;
  std::function<Status(const nlohmann::json& params)> check;  // the params' shape, before the request queues
  std::function<Status(KindContext&, const nlohmann::json& params)> handle;  // on the engine's worker
};

struct KindRegistration {
  std::string name;  // SessionKind::name(), the status's "mode"
  std::string noun;  // what the operator is told is open: "capture session", "calibration run"
  std::vector<KindRequest> requests;
  // Finds the kind's open record in the catalogue and hands it, rebuilt, to ctx.core; false: it has none.
  std::function<Result<bool>(KindContext&)> restore;
  // The daemon status also carries the kind's status under this key while it is the session (old clients).
  std::string status_key;
};

using BegunKind = std::pair<std::unique_ptr<SessionKind>, Step>;

// Every registered kind, in the order restore looks for an open record.
const std::vector<KindRegistration>& session_kinds();
const KindRegistration* find_kind(const std::string& name);
const KindRequest* find_kind_request(const std::string& method);
std::vector<std::string> kind_methods();

// Starts a session through `begin` unless one is open (the error names the open kind).
Status start_kind(KindContext& ctx, const KindRegistration& kind, const std::function<Result<BegunKind>()>& begin);

// A kind's start request: `method` {"plan": {...}}, parsed by `parse`, begun by `begin`.
template <typename Plan, typename Parse, typename Begin>
KindRequest start_request(std::string method, const std::string& kind_name, Parse parse, Begin begin) {
  KindRequest r;
  r.method = method;
  r.check = [method](const nlohmann::json& p) -> Status {
    if (!p.contains("plan") || !p["plan"].is_object())
      return fail(ErrorCode::BadInput, method + " needs a 'plan' object");
    return {};
  };
  r.handle = [kind_name, parse, begin](KindContext& ctx, const nlohmann::json& p) -> Status {
    Result<Plan> plan = parse(p.value("plan", nlohmann::json()));
    if (!plan) return std::unexpected(plan.error());
    return start_kind(ctx, *find_kind(kind_name), [&]() -> Result<BegunKind> { return begin(ctx, *plan); });
  };
  return r;
}

// An operator's answer to the open session's prompt (the open kind decides whether it takes it).
KindRequest answer_request(std::string method, std::function<Status(const nlohmann::json&)> check = {});

// The open session of the dataset, whatever its kind, as it was committed.
Status restore_open_session(KindContext& ctx);

// The daemon's status: the core's, plus each kind's status_key (its status while it is the session);
// idle, its mode is the first registered kind's.
nlohmann::json daemon_status_of(const nlohmann::json& core_status);

}  // namespace flarerig
