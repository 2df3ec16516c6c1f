// Multi-view plan and cursor <-> JSON, with the reasons a plan is refused.
#include "daemon/engine/kinds/multiview/multiview_plan.h"

#include "daemon/engine/json_fields.h"

namespace flarerig {
namespace {

constexpr const char* kWhat = "multiview plan";

}  // namespace

Result<MultiviewPlan> multiview_plan_from_json(const nlohmann::json& j) {
  if (!j.is_object()) return fail(ErrorCode::BadInput, "a multiview plan is a JSON object");
  MultiviewPlan p;
  if (auto k = only_known_keys(j,
                               {"version", "operator", "notes", "views", "slider", "step_mm", "sharpness_ratio",
                                "max_takes", "settings", "locked_settings"},
                               kWhat);
      !k)
    return std::unexpected(k.error());
  for (auto s : {read_field(j, "operator", p.operator_name, kWhat), read_field(j, "notes", p.notes, kWhat),
                 read_field(j, "views", p.views, kWhat), read_field(j, "slider", p.slider, kWhat),
                 read_field(j, "step_mm", p.step_mm, kWhat), read_field(j, "sharpness_ratio", p.sharpness_ratio, kWhat),
                 read_field(j, "max_takes", p.max_takes, kWhat), plain_text(p.operator_name, "operator", kWhat),
                 plain_text(p.notes, "notes", kWhat)})
    if (!s) return std::unexpected(s.error());
  if (p.operator_name.empty())
    return fail(ErrorCode::BadInput, "a multiview sequence needs an operator (--operator NAME)");
  if (p.views < 3)
    return fail(ErrorCode::BadInput,
                "a multiview sequence needs at least 3 views (got " + std::to_string(p.views) +
                    "): with two, a ghost and the scene point it covers cannot be told apart by their motion");
  if (p.views > 500) return fail(ErrorCode::BadInput, "at most 500 views per sequence");
  if (!(p.step_mm > 0) || p.step_mm > 1000) return fail(ErrorCode::BadInput, "--step-mm must be in (0, 1000] mm");
  if (!(p.sharpness_ratio > 0) || p.sharpness_ratio >= 1)
    return fail(ErrorCode::BadInput, "the sharpness ratio must be in (0, 1)");
  if (p.max_takes < 1 || p.max_takes > 20) return fail(ErrorCode::BadInput, "max takes must be 1..20");
  if (!p.slider.empty() && p.slider != "sim" && p.slider.rfind("grbl:", 0) != 0)
    return fail(ErrorCode::BadInput,
                "--slider wants 'sim' or 'grbl:PORT' (a GRBL axis, e.g. grbl:/dev/ttyUSB0), got '" + p.slider + "'");
  if (p.slider == "grbl:") return fail(ErrorCode::BadInput, "--slider grbl needs a port: grbl:/dev/ttyUSB0");
  if (j.contains("settings")) {
    auto r = settings_request_from_json(j["settings"]);
    if (!r) return std::unexpected(r.error());
    p.requested = *r;
  }
  if (j.contains("locked_settings")) {
    auto l = settings_from_json(j["locked_settings"]);
    if (!l) return std::unexpected(l.error());
    p.locked = *l;
  }
  return p;
}

nlohmann::json multiview_plan_to_json(const MultiviewPlan& p) {
  nlohmann::json j = {{"version", kMultiviewPlanVersion},
                      {"operator", p.operator_name},
                      {"notes", p.notes},
                      {"views", p.views},
                      {"slider", p.slider},
                      {"step_mm", p.step_mm},
                      {"sharpness_ratio", p.sharpness_ratio},
                      {"max_takes", p.max_takes},
                      {"settings", settings_request_to_json(p.requested)}};
  if (p.locked) j["locked_settings"] = settings_to_json(*p.locked);
  return j;
}

double slider_position_mm(const MultiviewPlan& plan, int view) { return plan.step_mm * view; }

nlohmann::json multiview_cursor_to_json(const MultiviewCursor& c) {
  return {{"version", kMultiviewCursorVersion},
          {"view", c.view},
          {"take", c.take},
          {"in_place", c.in_place},
          {"reference_sharpness", c.reference_sharpness}};
}

Result<MultiviewCursor> multiview_cursor_from_json(const nlohmann::json& j) {
  if (!j.is_object()) return fail(ErrorCode::BadInput, "a multiview cursor is a JSON object");
  MultiviewCursor c;
  for (auto s : {read_field(j, "view", c.view, "multiview cursor"), read_field(j, "take", c.take, "multiview cursor"),
                 read_field(j, "in_place", c.in_place, "multiview cursor"),
                 read_field(j, "reference_sharpness", c.reference_sharpness, "multiview cursor")})
    if (!s) return std::unexpected(s.error());
  return c;
}

nlohmann::json MultiviewCursor::to_json() const { return multiview_cursor_to_json(*this); }
Result<MultiviewCursor> MultiviewCursor::from_json(const nlohmann::json& j) { return multiview_cursor_from_json(j); }

}  // namespace flarerig
