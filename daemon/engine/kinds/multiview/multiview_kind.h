// MultiviewKind: a multi-view sequence (issue #15 part 2) as a session kind on the engine core.
//
//   POSITION (operator confirms) -> view 0 -> [MOVE (operator) | slider move] -> view 1 -> ... -> done
//   per view: slider move (if any), settings read back, one take, sharpness against the first view,
//   ghost analysis (image mode); a blurred take is kept as rejected and the view is shot again.
//
// The cursor (view, take, in place) is the truth; where the slider stands is device state, forgotten
// after a fault or a restart (the slider re-homes and moves back to the cursor's view).
#pragma once
#include <memory>
#include <string>

#include "daemon/engine/kinds/multiview/multiview_plan.h"
#include "daemon/engine/session_kind.h"
#include "drivers/camera.h"
#include "drivers/plate.h"

namespace flarerig {

class MultiviewKind final : public SessionKind {
 public:
  // `slider` (may be null: the operator moves the camera) is the rig's; `owned_slider` one made for the
  // plan's `--slider grbl:PORT` (then `slider` points at it).
  static Result<std::pair<std::unique_ptr<MultiviewKind>, Step>> begin(Catalog& catalog, Camera& camera, Plate* slider,
                                                                       std::unique_ptr<Plate> owned_slider,
                                                                       const MultiviewPlan& plan);
  static Result<std::unique_ptr<MultiviewKind>> restore(Catalog& catalog, Camera& camera, Plate* slider,
                                                        std::unique_ptr<Plate> owned_slider, const MultiviewPlan& plan,
                                                        RowId sequence_id, RowId session_id, RowId scene_id,
                                                        const nlohmann::json& cursor);

  std::string name() const override { return "multiview"; }
  RowId session_id() const override { return session_id_; }
  Status persist(Catalog& catalog, const std::string& state, const nlohmann::json& cursor) override;
  Activity activity() const override { return activity_of(cursor_); }
  DurableCursor cursor() const override { return cursor_; }
  Status prepare_devices() override;
  void release_devices() override;
  void watch(const Interrupt* interrupt) override;
  Result<Step> work() override;
  Result<Step> answer(const std::string& method, const nlohmann::json& params) override;
  nlohmann::json prompt(EngineState state, const std::string& fault) const override;
  nlohmann::json progress() const override { return progress_of(cursor_); }
  nlohmann::json status() const override;
  nlohmann::json event_tags() const override { return {{"view_sequence_id", sequence_id_}}; }

 private:
  MultiviewKind(Catalog& catalog, Camera& camera, Plate* slider, std::unique_ptr<Plate> owned, MultiviewPlan plan)
      : catalog_(catalog), camera_(camera), slider_(slider), owned_slider_(std::move(owned)), plan_(std::move(plan)) {}
  Activity activity_of(const MultiviewCursor& c) const;
  nlohmann::json progress_of(const MultiviewCursor& c) const;
  Result<Step> shoot_view();

  Catalog& catalog_;
  Camera& camera_;
  Plate* slider_;
  std::unique_ptr<Plate> owned_slider_;
  MultiviewPlan plan_;
  MultiviewCursor cursor_;
  RowId sequence_id_ = 0, session_id_ = 0, scene_id_ = 0;
  int slider_at_view_ = -1;  // device state: the view the slider stands at (-1 unknown)
  nlohmann::json last_view_ = nullptr;
};

}  // namespace flarerig
