// A multi-view sequence plan (V views of one static scene, how the camera moves between them, the
// sharpness rule) and its cursor (which view, which take, whether the camera is in place). Both
// round-trip through JSON: the catalogue stores them, the socket API carries the plan.
#pragma once
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "daemon/engine/kinds/capture/plan.h"
#include "drivers/core/error.h"
#include "drivers/core/frame.h"

namespace flarerig {

struct MultiviewPlan {
  std::string operator_name, notes;
  int views = 5;                 // V >= 3: fewer views cannot separate a ghost from the scene
  std::string slider;            // "": the operator moves the camera; "sim" or "grbl:PORT": a slider axis (X)
  double step_mm = 50;           // camera translation between views
  double sharpness_ratio = 0.6;  // a take sharper than this fraction of the first view's is kept
  int max_takes = 3;             // blurred takes of one view before the operator is asked
  SettingsRequest requested;
  std::optional<ExposureSettings> locked;
};
inline constexpr int kMultiviewPlanVersion = 1;

Result<MultiviewPlan> multiview_plan_from_json(const nlohmann::json& j);
nlohmann::json multiview_plan_to_json(const MultiviewPlan& plan);
// Where the slider stands for a view: view * step_mm.
double slider_position_mm(const MultiviewPlan& plan, int view);

struct MultiviewCursor {
  int view = 0;                    // next view to shoot (== views: finished)
  int take = 0;                    // next take of that view (a blurred take is kept and shot again)
  bool in_place = false;           // the operator has confirmed the camera is at this view's position
  double reference_sharpness = 0;  // the first view's, once shot
  // The persisted form (the kind's catalogue row): only the core's commit and restore cross it.
  nlohmann::json to_json() const;
  static Result<MultiviewCursor> from_json(const nlohmann::json& j);
};
inline constexpr int kMultiviewCursorVersion = 1;

nlohmann::json multiview_cursor_to_json(const MultiviewCursor& c);
Result<MultiviewCursor> multiview_cursor_from_json(const nlohmann::json& j);

}  // namespace flarerig
