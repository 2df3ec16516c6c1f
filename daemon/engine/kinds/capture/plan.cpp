#include "daemon/engine/kinds/capture/plan.h"

#include <array>

#include <fmt/format.h>

#include "daemon/engine/json_fields.h"

namespace flarerig {
namespace {

constexpr std::array<const char*, 8> kPhaseNames = {"clean", "position",      "gt",         "degrade",
                                                    "shoot", "closing_clean", "closing_gt", "done"};

}  // namespace

std::string to_string(Phase phase) { return kPhaseNames[static_cast<size_t>(phase)]; }

Result<Phase> phase_from_string(const std::string& s) {
  for (size_t i = 0; i < kPhaseNames.size(); ++i)
    if (s == kPhaseNames[i]) return static_cast<Phase>(i);
  return fail(ErrorCode::BadInput, "unknown protocol phase '" + s + "'");
}

bool phase_needs_operator(Phase p) {
  return p == Phase::Clean || p == Phase::Position || p == Phase::Degrade || p == Phase::ClosingClean;
}

ExposureSettings apply_request(const SettingsRequest& r, ExposureSettings e) {
  if (r.iso) e.iso = *r.iso;
  if (r.shutter_s) e.shutter_s = *r.shutter_s;
  if (r.aperture_f) e.aperture_f = *r.aperture_f;
  if (r.white_balance) e.white_balance = *r.white_balance;
  return e;
}

Result<SettingsRequest> settings_request_from_json(const nlohmann::json& j) {
  if (!j.is_object())
    return fail(ErrorCode::BadInput, "plan 'settings' is an object (iso, shutter_s, aperture_f, white_balance)");
  // focal_length_mm: version 1 stored it with the settings; the lens sets it, nothing locks it.
  if (auto k =
          only_known_keys(j, {"iso", "shutter_s", "aperture_f", "white_balance", "focal_length_mm"}, "plan 'settings'");
      !k)
    return std::unexpected(k.error());
  SettingsRequest r;
  try {
    if (j.contains("iso")) r.iso = j["iso"].get<int>();
    if (j.contains("shutter_s")) r.shutter_s = j["shutter_s"].get<double>();
    if (j.contains("aperture_f")) r.aperture_f = j["aperture_f"].get<double>();
    if (j.contains("white_balance")) r.white_balance = j["white_balance"].get<std::string>();
  } catch (const nlohmann::json::exception&) {
    return fail(ErrorCode::BadInput,
                "plan 'settings' has a field of the wrong type (iso: integer; shutter_s, aperture_f: numbers; "
                "white_balance: text)");
  }
  if (r.iso && (*r.iso < 25 || *r.iso > 409600)) return fail(ErrorCode::BadInput, "ISO must be 25..409600");
  if (r.shutter_s && !(*r.shutter_s > 0 && *r.shutter_s <= 3600))
    return fail(ErrorCode::BadInput, "the shutter time must be in (0, 3600] s");
  if (r.aperture_f && !(*r.aperture_f >= 0.7 && *r.aperture_f <= 128))
    return fail(ErrorCode::BadInput, "the aperture must be f/0.7..f/128");
  return r;
}

nlohmann::json settings_request_to_json(const SettingsRequest& r) {
  nlohmann::json j = nlohmann::json::object();
  if (r.iso) j["iso"] = *r.iso;
  if (r.shutter_s) j["shutter_s"] = *r.shutter_s;
  if (r.aperture_f) j["aperture_f"] = *r.aperture_f;
  if (r.white_balance) j["white_balance"] = *r.white_balance;
  return j;
}

Result<SessionPlan> plan_from_json(const nlohmann::json& j) {
  if (!j.is_object()) return fail(ErrorCode::BadInput, "a plan is a JSON object");
  SessionPlan p;
  int version = 1;
  if (auto k = only_known_keys(
          j, {"version", "operator", "notes", "scenes", "gt_shots", "degradations", "shots", "closing_gt",
              "max_shift_px", "max_rotation_deg", "min_confidence", "k_sigma", "settings", "locked_settings"});
      !k)
    return std::unexpected(k.error());
  for (auto s :
       {read_field(j, "version", version), read_field(j, "operator", p.operator_name), read_field(j, "notes", p.notes),
        read_field(j, "scenes", p.scenes), read_field(j, "gt_shots", p.gt_shots),
        read_field(j, "degradations", p.degradations), read_field(j, "shots", p.shots),
        read_field(j, "closing_gt", p.closing_gt), read_field(j, "max_shift_px", p.check.max_shift_px),
        read_field(j, "max_rotation_deg", p.check.max_rotation_deg),
        read_field(j, "min_confidence", p.check.min_confidence), read_field(j, "k_sigma", p.check.k_sigma)})
    if (!s) return std::unexpected(s.error());
  if (version > kPlanVersion)
    return fail(ErrorCode::Unsupported,
                fmt::format("the plan was written by a newer flarerig (plan version {}, this one reads up to {})",
                            version, kPlanVersion));
  if (j.contains("settings")) {
    auto r = settings_request_from_json(j["settings"]);
    if (!r) return std::unexpected(r.error());
    p.requested = *r;
  }
  if (j.contains("locked_settings")) {
    auto e = settings_from_json(j["locked_settings"]);
    if (!e) return std::unexpected(e.error());
    p.locked = *e;
  } else if (version < 2 && j.contains("settings")) {
    // Version 1 stored the settings it locked, every field, as "settings".
    auto e = settings_from_json(j["settings"]);
    if (!e) return std::unexpected(e.error());
    p.locked = *e;
  }
  if (p.operator_name.empty()) return fail(ErrorCode::BadInput, "the plan needs an operator name (who is at the rig?)");
  for (auto t : {plain_text(p.operator_name, "operator"), plain_text(p.notes, "notes")})
    if (!t) return std::unexpected(t.error());
  if (!(p.check.max_shift_px > 0 && p.check.max_shift_px <= 100))
    return fail(ErrorCode::BadInput, "max_shift_px must be in (0, 100] px");
  if (!(p.check.max_rotation_deg > 0 && p.check.max_rotation_deg <= 10))
    return fail(ErrorCode::BadInput, "max_rotation_deg must be in (0, 10] degrees");
  if (!(p.check.min_confidence >= 0 && p.check.min_confidence <= 1))
    return fail(ErrorCode::BadInput, "min_confidence must be in [0, 1]");
  if (!(p.check.k_sigma > 0 && p.check.k_sigma <= 100))
    return fail(ErrorCode::BadInput, "k_sigma must be in (0, 100] standard errors");
  if (p.scenes < 1 || p.scenes > 1000) return fail(ErrorCode::BadInput, "scenes must be 1..1000");
  if (p.gt_shots < 1 || p.gt_shots > 100) return fail(ErrorCode::BadInput, "gt_shots must be 1..100");
  if (p.degradations < 1 || p.degradations > 100) return fail(ErrorCode::BadInput, "degradations must be 1..100");
  if (p.shots < 1 || p.shots > 1000) return fail(ErrorCode::BadInput, "shots must be 1..1000");
  return p;
}

nlohmann::json plan_to_json(const SessionPlan& p) {
  nlohmann::json j = {{"version", kPlanVersion},
                      {"operator", p.operator_name},
                      {"notes", p.notes},
                      {"scenes", p.scenes},
                      {"gt_shots", p.gt_shots},
                      {"degradations", p.degradations},
                      {"shots", p.shots},
                      {"closing_gt", p.closing_gt},
                      {"max_shift_px", p.check.max_shift_px},
                      {"max_rotation_deg", p.check.max_rotation_deg},
                      {"min_confidence", p.check.min_confidence},
                      {"k_sigma", p.check.k_sigma}};
  if (!p.requested.empty()) j["settings"] = settings_request_to_json(p.requested);
  if (p.locked) j["locked_settings"] = settings_to_json(*p.locked);
  return j;
}

Result<ExposureSettings> settings_from_json(const nlohmann::json& s) {
  ExposureSettings e;
  for (auto r :
       {read_field(s, "iso", e.iso), read_field(s, "shutter_s", e.shutter_s), read_field(s, "aperture_f", e.aperture_f),
        read_field(s, "focal_length_mm", e.focal_length_mm), read_field(s, "white_balance", e.white_balance)})
    if (!r) return std::unexpected(r.error());
  return e;
}

nlohmann::json settings_to_json(const ExposureSettings& e) {
  return {{"iso", e.iso},
          {"shutter_s", e.shutter_s},
          {"aperture_f", e.aperture_f},
          {"focal_length_mm", e.focal_length_mm},
          {"white_balance", e.white_balance}};
}

nlohmann::json cursor_to_json(const Cursor& c) {
  return {{"version", kCursorVersion},
          {"phase", to_string(c.phase)},
          {"scene", c.scene},
          {"gt_shot", c.gt_shot},
          {"degradation", c.degradation},
          {"shot", c.shot},
          {"take", c.take},
          {"gt_take", c.gt_take},
          {"scene_id", c.scene_id},
          {"gt_capture_id", c.gt_capture_id},
          {"degradation_id", c.degradation_id},
          {"degradation_kind", c.degradation_kind},
          {"awaiting_decision", c.awaiting_decision},
          {"rejected_reason", c.rejected_reason},
          {"same_motion_rejects", c.same_motion_rejects},
          {"last_reject_dx", c.last_reject_dx},
          {"last_reject_dy", c.last_reject_dy},
          {"pending_capture_id", c.pending_capture_id},
          {"pending_shot", c.pending_shot},
          {"pending_take", c.pending_take},
          {"next_shot_take", c.next_shot_take},
          {"undetermined", c.undetermined},
          {"advice", c.advice}};
}

// Every field has its default: a cursor of an older version (fewer fields) reads as it was meant.
Result<Cursor> cursor_from_json(const nlohmann::json& j) {
  if (!j.is_object()) return fail(ErrorCode::Protocol, "stored session cursor is not a JSON object");
  Cursor c;
  int version = 1;
  std::string phase = "clean";
  constexpr const char* kWhat = "session cursor";
  for (auto s : {read_field(j, "version", version, kWhat),
                 read_field(j, "phase", phase, kWhat),
                 read_field(j, "scene", c.scene, kWhat),
                 read_field(j, "gt_shot", c.gt_shot, kWhat),
                 read_field(j, "degradation", c.degradation, kWhat),
                 read_field(j, "shot", c.shot, kWhat),
                 read_field(j, "take", c.take, kWhat),
                 read_field(j, "gt_take", c.gt_take, kWhat),
                 read_field(j, "scene_id", c.scene_id, kWhat),
                 read_field(j, "gt_capture_id", c.gt_capture_id, kWhat),
                 read_field(j, "degradation_id", c.degradation_id, kWhat),
                 read_field(j, "degradation_kind", c.degradation_kind, kWhat),
                 read_field(j, "awaiting_decision", c.awaiting_decision, kWhat),
                 read_field(j, "rejected_reason", c.rejected_reason, kWhat),
                 read_field(j, "same_motion_rejects", c.same_motion_rejects, kWhat),
                 read_field(j, "last_reject_dx", c.last_reject_dx, kWhat),
                 read_field(j, "last_reject_dy", c.last_reject_dy, kWhat),
                 read_field(j, "pending_capture_id", c.pending_capture_id, kWhat),
                 read_field(j, "pending_shot", c.pending_shot, kWhat),
                 read_field(j, "pending_take", c.pending_take, kWhat),
                 read_field(j, "next_shot_take", c.next_shot_take, kWhat),
                 read_field(j, "undetermined", c.undetermined, kWhat),
                 read_field(j, "advice", c.advice, kWhat)})
    if (!s) return fail(ErrorCode::Protocol, "stored " + s.error().message);
  if (version > kCursorVersion)
    return fail(ErrorCode::Unsupported,
                fmt::format("the session was written by a newer flarerig (cursor version {}, this one reads up to {})",
                            version, kCursorVersion));
  auto p = phase_from_string(phase);
  if (!p) return std::unexpected(p.error());
  c.phase = *p;
  if (c.scene < 0 || c.gt_shot < 0 || c.degradation < 0 || c.shot < 0 || c.take < 1)
    return fail(ErrorCode::Protocol, "stored session cursor has a negative index");
  return c;
}

nlohmann::json Cursor::to_json() const { return cursor_to_json(*this); }
Result<Cursor> Cursor::from_json(const nlohmann::json& j) { return cursor_from_json(j); }

}  // namespace flarerig
