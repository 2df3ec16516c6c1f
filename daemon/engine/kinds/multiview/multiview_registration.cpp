// The multiview kind's registration: `multiview {plan}`, the operator's confirm, restore from its
// view_sequence row (the slider the plan names is made again).
#include "daemon/catalog/view_store.h"
#include "daemon/engine/kind_registry.h"
#include "daemon/engine/kinds/multiview/multiview_kind.h"
#include "daemon/engine/kinds/multiview/multiview_start.h"

namespace flarerig {
namespace {

const char kName[] = "multiview";

// The slider a plan names: none, the sim rig's, or a GRBL axis opened through the plate driver.
Result<std::pair<Plate*, std::unique_ptr<Plate>>> slider_for(Rig& rig, const std::string& spec) {
  if (spec.empty()) return std::pair<Plate*, std::unique_ptr<Plate>>{nullptr, nullptr};
  if (spec == "sim") {
    if (!rig.slider)
      return fail(ErrorCode::BadInput,
                  "--slider sim needs the sim rig (flarerigd --sim); on a real rig use --slider grbl:PORT");
    return std::pair<Plate*, std::unique_ptr<Plate>>{rig.slider.get(), nullptr};
  }
  if (!rig.devices)
    return fail(ErrorCode::BadInput, "this rig makes no devices: --slider " + spec + " cannot be opened");
  auto plate = rig.devices->make_plate(spec);
  if (!plate) return std::unexpected(plate.error());
  Plate* p = plate->get();
  return std::pair<Plate*, std::unique_ptr<Plate>>{p, std::move(*plate)};
}

Result<BegunKind> begin_multiview(KindContext& ctx, const MultiviewPlan& plan) {
  auto slider = slider_for(ctx.rig, plan.slider);
  if (!slider) return std::unexpected(slider.error());
  auto begun = MultiviewKind::begin(ctx.catalog, *ctx.rig.camera, slider->first, std::move(slider->second), plan);
  if (!begun) return std::unexpected(begun.error());
  return BegunKind{std::move(begun->first), std::move(begun->second)};
}

Result<bool> restore_multiview(KindContext& ctx) {
  auto seq = load_open_view_sequence(ctx.catalog);
  if (!seq) return std::unexpected(seq.error());
  if (!*seq) return false;
  const auto& row = **seq;
  const std::string which = "view sequence " + std::to_string(row.id) + ": ";
  auto plan = multiview_plan_from_json(nlohmann::json::parse(row.plan_json, nullptr, false));
  if (!plan) return fail(plan.error().code, which + plan.error().message);
  auto slider = slider_for(ctx.rig, plan->slider);
  if (!slider) return fail(slider.error().code, which + slider.error().message);
  const auto cursor = nlohmann::json::parse(row.cursor_json, nullptr, false);
  auto kind = MultiviewKind::restore(ctx.catalog, *ctx.rig.camera, slider->first, std::move(slider->second), *plan,
                                     row.id, row.session_id, row.scene_id, cursor);
  if (!kind) return std::unexpected(kind.error());
  ctx.core.restore(std::move(*kind), row.state, cursor);
  return true;
}

}  // namespace

KindRegistration multiview_registration() {
  KindRegistration r;
  r.name = kName;
  r.noun = "multiview sequence";
  r.requests = {start_request<MultiviewPlan>("multiview", kName, multiview_plan_from_json, begin_multiview),
                answer_request("confirm"), answer_request("retake"), answer_request("skip")};
  r.restore = restore_multiview;
  return r;
}

Status start_multiview(EngineCore& core, Catalog& catalog, Rig& rig, const MultiviewPlan& plan) {
  KindContext ctx{core, catalog, rig};
  return start_kind(ctx, *find_kind(kName), [&] { return begin_multiview(ctx, plan); });
}

}  // namespace flarerig
