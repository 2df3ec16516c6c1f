// The sensor kind's registration: `sensor {plan}`, the operator's confirm, restore from its
// sensor_calibration row.
#include "daemon/engine/kind_registry.h"
#include "daemon/engine/kinds/sensor/sensor_kind.h"
#include "daemon/engine/kinds/sensor/sensor_start.h"
#include "daemon/engine/kinds/sensor/sensor_store.h"

namespace flarerig {
namespace {

const char kName[] = "sensor";

Result<BegunKind> begin_sensor(KindContext& ctx, const SensorPlan& plan) {
  auto begun = SensorKind::begin(ctx.catalog, *ctx.rig.camera, *ctx.rig.lens, plan);
  if (!begun) return std::unexpected(begun.error());
  return BegunKind{std::move(begun->first), std::move(begun->second)};
}

Result<bool> restore_sensor(KindContext& ctx) {
  auto open = load_open_sensor_calibration(ctx.catalog);
  if (!open) return std::unexpected(open.error());
  if (!*open) return false;
  const auto& row = **open;
  const std::string which = "sensor calibration " + std::to_string(row.id) + ": ";
  auto plan = sensor_plan_from_json(nlohmann::json::parse(row.plan_json, nullptr, false));
  if (!plan) return fail(plan.error().code, which + plan.error().message);
  const auto durable = nlohmann::json::parse(row.cursor_json, nullptr, false);
  auto cursor = SensorCursor::from_json(durable);
  if (!cursor) return fail(cursor.error().code, which + cursor.error().message);
  auto kind = SensorKind::restore(ctx.catalog, *ctx.rig.camera, *ctx.rig.lens, row.id, row.session_id, *plan, *cursor);
  if (!kind) return std::unexpected(kind.error());
  ctx.core.restore(std::move(*kind), row.state, durable);
  return true;
}

}  // namespace

KindRegistration sensor_registration() {
  KindRegistration r;
  r.name = kName;
  r.noun = "sensor calibration";
  r.requests = {start_request<SensorPlan>("sensor", kName, sensor_plan_from_json, begin_sensor),
                answer_request("confirm")};
  r.restore = restore_sensor;
  return r;
}

Status start_sensor_calibration(EngineCore& core, Catalog& catalog, Rig& rig, const SensorPlan& plan) {
  KindContext ctx{core, catalog, rig};
  return start_kind(ctx, *find_kind(kName), [&] { return begin_sensor(ctx, plan); });
}

}  // namespace flarerig
