// A session plan (what the operator asked for) and the cursor (where the session stands in it); both
// round-trip through JSON because the catalogue stores them and the socket API carries them.
#pragma once
#include <cstdint>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "daemon/analysis/static_check.h"
#include "drivers/core/error.h"
#include "drivers/core/frame.h"

namespace flarerig {

// What the operator asked to lock; a field left out keeps what the camera is set to.
struct SettingsRequest {
  std::optional<int> iso;
  std::optional<double> shutter_s, aperture_f;
  std::optional<std::string> white_balance;
  bool empty() const { return !iso && !shutter_s && !aperture_f && !white_balance; }
};
ExposureSettings apply_request(const SettingsRequest& request, ExposureSettings camera);
Result<SettingsRequest> settings_request_from_json(const nlohmann::json& j);
nlohmann::json settings_request_to_json(const SettingsRequest& r);

// Plans and cursors carry a version; readers take every field a later version added with its default,
// so a session left open by one version resumes under the next.
inline constexpr int kPlanVersion = 2;
inline constexpr int kCursorVersion = 2;

struct SessionPlan {
  std::string operator_name;
  std::string notes;
  int scenes = 1;
  int gt_shots = 1;                        // N
  int degradations = 3;                    // K per scene
  int shots = 2;                           // M per degradation
  bool closing_gt = false;                 // re-clean and re-shoot the GT at the end of each scene
  SettingsRequest requested;               // what the operator asked for (the rest: as the camera is)
  std::optional<ExposureSettings> locked;  // what start() locked: the camera's settings + the request
  StaticCheckOptions check;
};

Result<SessionPlan> plan_from_json(const nlohmann::json& j);
nlohmann::json plan_to_json(const SessionPlan& plan);

// Protocol phases of one scene, in order. Awaiting phases need the operator; the others shoot.
enum class Phase { Clean, Position, Gt, Degrade, Shoot, ClosingClean, ClosingGt, Done };
std::string to_string(Phase phase);
Result<Phase> phase_from_string(const std::string& s);
bool phase_needs_operator(Phase phase);

struct Cursor {
  Phase phase = Phase::Clean;
  int scene = 0;        // 0-based
  int gt_shot = 0;      // next GT shot index
  int degradation = 0;  // 0-based index within the scene
  int shot = 0;         // next shot index within the degradation
  int take = 1;         // take of the current shot (retakes count up)
  int gt_take = 0;      // how many GTs this scene has had (re-shot GTs count up)
  std::int64_t scene_id = 0, gt_capture_id = 0, degradation_id = 0;
  std::string degradation_kind;
  bool awaiting_decision = false;  // a rejected shot waits for retake / skip / regt
  std::string rejected_reason;
  // Consecutive rejections of this shot that measured the same motion (a real bump: regt is the way on).
  int same_motion_rejects = 0;
  double last_reject_dx = 0, last_reject_dy = 0;
  // Pipelining: the flare shot captured and committed, whose static check runs while the next shot is
  // captured (0: none). `shot` / `take` are then those of the next capture.
  std::int64_t pending_capture_id = 0;
  int pending_shot = 0, pending_take = 1;
  int next_shot_take = 0;  // the take of shot+1 when a capture of it was invalidated (0: take 1)
  // The waiting shot's check could not decide (not a rejection of the shot: of the measurement).
  bool undetermined = false;
  std::string advice;
  // The persisted form (the kind's catalogue row): only the core's commit and restore cross it.
  nlohmann::json to_json() const;
  static Result<Cursor> from_json(const nlohmann::json& j);
};

// What the static check said of the pending shot.
struct ShotVerdict {
  bool accepted = false;
  bool undetermined = false;  // the check could not tell static from moved: its own prompt, with advice
  std::string reason, advice;
  double dx = 0, dy = 0;
};

// The protocol's arithmetic, pure functions of plan and cursor (every phase change happens here).
Cursor after_gt_shot(const SessionPlan& plan, Cursor c, std::int64_t capture_id);
// One pipelined flare step: the verdict of the pending shot (if there was one) and the id of the shot
// captured in this step (0: none). A rejected pending shot sends the cursor back to it; a shot captured
// meanwhile is invalidated (the caller marks it) and shot again later under the next take.
Cursor after_flare_step(const SessionPlan& plan, Cursor c, const std::optional<ShotVerdict>& checked,
                        std::int64_t captured);
Cursor after_closing_gt(const SessionPlan& plan, Cursor c);
Cursor after_skip(const SessionPlan& plan, Cursor c);

nlohmann::json cursor_to_json(const Cursor& c);
Result<Cursor> cursor_from_json(const nlohmann::json& j);

}  // namespace flarerig
