#include "daemon/engine/session_start.h"

#include "daemon/engine/calibration_kind.h"
#include "daemon/engine/capture_kind.h"
#include "daemon/catalog/view_store.h"
#include "daemon/engine/multiview_kind.h"

namespace flarerig {

Status start_capture(EngineCore& core, Catalog& catalog, Rig& rig, const SessionPlan& plan) {
  if (core.open())
    return fail(ErrorCode::BadInput, "a " + core.kind()->name() + " session is open: finish or abort it first");
  auto begun = CaptureKind::begin(catalog, *rig.camera, *rig.lens, plan);
  if (!begun) return std::unexpected(begun.error());
  return core.start(std::move(begun->first), std::move(begun->second));
}

Status start_calibration(EngineCore& core, Catalog& catalog, Rig& rig, const CalibrationPlan& plan) {
  if (core.open())
    return fail(ErrorCode::BadInput, core.kind()->name() == "capture"
                                         ? "a capture session is open: finish or abort it before a calibration run"
                                         : "a calibration run is open: finish or abort it first");
  auto begun = CalibrationKind::begin(catalog, *rig.camera, rig.plate.get(), *rig.lens, plan);
  if (!begun) return std::unexpected(begun.error());
  return core.start(std::move(begun->first), std::move(begun->second));
}

namespace {

// The slider a plan names: none, the sim rig's, or a GRBL axis opened through the plate driver.
Result<std::pair<Plate*, std::unique_ptr<Plate>>> slider_for(Rig& rig, const std::string& spec) {
  if (spec.empty()) return std::pair<Plate*, std::unique_ptr<Plate>>{nullptr, nullptr};
  if (spec == "sim") {
    if (!rig.slider)
      return fail(ErrorCode::BadInput,
                  "--slider sim needs the sim rig (flarerigd --sim); on a real rig use --slider grbl:PORT");
    return std::pair<Plate*, std::unique_ptr<Plate>>{rig.slider.get(), nullptr};
  }
  auto plate = make_default_registry().make_plate(spec);
  if (!plate) return std::unexpected(plate.error());
  Plate* p = plate->get();
  return std::pair<Plate*, std::unique_ptr<Plate>>{p, std::move(*plate)};
}

}  // namespace

Status start_multiview(EngineCore& core, Catalog& catalog, Rig& rig, const MultiviewPlan& plan) {
  if (core.open())
    return fail(ErrorCode::BadInput,
                "a " + core.kind()->name() + " session is open: finish or abort it before a multiview sequence");
  auto slider = slider_for(rig, plan.slider);
  if (!slider) return std::unexpected(slider.error());
  auto begun = MultiviewKind::begin(catalog, *rig.camera, slider->first, std::move(slider->second), plan);
  if (!begun) return std::unexpected(begun.error());
  return core.start(std::move(begun->first), std::move(begun->second));
}

Status restore_open_session(EngineCore& core, Catalog& catalog, Rig& rig) {
  auto capture = load_open_session(catalog);
  if (!capture) return std::unexpected(capture.error());
  if (*capture) {
    auto kind = CaptureKind::restore(catalog, *rig.camera, *rig.lens, **capture);
    if (!kind) return std::unexpected(kind.error());
    core.restore(std::move(*kind), (*capture)->state, nlohmann::json::parse((*capture)->cursor_json, nullptr, false));
    return {};
  }
  auto run = load_open_calibration(catalog);
  if (!run) return std::unexpected(run.error());
  if (*run) {
    auto kind = CalibrationKind::restore(catalog, *rig.camera, rig.plate.get(), *rig.lens, **run);
    if (!kind) return std::unexpected(kind.error());
    core.restore(std::move(*kind), (*run)->state, nlohmann::json::parse((*run)->cursor_json, nullptr, false));
    return {};
  }
  auto seq = load_open_view_sequence(catalog);
  if (!seq) return std::unexpected(seq.error());
  if (*seq) {
    const auto& row = **seq;
    auto plan = multiview_plan_from_json(nlohmann::json::parse(row.plan_json, nullptr, false));
    if (!plan) return fail(plan.error().code, "view sequence " + std::to_string(row.id) + ": " + plan.error().message);
    auto slider = slider_for(rig, plan->slider);
    if (!slider)
      return fail(slider.error().code, "view sequence " + std::to_string(row.id) + ": " + slider.error().message);
    const auto cursor = nlohmann::json::parse(row.cursor_json, nullptr, false);
    auto kind = MultiviewKind::restore(catalog, *rig.camera, slider->first, std::move(slider->second), *plan, row.id,
                                       row.session_id, row.scene_id, cursor);
    if (!kind) return std::unexpected(kind.error());
    core.restore(std::move(*kind), row.state, cursor);
  }
  return {};
}

}  // namespace flarerig
