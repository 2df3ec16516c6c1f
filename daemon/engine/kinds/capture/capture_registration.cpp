// The capture kind's registration: `start {plan}`, the operator's answers, restore from its progress row.
#include "daemon/catalog/progress.h"
#include "daemon/engine/kind_registry.h"
#include "daemon/engine/kinds/capture/capture_kind.h"
#include "daemon/engine/kinds/capture/capture_start.h"

namespace flarerig {
namespace {

const char kName[] = "capture";

Result<BegunKind> begin_capture(KindContext& ctx, const SessionPlan& plan) {
  auto begun = CaptureKind::begin(ctx.catalog, *ctx.rig.camera, *ctx.rig.lens, plan);
  if (!begun) return std::unexpected(begun.error());
  return BegunKind{std::move(begun->first), std::move(begun->second)};
}

Status check_confirm(const nlohmann::json& p) {
  for (const char* key : {"degradation", "note"})
    if (p.contains(key) && !p[key].is_string())
      return fail(ErrorCode::BadInput, std::string("parameter '") + key + "' must be a string");
  return {};
}

Result<bool> restore_capture(KindContext& ctx) {
  auto open = load_open_session(ctx.catalog);
  if (!open) return std::unexpected(open.error());
  if (!*open) return false;
  auto kind = CaptureKind::restore(ctx.catalog, *ctx.rig.camera, *ctx.rig.lens, **open);
  if (!kind) return std::unexpected(kind.error());
  ctx.core.restore(std::move(*kind), (*open)->state, nlohmann::json::parse((*open)->cursor_json, nullptr, false));
  return true;
}

}  // namespace

KindRegistration capture_registration() {
  KindRegistration r;
  r.name = kName;
  r.noun = "capture session";
  r.requests = {start_request<SessionPlan>("start", kName, plan_from_json, begin_capture),
                answer_request("confirm", check_confirm), answer_request("retake"), answer_request("skip"),
                answer_request("regt")};
  r.restore = restore_capture;
  return r;
}

Status start_capture(EngineCore& core, Catalog& catalog, Rig& rig, const SessionPlan& plan) {
  KindContext ctx{core, catalog, rig};
  return start_kind(ctx, *find_kind(kName), [&] { return begin_capture(ctx, plan); });
}

}  // namespace flarerig
