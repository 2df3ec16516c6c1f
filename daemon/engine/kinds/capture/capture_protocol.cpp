// The capture protocol's arithmetic: where the cursor goes after each step. Every phase change of a
// capture session is made here, as a pure function, so it is always part of the step's committed cursor.
#include <cmath>

#include "daemon/engine/kinds/capture/plan.h"

namespace flarerig {
namespace {

Cursor next_scene_or_done(const SessionPlan& plan, const Cursor& c) {
  Cursor n;
  n.scene = c.scene + 1;
  if (n.scene >= plan.scenes) n.phase = Phase::Done;
  return n;
}

Cursor end_of_degradation(const SessionPlan& plan, Cursor c) {
  c.degradation += 1;
  c.shot = 0;
  c.take = 1;
  c.degradation_id = 0;
  c.degradation_kind.clear();
  c.same_motion_rejects = 0;
  c.pending_capture_id = 0;
  c.next_shot_take = 0;
  if (c.degradation < plan.degradations)
    c.phase = Phase::Degrade;
  else if (plan.closing_gt)
    c.phase = Phase::ClosingClean;
  else
    return next_scene_or_done(plan, c);
  return c;
}

}  // namespace

Cursor after_gt_shot(const SessionPlan& plan, Cursor c, std::int64_t capture_id) {
  if (c.gt_shot == 0) c.gt_capture_id = capture_id;  // the first GT of a series is the reference
  c.gt_shot += 1;
  if (c.gt_shot >= plan.gt_shots) c.phase = Phase::Degrade;  // a regt mid-degradation: re-apply it next
  return c;
}

Cursor after_flare_step(const SessionPlan& plan, Cursor c, const std::optional<ShotVerdict>& checked,
                        std::int64_t captured) {
  const bool rejected = checked && !checked->accepted;
  if (checked) {
    if (rejected) {
      // The same motion again (within 0.1 px) on a re-shot frame: the camera really moved.
      const bool same = c.same_motion_rejects > 0 &&
                        std::hypot(checked->dx - c.last_reject_dx, checked->dy - c.last_reject_dy) < 0.1 &&
                        std::hypot(checked->dx, checked->dy) > 0;
      c.same_motion_rejects = same ? c.same_motion_rejects + 1 : 1;
      c.last_reject_dx = checked->dx;
      c.last_reject_dy = checked->dy;
      c.awaiting_decision = true;
      c.rejected_reason = checked->reason;
      c.undetermined = checked->undetermined;
      c.advice = checked->advice;
      if (captured) c.next_shot_take = std::max(c.next_shot_take, c.take) + 1;  // that file keeps its name
      c.shot = c.pending_shot;
      c.take = c.pending_take;
    } else {
      c.same_motion_rejects = 0;
      c.rejected_reason.clear();
      c.undetermined = false;
      c.advice.clear();
    }
    c.pending_capture_id = 0;
  }
  if (captured && !rejected) {
    c.pending_capture_id = captured;
    c.pending_shot = c.shot;
    c.pending_take = c.take;
    c.shot += 1;
    c.take = c.next_shot_take > 0 ? c.next_shot_take : 1;
    c.next_shot_take = 0;
  }
  if (!c.awaiting_decision && c.pending_capture_id == 0 && c.shot >= plan.shots) return end_of_degradation(plan, c);
  return c;
}

Cursor after_closing_gt(const SessionPlan& plan, Cursor c) { return next_scene_or_done(plan, c); }

Cursor after_skip(const SessionPlan& plan, Cursor c) {
  c.awaiting_decision = false;
  c.undetermined = false;
  c.advice.clear();
  c.rejected_reason.clear();
  c.same_motion_rejects = 0;
  c.shot += 1;
  c.take = c.next_shot_take > 0 ? c.next_shot_take : 1;
  c.next_shot_take = 0;
  return c.shot >= plan.shots ? end_of_degradation(plan, c) : c;
}

}  // namespace flarerig
