#include "daemon/engine/plan.h"

#include "daemon/engine/json_fields.h"

#include <array>

namespace flarerig {
namespace {

constexpr std::array<const char*, 8> kPhaseNames = {"clean", "position", "gt", "degrade", "shoot", "closing_clean", "closing_gt", "done"};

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

Result<SessionPlan> plan_from_json(const nlohmann::json& j) {
  if (!j.is_object()) return fail(ErrorCode::BadInput, "a plan is a JSON object");
  SessionPlan p;
  for (auto s : {read_field(j, "operator", p.operator_name), read_field(j, "notes", p.notes), read_field(j, "scenes", p.scenes),
                 read_field(j, "gt_shots", p.gt_shots), read_field(j, "degradations", p.degradations), read_field(j, "shots", p.shots),
                 read_field(j, "closing_gt", p.closing_gt), read_field(j, "max_shift_px", p.check.max_shift_px),
                 read_field(j, "max_rotation_deg", p.check.max_rotation_deg), read_field(j, "min_confidence", p.check.min_confidence)})
    if (!s) return std::unexpected(s.error());
  if (j.contains("settings")) {
    auto e = settings_from_json(j["settings"]);
    if (!e) return std::unexpected(e.error());
    p.settings = *e;
  }
  if (p.operator_name.empty()) return fail(ErrorCode::BadInput, "the plan needs an operator name (who is at the rig?)");
  if (p.scenes < 1 || p.scenes > 1000) return fail(ErrorCode::BadInput, "scenes must be 1..1000");
  if (p.gt_shots < 1 || p.gt_shots > 100) return fail(ErrorCode::BadInput, "gt_shots must be 1..100");
  if (p.degradations < 1 || p.degradations > 100) return fail(ErrorCode::BadInput, "degradations must be 1..100");
  if (p.shots < 1 || p.shots > 1000) return fail(ErrorCode::BadInput, "shots must be 1..1000");
  return p;
}

nlohmann::json plan_to_json(const SessionPlan& p) {
  nlohmann::json j = {{"operator", p.operator_name}, {"notes", p.notes}, {"scenes", p.scenes}, {"gt_shots", p.gt_shots},
                      {"degradations", p.degradations}, {"shots", p.shots}, {"closing_gt", p.closing_gt},
                      {"max_shift_px", p.check.max_shift_px}, {"max_rotation_deg", p.check.max_rotation_deg},
                      {"min_confidence", p.check.min_confidence}};
  if (p.settings) j["settings"] = settings_to_json(*p.settings);
  return j;
}

Result<ExposureSettings> settings_from_json(const nlohmann::json& s) {
  ExposureSettings e;
  for (auto r : {read_field(s, "iso", e.iso), read_field(s, "shutter_s", e.shutter_s), read_field(s, "aperture_f", e.aperture_f),
                 read_field(s, "focal_length_mm", e.focal_length_mm), read_field(s, "white_balance", e.white_balance)})
    if (!r) return std::unexpected(r.error());
  return e;
}

nlohmann::json settings_to_json(const ExposureSettings& e) {
  return {{"iso", e.iso}, {"shutter_s", e.shutter_s}, {"aperture_f", e.aperture_f}, {"focal_length_mm", e.focal_length_mm}, {"white_balance", e.white_balance}};
}

nlohmann::json cursor_to_json(const Cursor& c) {
  return {{"phase", to_string(c.phase)}, {"scene", c.scene}, {"gt_shot", c.gt_shot}, {"degradation", c.degradation},
          {"shot", c.shot}, {"take", c.take}, {"gt_take", c.gt_take}, {"scene_id", c.scene_id},
          {"gt_capture_id", c.gt_capture_id}, {"degradation_id", c.degradation_id}, {"degradation_kind", c.degradation_kind},
          {"awaiting_decision", c.awaiting_decision}, {"rejected_reason", c.rejected_reason}};
}

Result<Cursor> cursor_from_json(const nlohmann::json& j) {
  Cursor c;
  try {
    auto phase = phase_from_string(j.at("phase").get<std::string>());
    if (!phase) return std::unexpected(phase.error());
    c.phase = *phase;
    c.scene = j.at("scene").get<int>();
    c.gt_shot = j.at("gt_shot").get<int>();
    c.degradation = j.at("degradation").get<int>();
    c.shot = j.at("shot").get<int>();
    c.take = j.at("take").get<int>();
    c.gt_take = j.at("gt_take").get<int>();
    c.scene_id = j.at("scene_id").get<std::int64_t>();
    c.gt_capture_id = j.at("gt_capture_id").get<std::int64_t>();
    c.degradation_id = j.at("degradation_id").get<std::int64_t>();
    c.degradation_kind = j.at("degradation_kind").get<std::string>();
    c.awaiting_decision = j.at("awaiting_decision").get<bool>();
    c.rejected_reason = j.at("rejected_reason").get<std::string>();
  } catch (const nlohmann::json::exception& e) {
    return fail(ErrorCode::Protocol, std::string("stored session cursor is unreadable: ") + e.what());
  }
  return c;
}

}  // namespace flarerig
