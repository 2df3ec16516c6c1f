// The calibration kind's registration: `calibrate {plan}`, restore from its calibration_run row.
#include "daemon/catalog/calibration_store.h"
#include "daemon/engine/kind_registry.h"
#include "daemon/engine/kinds/calibration/calibration_kind.h"
#include "daemon/engine/kinds/calibration/calibration_start.h"

namespace flarerig {
namespace {

const char kName[] = "calibration";

Result<BegunKind> begin_calibration(KindContext& ctx, const CalibrationPlan& plan) {
  auto begun = CalibrationKind::begin(ctx.catalog, *ctx.rig.camera, ctx.rig.plate.get(), *ctx.rig.lens, plan);
  if (!begun) return std::unexpected(begun.error());
  return BegunKind{std::move(begun->first), std::move(begun->second)};
}

Result<bool> restore_calibration(KindContext& ctx) {
  auto run = load_open_calibration(ctx.catalog);
  if (!run) return std::unexpected(run.error());
  if (!*run) return false;
  auto kind = CalibrationKind::restore(ctx.catalog, *ctx.rig.camera, ctx.rig.plate.get(), *ctx.rig.lens, **run);
  if (!kind) return std::unexpected(kind.error());
  ctx.core.restore(std::move(*kind), (*run)->state, nlohmann::json::parse((*run)->cursor_json, nullptr, false));
  return true;
}

}  // namespace

KindRegistration calibration_registration() {
  KindRegistration r;
  r.name = kName;
  r.noun = "calibration run";
  r.requests = {start_request<CalibrationPlan>("calibrate", kName, calibration_plan_from_json, begin_calibration)};
  r.restore = restore_calibration;
  r.status_key = "calibration";  // clients written for the two-engine daemon read the run's status there
  return r;
}

Status start_calibration(EngineCore& core, Catalog& catalog, Rig& rig, const CalibrationPlan& plan) {
  KindContext ctx{core, catalog, rig};
  return start_kind(ctx, *find_kind(kName), [&] { return begin_calibration(ctx, plan); });
}

}  // namespace flarerig
