#include "daemon/engine/kinds/calibration/calibration_plan.h"

#include <algorithm>
#include <cstdio>
#include <sstream>

#include "daemon/engine/json_fields.h"

namespace flarerig {
namespace {

constexpr const char* kWhat = "calibration plan";

}  // namespace

Result<std::vector<double>> parse_brackets(const std::string& s) {
  std::vector<double> out;
  std::stringstream ss(s);
  for (std::string item; std::getline(ss, item, ',');) {
    double v = 0;
    char* end = nullptr;
    if (item.find('/') != std::string::npos) {
      double a = 0, b = 0;
      char tail = 0;
      if (std::sscanf(item.c_str(), "%lf/%lf%c", &a, &b, &tail) != 2 || b <= 0)
        return fail(ErrorCode::BadInput, "bad bracket time '" + item + "' (want e.g. 1/1000)");
      v = a / b;
    } else {
      v = std::strtod(item.c_str(), &end);
      if (end == item.c_str() || *end != '\0')
        return fail(ErrorCode::BadInput, "bad bracket time '" + item + "' (want seconds, e.g. 0.01, or 1/100)");
    }
    if (!(v > 0) || v > 3600)
      return fail(ErrorCode::BadInput, "bracket times must be in (0, 3600] s, got '" + item + "'");
    out.push_back(v);
  }
  if (out.empty()) return fail(ErrorCode::BadInput, "--brackets wants shutter times, e.g. 1/1000,1/100,1/10");
  std::sort(out.begin(), out.end());
  if (std::adjacent_find(out.begin(), out.end()) != out.end())
    return fail(ErrorCode::BadInput, "the bracket repeats a shutter time");
  return out;
}

Result<std::pair<int, int>> parse_grid(const std::string& s) {
  int gx = 0, gy = 0;
  char tail = 0;
  if (std::sscanf(s.c_str(), "%dx%d%c", &gx, &gy, &tail) != 2 || gx < 1 || gy < 1 || gx * gy < 2 || gx > 100 ||
      gy > 100)
    return fail(ErrorCode::BadInput, "--grid wants NxM with at least two points, e.g. 7x5 (got '" + s + "')");
  return std::pair{gx, gy};
}

Result<CalibrationPlan> calibration_plan_from_json(const nlohmann::json& j) {
  if (!j.is_object()) return fail(ErrorCode::BadInput, "a calibration plan is a JSON object");
  CalibrationPlan p;
  if (auto k = only_known_keys(j,
                               {"version",
                                "lens_state",
                                "notes",
                                "grid_x",
                                "grid_y",
                                "origin_x_mm",
                                "origin_y_mm",
                                "span_x_mm",
                                "span_y_mm",
                                "brackets_s",
                                "dark",
                                "settle_ms",
                                "source",
                                "level",
                                "max_radius",
                                "points",
                                "settings",
                                "locked_settings",
                                "similarity_threshold",
                                "pixel_pitch_um"},
                               kWhat);
      !k)
    return std::unexpected(k.error());
  for (auto s : {read_field(j, "lens_state", p.lens_state, kWhat), read_field(j, "notes", p.notes, kWhat),
                 read_field(j, "grid_x", p.grid_x, kWhat), read_field(j, "grid_y", p.grid_y, kWhat),
                 read_field(j, "origin_x_mm", p.origin_x_mm, kWhat), read_field(j, "origin_y_mm", p.origin_y_mm, kWhat),
                 read_field(j, "span_x_mm", p.span_x_mm, kWhat), read_field(j, "span_y_mm", p.span_y_mm, kWhat),
                 read_field(j, "brackets_s", p.brackets_s, kWhat), read_field(j, "dark", p.dark, kWhat),
                 read_field(j, "settle_ms", p.settle_ms, kWhat), read_field(j, "source", p.source, kWhat),
                 read_field(j, "level", p.level, kWhat), read_field(j, "max_radius", p.max_radius, kWhat),
                 read_field(j, "similarity_threshold", p.similarity_threshold, kWhat),
                 read_field(j, "pixel_pitch_um", p.pixel_pitch_um, kWhat)})
    if (!s) return std::unexpected(s.error());
  if (j.contains("points")) {
    if (!j["points"].is_array())
      return fail(ErrorCode::BadInput, "calibration plan 'points' is a list of [x_mm, y_mm]");
    for (const auto& pt : j["points"]) {
      if (!pt.is_array() || pt.size() != 2 || !pt[0].is_number() || !pt[1].is_number())
        return fail(ErrorCode::BadInput, "calibration plan 'points' is a list of [x_mm, y_mm]");
      p.points.push_back({pt[0].get<double>(), pt[1].get<double>()});
    }
  }
  int version = 1;
  if (auto v = read_field(j, "version", version, kWhat); !v) return std::unexpected(v.error());
  if (version > kPlanVersion)
    return fail(ErrorCode::Unsupported,
                "the calibration plan was written by a newer flarerig (version " + std::to_string(version) + ")");
  if (j.contains("settings")) {
    auto r = settings_request_from_json(j["settings"]);
    if (!r) return std::unexpected(r.error());
    p.requested = *r;
  }
  if (j.contains("locked_settings") || (version < 2 && j.contains("settings"))) {
    auto e = settings_from_json(j.contains("locked_settings") ? j["locked_settings"] : j["settings"]);
    if (!e) return std::unexpected(e.error());
    p.locked = *e;
  }
  for (auto t : {plain_text(p.lens_state, "lens_state", kWhat), plain_text(p.notes, "notes", kWhat)})
    if (!t) return std::unexpected(t.error());
  if (p.lens_state.empty())
    return fail(ErrorCode::BadInput,
                "the calibration plan needs a lens_state label (clean, oil, dust, ... what is on the lens?)");
  if (p.points.empty() && (p.grid_x < 1 || p.grid_y < 1 || p.grid_x * p.grid_y < 2 || p.grid_x > 100 || p.grid_y > 100))
    return fail(ErrorCode::BadInput, "the grid needs at least two points and at most 100 per side");
  if (p.points.size() == 1)
    return fail(ErrorCode::BadInput, "one point has nothing to be similar to: give at least two");
  if (p.brackets_s.empty())
    return fail(ErrorCode::BadInput, "the calibration plan needs an exposure bracket (brackets_s)");
  std::sort(p.brackets_s.begin(), p.brackets_s.end());
  if (!(p.brackets_s.front() > 0)) return fail(ErrorCode::BadInput, "bracket times must be > 0 s");
  if (p.settle_ms < 0 || p.settle_ms > 60000) return fail(ErrorCode::BadInput, "settle_ms must be 0..60000");
  if (!(p.level > 0 && p.level <= 1)) return fail(ErrorCode::BadInput, "the source level must be in (0, 1]");
  if (p.source < 0) return fail(ErrorCode::BadInput, "the source index must be >= 0");
  if (p.max_radius < 8 || p.max_radius > 1000) return fail(ErrorCode::BadInput, "max_radius must be 8..1000 px");
  if (!(p.similarity_threshold > 0 && p.similarity_threshold < 1))
    return fail(ErrorCode::BadInput, "similarity_threshold must be in (0, 1), e.g. 0.95");
  if (!(p.pixel_pitch_um >= 0 && p.pixel_pitch_um <= 100))
    return fail(ErrorCode::BadInput, "pixel_pitch_um must be 0 (unknown) .. 100 µm");
  return p;
}

nlohmann::json calibration_plan_to_json(const CalibrationPlan& p) {
  nlohmann::json j = {{"version", kPlanVersion},
                      {"lens_state", p.lens_state},
                      {"notes", p.notes},
                      {"grid_x", p.grid_x},
                      {"grid_y", p.grid_y},
                      {"origin_x_mm", p.origin_x_mm},
                      {"origin_y_mm", p.origin_y_mm},
                      {"span_x_mm", p.span_x_mm},
                      {"span_y_mm", p.span_y_mm},
                      {"brackets_s", p.brackets_s},
                      {"dark", p.dark},
                      {"settle_ms", p.settle_ms},
                      {"source", p.source},
                      {"level", p.level},
                      {"max_radius", p.max_radius},
                      {"similarity_threshold", p.similarity_threshold},
                      {"pixel_pitch_um", p.pixel_pitch_um}};
  if (!p.points.empty()) {
    j["points"] = nlohmann::json::array();
    for (const auto& pt : p.points) j["points"].push_back({pt.x_mm, pt.y_mm});
  }
  if (!p.requested.empty()) j["settings"] = settings_request_to_json(p.requested);
  if (p.locked) j["locked_settings"] = settings_to_json(*p.locked);
  return j;
}

std::vector<PlatePoint> plan_positions(const CalibrationPlan& p) {
  if (!p.points.empty()) return p.points;
  std::vector<PlatePoint> out;
  for (int j = 0; j < p.grid_y; ++j)
    for (int i = 0; i < p.grid_x; ++i)
      out.push_back({p.origin_x_mm + (p.grid_x > 1 ? p.span_x_mm * i / (p.grid_x - 1) : 0.0),
                     p.origin_y_mm + (p.grid_y > 1 ? p.span_y_mm * j / (p.grid_y - 1) : 0.0)});
  return out;
}

int frames_per_point(const CalibrationPlan& p) { return static_cast<int>(p.brackets_s.size()) + (p.dark ? 1 : 0); }

nlohmann::json calibration_cursor_to_json(const CalibrationCursor& c) {
  return {{"version", kCalibrationCursorVersion}, {"point", c.point}, {"slot", c.slot}, {"analysed", c.analysed}};
}

Result<CalibrationCursor> calibration_cursor_from_json(const nlohmann::json& j) {
  CalibrationCursor c;
  if (!j.is_object()) return fail(ErrorCode::BadInput, "a calibration cursor is a JSON object");
  int version = 1;
  for (auto s : {read_field(j, "version", version, kWhat), read_field(j, "point", c.point, kWhat),
                 read_field(j, "slot", c.slot, kWhat), read_field(j, "analysed", c.analysed, kWhat)})
    if (!s) return std::unexpected(s.error());
  if (version > kCalibrationCursorVersion)
    return fail(ErrorCode::Unsupported, "the calibration cursor was written by a newer flarerig");
  if (c.point < 0 || c.slot < 0) return fail(ErrorCode::BadInput, "a calibration cursor cannot be negative");
  return c;
}

nlohmann::json CalibrationCursor::to_json() const { return calibration_cursor_to_json(*this); }
Result<CalibrationCursor> CalibrationCursor::from_json(const nlohmann::json& j) {
  return calibration_cursor_from_json(j);
}

}  // namespace flarerig
