// Operator commands: talk to flarerigd over its socket. session start / run, status, confirm, retake,
// skip, regt, pause, resume, abort, watch.
#include <cstdio>
#include <memory>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli/client.h"
#include "cli/commands.h"
#include "cli/operator_print.h"
#include "cli/session_run.h"

namespace flarerig::cli {
namespace {

struct PlanArgs {
  std::string operator_name, notes;
  int scenes = 1, degradations = 3, shots = 2, gt_shots = 1;
  bool closing_gt = false;
  int iso = 0;
  double shutter = 0, aperture = 0;
  bool json = false;
  // session start --kind multiview
  std::string kind = "capture", slider;
  int views = 5;
  double step_mm = 50, sharpness_ratio = 0.6;
  // session start --kind sensor
  int darks = 16;
  std::vector<double> ladder = {1.0 / 16, 1.0 / 8, 1.0 / 4, 1.0 / 2, 1.0};
};

void add_multiview_options(CLI::App* cmd, PlanArgs& a) {
  cmd->add_option("--kind", a.kind,
                  "capture (GT + flare pairs, the default), multiview (V views of one static scene, for ghosts and "
                  "reconstruction) or sensor (darks and flats at the locked settings: read noise, gain, hot pixels)")
      ->check(CLI::IsMember({"capture", "multiview", "sensor"}))
      ->capture_default_str();
  cmd->add_option("--views", a.views,
                  "multiview: views V (at least 3: two views cannot tell a ghost from the scene point it covers)")
      ->capture_default_str();
  cmd->add_option("--slider", a.slider,
                  "multiview: who moves the camera between views: omit (you, prompted with the step), sim (the sim "
                  "rig's slider) or grbl:PORT (a GRBL axis, X)");
  cmd->add_option("--step-mm", a.step_mm, "multiview: camera translation between views, mm")->capture_default_str();
  cmd->add_option(
         "--sharpness-ratio", a.sharpness_ratio,
         "multiview: a take less sharp than this fraction of the first view's is kept as blurred and shot again")
      ->capture_default_str();
  cmd->add_option("--darks", a.darks, "sensor: dark frames (lens capped)")
      ->check(CLI::Range(2, 256))
      ->capture_default_str();
  cmd->add_option("--ladder", a.ladder,
                  "sensor: flat pairs at these fractions of the locked shutter time (the photon transfer curve)")
      ->delimiter(',')
      ->capture_default_str();
}

// The kinds' plans share the settings request: only what was asked (the daemon locks the camera's own
// values for the rest).
nlohmann::json settings_json(const PlanArgs& a);

nlohmann::json sensor_plan_json(const PlanArgs& a) {
  nlohmann::json p = {{"operator", a.operator_name}, {"notes", a.notes}, {"darks", a.darks}, {"ladder", a.ladder}};
  if (auto settings = settings_json(a); !settings.empty()) p["settings"] = settings;
  return p;
}

nlohmann::json multiview_plan_json(const PlanArgs& a) {
  nlohmann::json p = {{"operator", a.operator_name}, {"notes", a.notes},     {"views", a.views},
                      {"slider", a.slider},          {"step_mm", a.step_mm}, {"sharpness_ratio", a.sharpness_ratio}};
  nlohmann::json settings = nlohmann::json::object();
  if (a.iso) settings["iso"] = a.iso;
  if (a.shutter > 0) settings["shutter_s"] = a.shutter;
  if (a.aperture > 0) settings["aperture_f"] = a.aperture;
  if (!settings.empty()) p["settings"] = settings;
  return p;
}

void add_plan_options(CLI::App* cmd, PlanArgs& a) {
  cmd->add_option("--operator", a.operator_name, "Who is at the rig (stored with the session)")->required();
  cmd->add_option("--scenes", a.scenes, "Scenes S")->check(CLI::Range(1, 1000))->capture_default_str();
  cmd->add_option("--degradations", a.degradations, "Degradations K per scene")
      ->check(CLI::Range(1, 100))
      ->capture_default_str();
  cmd->add_option("--shots", a.shots, "Flare shots M per degradation")
      ->check(CLI::Range(1, 1000))
      ->capture_default_str();
  cmd->add_option("--gt-shots", a.gt_shots, "GT shots N per scene")->check(CLI::Range(1, 100))->capture_default_str();
  cmd->add_flag("--closing-gt", a.closing_gt, "Re-clean and re-shoot the GT at the end of each scene");
  cmd->add_option("--notes", a.notes, "Free text stored with the session");
  cmd->add_option("--iso", a.iso, "Lock ISO (default: what the camera is set to)");
  cmd->add_option("--shutter", a.shutter, "Lock shutter time, s (default: what the camera is set to)");
  cmd->add_option("--aperture", a.aperture, "Lock f-number (default: what the camera is set to)");
}

nlohmann::json settings_json(const PlanArgs& a) {
  nlohmann::json settings = nlohmann::json::object();
  if (a.iso) settings["iso"] = a.iso;
  if (a.shutter > 0) settings["shutter_s"] = a.shutter;
  if (a.aperture > 0) settings["aperture_f"] = a.aperture;
  return settings;
}

nlohmann::json plan_json(const PlanArgs& a) {
  nlohmann::json p = {{"operator", a.operator_name},    {"notes", a.notes}, {"scenes", a.scenes},
                      {"degradations", a.degradations}, {"shots", a.shots}, {"gt_shots", a.gt_shots},
                      {"closing_gt", a.closing_gt}};
  // Only what was asked: the daemon locks the camera's own values for the rest.
  nlohmann::json settings = nlohmann::json::object();
  if (a.iso) settings["iso"] = a.iso;
  if (a.shutter > 0) settings["shutter_s"] = a.shutter;
  if (a.aperture > 0) settings["aperture_f"] = a.aperture;
  if (!settings.empty()) p["settings"] = settings;
  return p;
}

// One request, printed for a person or as JSON; the exit code follows the error kind.
int simple_call(const DaemonAddress& daemon, const std::string& method, const nlohmann::json& params, bool json) {
  auto client = DaemonClient::connect(daemon);
  if (!client) return report_error(client.error());
  auto r = client->call(method, params);
  if (!r) return report_error(r.error());
  if (json)
    std::printf("%s\n", r->dump(2).c_str());
  else
    print_status(*r);
  return 0;
}

int watch(const DaemonAddress& daemon, bool json) {
  auto client = DaemonClient::connect(daemon);
  if (!client) return report_error(client.error());
  auto s = client->call("subscribe");
  if (!s) return report_error(s.error());
  if (json)
    std::printf("%s\n", s->dump().c_str());
  else
    print_status(*s);
  for (;;) {
    auto e = client->next_event(-1);
    if (!e) return e.error().code == ErrorCode::Disconnected ? 0 : report_error(e.error());
    if (json)
      std::printf("%s\n", e->dump().c_str());
    else
      print_event(*e);
    std::fflush(stdout);
  }
}

}  // namespace

void add_operator_commands(CLI::App& app, Action& action, const DaemonAddress& daemon) {
  auto* session = app.add_subcommand("session", "Start or run a capture session on flarerigd");
  session->require_subcommand(1);
  auto start_args = std::make_shared<PlanArgs>();
  auto* start =
      session->add_subcommand("start", "Start a session; then answer the prompts with confirm / retake / ...");
  add_plan_options(start, *start_args);
  add_multiview_options(start, *start_args);
  start->add_flag("--json", start_args->json, "Print the daemon's status as JSON");
  start->footer(
      "Example (then answer each prompt: flarerig status shows it):\n"
      "  flarerig session start --operator ana --scenes 2 --degradations 3 --shots 2 --closing-gt\n"
      "  flarerig confirm                                    # cleaned, positioned\n"
      "  flarerig confirm --degradation oil --note \"thumb smear\"\n"
      "A session is S scenes x (N GT shots + K degradations x M flare shots); every flare shot pairs with its scene's "
      "GT.\n\n"
      "Multi-view sequence (reflective ghosts move against the scene when the camera moves):\n"
      "  flarerig session start --kind multiview --operator ana --views 5 --step-mm 50             # you move the "
      "camera\n"
      "  flarerig session start --kind multiview --operator ana --views 7 --slider grbl:/dev/ttyUSB0 --step-mm 30\n"
      "  flarerig confirm                                    # framed (then: moved, after each view)\n"
      "Each view: the exposure lock is read back, the view is checked for blur against the first one (a blurred\n"
      "take is kept as rejected and shot again), its ghosts are analysed and stored. --scenes/--shots do not apply.\n\n"
      "Sensor calibration (at the night's settings: read noise, gain, hot pixels for the static check):\n"
      "  flarerig session start --kind sensor --operator ana --darks 16 --ladder 0.0625,0.125,0.25,0.5,1\n"
      "  flarerig confirm                                    # the lens is capped (darks), then: the panel is on");
  start->callback([&action, &daemon, start_args] {
    action = [&daemon, start_args] {
      if (start_args->kind == "multiview")
        return simple_call(daemon, "multiview", {{"plan", multiview_plan_json(*start_args)}}, start_args->json);
      if (start_args->kind == "sensor")
        return simple_call(daemon, "sensor", {{"plan", sensor_plan_json(*start_args)}}, start_args->json);
      return simple_call(daemon, "start", {{"plan", plan_json(*start_args)}}, start_args->json);
    };
  });
  auto run_args = std::make_shared<PlanArgs>();
  auto attach = std::make_shared<bool>(false);
  auto* run =
      session->add_subcommand("run", "Interactive: start a session and walk through every prompt in this terminal");
  run->add_flag("--attach", *attach, "Attach to the open session instead of starting one (no plan options needed)");
  add_plan_options(run, *run_args);
  run->get_option("--operator")->required(false);
  run->footer(
      "Examples:\n"
      "  flarerig session run --operator ana --scenes 2 --degradations 3 --shots 2\n"
      "  flarerig session run --attach                       # go on with the open session\n"
      "  printf '\\n\\ndust\\nthumb\\n' | flarerig session run --operator ana --degradations 1   # answers from a "
      "script\n"
      "Each prompt waits for Enter (or its answer); shots and verdicts print as they happen. Ctrl-D leaves at the "
      "next\n"
      "prompt; the daemon keeps the session.");
  run->callback([&action, &daemon, run_args, attach] {
    action = [&daemon, run_args, attach] {
      if (!*attach && run_args->operator_name.empty())
        return report_error({ErrorCode::BadInput, "--operator is required (or --attach)", false});
      return run_session_interactive(daemon,
                                     *attach ? std::nullopt : std::optional<nlohmann::json>(plan_json(*run_args)));
    };
  });

  auto json = std::make_shared<bool>(false);
  auto* status =
      app.add_subcommand("status", "Where the session stands: state, position in the plan, the pending prompt");
  status->add_flag("--json", *json, "Print one JSON object (state, prompt, progress, plan, cursor, last_shot)");
  status->callback(
      [&action, &daemon, json] { action = [&daemon, json] { return simple_call(daemon, "status", {}, *json); }; });

  auto deg = std::make_shared<std::string>(), note = std::make_shared<std::string>();
  auto* confirm =
      app.add_subcommand("confirm", "Confirm the pending prompt (cleaned, positioned, degradation applied)");
  confirm->add_option("--degradation", *deg,
                      "What you applied (DEGRADE prompt): oil, dust, fingerprint, scratch, other");
  confirm->add_option("--note", *note, "Free text stored with the degradation");
  confirm->callback([&action, &daemon, deg, note] {
    action = [&daemon, deg, note] {
      nlohmann::json p = nlohmann::json::object();
      if (!deg->empty()) p["degradation"] = *deg;
      if (!note->empty()) p["note"] = *note;
      return simple_call(daemon, "confirm", p, false);
    };
  });
  for (auto [name, help] :
       {std::pair{"retake", "Shoot the rejected shot again"}, std::pair{"skip", "Go on without the rejected shot"},
        std::pair{"regt", "The camera moved: re-clean and re-shoot the GT, later shots pair with it"},
        std::pair{"resume", "Resume a paused or suspended session"}}) {
    auto* cmd = app.add_subcommand(name, help);
    const std::string method = name;
    cmd->callback(
        [&action, &daemon, method] { action = [&daemon, method] { return simple_call(daemon, method, {}, false); }; });
  }
  auto now = std::make_shared<bool>(false);
  auto* pause = app.add_subcommand("pause", "Pause when the current series of shots is done (--now: right away)");
  pause->add_flag("--now", *now,
                  "Pause right away: a capture or plate move in progress is cut short (nothing half-catalogued) and "
                  "done again on resume");
  pause->callback([&action, &daemon, now] {
    action = [&daemon, now] { return simple_call(daemon, "pause", {{"immediate", *now}}, false); };
  });
  auto reason = std::make_shared<std::string>();
  auto* abort = app.add_subcommand("abort", "End the session early; every shot taken so far is kept");
  abort->add_option("--reason", *reason, "Why (optional; stored with the session)");
  abort->callback([&action, &daemon, reason] {
    action = [&daemon, reason] { return simple_call(daemon, "abort", {{"reason", *reason}}, false); };
  });
  auto raw_line = std::make_shared<std::string>();
  auto* rpc =
      app.add_subcommand("rpc", "Send one raw request line to flarerigd and print its reply (protocol debugging)");
  rpc->add_option("line", *raw_line, "The request, e.g. '{\"id\":1,\"method\":\"status\"}'")->required();
  rpc->callback([&action, &daemon, raw_line] {
    action = [&daemon, raw_line] {
      auto client = DaemonClient::connect(daemon);
      if (!client) return report_error(client.error());
      auto r = client->raw(*raw_line);
      if (!r) return report_error(r.error());
      std::printf("%s\n", r->dump().c_str());
      return r->value("ok", false) ? 0 : 2;
    };
  });
  auto wjson = std::make_shared<bool>(false);
  auto* w = app.add_subcommand("watch", "Follow the session live: prompts, shots and verdicts as they happen");
  w->add_flag("--json", *wjson, "One JSON event per line");
  w->callback([&action, &daemon, wjson] { action = [&daemon, wjson] { return watch(daemon, *wjson); }; });
}

}  // namespace flarerig::cli
