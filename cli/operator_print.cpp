// How the operator commands print the daemon's status, prompts, shots and events for a person.
#include "cli/operator_print.h"

#include <cstdio>

namespace flarerig::cli {
namespace {

void print_calibration(const nlohmann::json& c) {
  std::printf("calibration run %s (%s): %s", c["calibration_run_id"].dump().c_str(), c.value("lens_state", "").c_str(),
              c.value("state", "?").c_str());
  if (const auto& p = c["progress"]; p.is_object())
    std::printf("   point %d/%d, %d of %d frames", p.value("point", 0), p.value("points", 0), p.value("frames_done", 0),
                p.value("frames", 0));
  std::printf("\n");
  if (c.contains("fault") && c["fault"].is_string())
    std::printf("  fault: %s\n", c["fault"].get<std::string>().c_str());
}

}  // namespace

void print_status(const nlohmann::json& s, bool answer_hint) {
  if (s.value("mode", "") == "calibration") {  // a calibration event, or the daemon while a run is open
    print_calibration(s.contains("calibration") ? s["calibration"] : s);
    return;
  }
  std::printf("state: %s", s.value("state", "?").c_str());
  if (!s["session_id"].is_null()) std::printf("   session %s", s["session_id"].dump().c_str());
  if (s.contains("progress") && !s["progress"].is_null()) std::printf("   %s", s["progress"].value("line", "").c_str());
  std::printf("\n");
  if (s.contains("prompt") && !s["prompt"].is_null()) {
    std::printf("> %s\n", s["prompt"].value("text", "").c_str());
    std::string opts;
    for (const auto& o : s["prompt"]["options"])
      opts += (opts.empty() ? "" : " | ") + std::string("flarerig ") + o.get<std::string>();
    if (answer_hint) std::printf("  answer: %s\n", opts.c_str());
  }
  if (s.contains("fault") && s["fault"].is_string())
    std::printf("  fault: %s\n", s["fault"].get<std::string>().c_str());
  if (s.contains("last_shot") && s["last_shot"].is_object() && !s.contains("event")) {
    std::printf("  last");
    print_shot(s["last_shot"]);
  }
  if (s.contains("last_view") && s["last_view"].is_object() && !s.contains("event"))
    std::printf("  last view %d (take %d): %s%s\n", s["last_view"].value("view", 0), s["last_view"].value("take", 0),
                s["last_view"].value("path", "").c_str(),
                s["last_view"].contains("message") ? ("\n    " + s["last_view"].value("message", "")).c_str() : "");
  if (s.contains("summary") && s["summary"].is_object()) print_summary(s["summary"]);
  if (s.contains("calibration") && s["calibration"].is_object()) print_calibration(s["calibration"]);
}

// The end of a session: what it produced, what was refused and why, and what to do next.
void print_summary(const nlohmann::json& m) {
  std::printf("summary: %d pair(s) accepted, %d rejected; worst accepted shift %.3f px; %lld file(s), %.1f MB\n",
              m.value("accepted", 0), m.value("rejected", 0), m.value("worst_accepted_shift_px", 0.0),
              static_cast<long long>(m.value("files", 0)), static_cast<double>(m.value("bytes", 0LL)) / 1e6);
  if (m.contains("rejected_reasons"))
    for (const auto& [reason, n] : m["rejected_reasons"].items())
      std::printf("  rejected %sx: %s\n", n.dump().c_str(), reason.c_str());
  if (m.contains("next")) std::printf("next: %s\n", m.value("next", "").c_str());
}

void print_shot(const nlohmann::json& shot) {
  const std::string kind = shot.value("kind", "");
  if (kind == "flare") {
    std::printf("  shot %-12s %-52s dx %+.3f dy %+.3f  %s\n", shot.value("degradation", "").c_str(),
                shot.value("path", "").c_str(), shot.value("dx", 0.0), shot.value("dy", 0.0),
                shot.value("accepted", false) ? "accepted" : ("REJECTED: " + shot.value("reason", "")).c_str());
  } else if (kind == "closing_gt") {
    std::printf("  closing GT  %-52s %s\n", shot.value("path", "").c_str(),
                shot.value("scene_unchanged", false) ? "scene unchanged"
                                                     : ("SCENE CHANGED: " + shot.value("reason", "")).c_str());
  } else {
    std::printf("  shot GT     %-52s %d light source(s)\n", shot.value("path", "").c_str(),
                shot.value("light_sources", 0));
  }
  std::fflush(stdout);
}

void print_event(const nlohmann::json& e) {
  const std::string kind = e.value("event", "");
  if (kind == "shot")
    print_shot(e["shot"]);
  else if (kind == "state")
    print_status(e);
  else if (kind == "pause_requested")
    std::printf("  pause requested: pauses when this series (or calibration point) is done\n");
  else if (kind == "calibration_frame")
    std::printf("  frame %-5s %-44s point %d, %g s\n", e["frame"].value("kind", "").c_str(),
                e["frame"].value("path", "").c_str(), e["frame"].value("point", 0),
                e["frame"].value("exposure_s", 0.0));
  else if (kind == "view" || kind == "view_blurred") {
    const auto& v = e["view"];
    std::printf("  view %d take %d %-40s sharpness %.3g%s", v.value("view", 0), v.value("take", 0),
                v.value("path", "").c_str(), v.value("sharpness", 0.0), v.value("accepted", false) ? "" : " BLURRED");
    if (v.contains("slider_mm")) std::printf("  slider %g mm", v.value("slider_mm", 0.0));
    if (v.contains("ghosts"))
      std::printf("  %d source(s), %d ghost(s), centre %s", v.value("light_sources", 0), v.value("ghosts", 0),
                  v.value("centre_constraint", "").c_str());
    std::printf("\n");
    if (v.contains("message")) std::printf("    %s\n", v.value("message", "").c_str());
  } else if (kind == "calibration_analysing")
    std::printf("  all frames shot: analysing\n");
  else if (kind == "calibration_done")
    std::printf("  calibration done: %s\n", e["result"].dump().c_str());
  std::fflush(stdout);
}

}  // namespace flarerig::cli
