// Operator commands: talk to flarerigd over its socket. session start / run, status, confirm, retake,
// skip, regt, pause, resume, abort, watch.
#include <cstdio>
#include <iostream>
#include <memory>

#include <nlohmann/json.hpp>

#include "cli/client.h"
#include "cli/commands.h"

namespace flarerig::cli {
namespace {

struct PlanArgs {
  std::string operator_name, notes;
  int scenes = 1, degradations = 3, shots = 2, gt_shots = 1;
  bool closing_gt = false;
  int iso = 0;
  double shutter = 0, aperture = 0;
  bool json = false;
};

void add_plan_options(CLI::App* cmd, PlanArgs& a) {
  cmd->add_option("--operator", a.operator_name, "Who is at the rig (stored with the session)")->required();
  cmd->add_option("--scenes", a.scenes, "Scenes S")->check(CLI::Range(1, 1000));
  cmd->add_option("--degradations", a.degradations, "Degradations K per scene")->check(CLI::Range(1, 100));
  cmd->add_option("--shots", a.shots, "Flare shots M per degradation")->check(CLI::Range(1, 1000));
  cmd->add_option("--gt-shots", a.gt_shots, "GT shots N per scene")->check(CLI::Range(1, 100));
  cmd->add_flag("--closing-gt", a.closing_gt, "Re-clean and re-shoot the GT at the end of each scene");
  cmd->add_option("--notes", a.notes, "Free text stored with the session");
  cmd->add_option("--iso", a.iso, "Lock ISO (default: what the camera is set to)");
  cmd->add_option("--shutter", a.shutter, "Lock shutter time, s");
  cmd->add_option("--aperture", a.aperture, "Lock f-number");
}

nlohmann::json plan_json(const PlanArgs& a) {
  nlohmann::json p = {{"operator", a.operator_name}, {"notes", a.notes}, {"scenes", a.scenes}, {"degradations", a.degradations},
                      {"shots", a.shots}, {"gt_shots", a.gt_shots}, {"closing_gt", a.closing_gt}};
  if (a.iso || a.shutter > 0 || a.aperture > 0)
    p["settings"] = {{"iso", a.iso ? a.iso : 400}, {"shutter_s", a.shutter > 0 ? a.shutter : 0.25}, {"aperture_f", a.aperture > 0 ? a.aperture : 8.0},
                     {"focal_length_mm", 35.0}, {"white_balance", "daylight"}};
  return p;
}

void print_calibration(const nlohmann::json& c) {
  std::printf("calibration run %s (%s): %s", c["calibration_run_id"].dump().c_str(), c.value("lens_state", "").c_str(), c.value("state", "?").c_str());
  if (const auto& p = c["progress"]; p.is_object())
    std::printf("   point %d/%d, %d of %d frames", p.value("point", 0), p.value("points", 0), p.value("frames_done", 0), p.value("frames", 0));
  std::printf("\n");
  if (c.contains("fault") && c["fault"].is_string()) std::printf("  fault: %s\n", c["fault"].get<std::string>().c_str());
}

void print_status(const nlohmann::json& s) {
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
    for (const auto& o : s["prompt"]["options"]) opts += (opts.empty() ? "" : " | ") + std::string("flarerig ") + o.get<std::string>();
    std::printf("  answer: %s\n", opts.c_str());
  }
  if (s.contains("fault") && s["fault"].is_string()) std::printf("  fault: %s\n", s["fault"].get<std::string>().c_str());
  if (s.contains("calibration") && s["calibration"].is_object()) print_calibration(s["calibration"]);
}

void print_shot(const nlohmann::json& shot) {
  const std::string kind = shot.value("kind", "");
  if (kind == "flare") {
    std::printf("  shot %-12s %-52s dx %+.3f dy %+.3f  %s\n", shot.value("degradation", "").c_str(), shot.value("path", "").c_str(),
                shot.value("dx", 0.0), shot.value("dy", 0.0),
                shot.value("accepted", false) ? "accepted" : ("REJECTED: " + shot.value("reason", "")).c_str());
  } else if (kind == "closing_gt") {
    std::printf("  closing GT  %-52s %s\n", shot.value("path", "").c_str(), shot.value("scene_unchanged", false) ? "scene unchanged" : ("SCENE CHANGED: " + shot.value("reason", "")).c_str());
  } else {
    std::printf("  shot GT     %-52s %d light source(s)\n", shot.value("path", "").c_str(), shot.value("light_sources", 0));
  }
  std::fflush(stdout);
}

void print_event(const nlohmann::json& e) {
  const std::string kind = e.value("event", "");
  if (kind == "shot") print_shot(e["shot"]);
  else if (kind == "state") print_status(e);
  else if (kind == "pause_requested") std::printf("  pause requested: pauses when this series (or calibration point) is done\n");
  else if (kind == "calibration_frame")
    std::printf("  frame %-5s %-44s point %d, %g s\n", e["frame"].value("kind", "").c_str(), e["frame"].value("path", "").c_str(), e["frame"].value("point", 0),
                e["frame"].value("exposure_s", 0.0));
  else if (kind == "calibration_analysing") std::printf("  all frames shot: analysing\n");
  else if (kind == "calibration_done") std::printf("  calibration done: %s\n", e["result"].dump().c_str());
  std::fflush(stdout);
}

// One request, printed for a person or as JSON; the exit code follows the error kind.
int simple_call(const DaemonAddress& daemon, const std::string& method, const nlohmann::json& params, bool json) {
  auto client = DaemonClient::connect(daemon);
  if (!client) return report_error(client.error());
  auto r = client->call(method, params);
  if (!r) return report_error(r.error());
  if (json) std::printf("%s\n", r->dump(2).c_str());
  else print_status(*r);
  return 0;
}

std::string ask(const std::string& question) {
  std::printf("%s", question.c_str());
  std::fflush(stdout);
  std::string line;
  if (!std::getline(std::cin, line)) return "\x04";
  return line;
}

// Interactive: start (or attach), show each prompt, read the answer, show every shot as it comes.
int run_interactive(const DaemonAddress& daemon, const PlanArgs* plan) {
  auto client = DaemonClient::connect(daemon);
  if (!client) return report_error(client.error());
  auto events = DaemonClient::connect(daemon);
  if (!events) return report_error(events.error());
  auto status = events->call("subscribe");
  if (!status) return report_error(status.error());
  if (plan) {
    auto started = client->call("start", {{"plan", plan_json(*plan)}});
    if (!started) return report_error(started.error());
    status = started;
  }
  std::printf("flarerig session run: Enter answers the prompt; Ctrl-D leaves (the daemon keeps the session).\n");
  for (;;) {
    // Show the shots that happened since the last prompt, in order, before the next prompt.
    bool changed = false;
    for (;;) {
      auto pending = events->next_event(0);
      if (!pending) break;
      if (pending->value("event", "") == "shot") print_shot((*pending)["shot"]);
      if (pending->value("event", "") == "state") changed = true;
    }
    if (changed) status = client->call("status");
    if (!status) return report_error(status.error());
    const std::string state = status->value("state", "");
    if (state == "done" || state == "aborted" || state == "idle") {
      print_status(*status);
      return state == "idle" ? 2 : 0;
    }
    if (state == "awaiting_operator" || state == "suspended" || state == "paused") {
      print_status(*status);
      const std::string kind = (*status)["prompt"].value("kind", "");
      Result<nlohmann::json> r = nlohmann::json();
      if (kind == "degrade") {
        std::string k = ask("  degradation kind (oil, dust, fingerprint, scratch, other) [oil]: ");
        if (k == "\x04") return 0;
        std::string note = ask("  note: ");
        if (note == "\x04") return 0;
        r = client->call("confirm", {{"degradation", k.empty() ? "oil" : k}, {"note", note}});
      } else if (kind == "rejected") {
        std::string k = ask("  retake, skip or regt [retake]: ");
        if (k == "\x04") return 0;
        r = client->call(k.empty() ? "retake" : k);
      } else if (kind == "fault" || kind == "paused") {
        std::string k = ask("  Enter to resume, or type abort: ");
        if (k == "\x04") return 0;
        r = k == "abort" ? client->call("abort", {{"reason", ask("  reason: ")}}) : client->call("resume");
      } else {
        if (ask("  Enter when done: ") == "\x04") return 0;
        r = client->call("confirm");
      }
      if (!r) {
        std::fprintf(stderr, "flarerig: %s\n", r.error().message.c_str());
        status = client->call("status");
      } else {
        status = r;
      }
      if (!status) return report_error(status.error());
      continue;
    }
    // Running: show the shots until the daemon needs us again.
    auto e = events->next_event(-1);
    if (!e) return report_error(e.error());
    if (e->value("event", "") == "shot") print_shot((*e)["shot"]);
    if (e->value("event", "") == "state") status = client->call("status");  // events may be stale; status is not
    if (!status) return report_error(status.error());
  }
}

int watch(const DaemonAddress& daemon, bool json) {
  auto client = DaemonClient::connect(daemon);
  if (!client) return report_error(client.error());
  auto s = client->call("subscribe");
  if (!s) return report_error(s.error());
  if (json) std::printf("%s\n", s->dump().c_str());
  else print_status(*s);
  for (;;) {
    auto e = client->next_event(-1);
    if (!e) return e.error().code == ErrorCode::Disconnected ? 0 : report_error(e.error());
    if (json) std::printf("%s\n", e->dump().c_str());
    else print_event(*e);
    std::fflush(stdout);
  }
}

}  // namespace

void add_operator_commands(CLI::App& app, Action& action, const DaemonAddress& daemon) {
  auto* session = app.add_subcommand("session", "Start or run a capture session on flarerigd");
  session->require_subcommand(1);
  auto start_args = std::make_shared<PlanArgs>();
  auto* start = session->add_subcommand("start", "Start a session; then answer the prompts with confirm / retake / ...");
  add_plan_options(start, *start_args);
  start->add_flag("--json", start_args->json, "Print the daemon's status as JSON");
  start->callback([&action, &daemon, start_args] {
    action = [&daemon, start_args] { return simple_call(daemon, "start", {{"plan", plan_json(*start_args)}}, start_args->json); };
  });
  auto run_args = std::make_shared<PlanArgs>();
  auto attach = std::make_shared<bool>(false);
  auto* run = session->add_subcommand("run", "Interactive: start a session and walk through every prompt in this terminal");
  run->add_flag("--attach", *attach, "Attach to the open session instead of starting one (no plan options needed)");
  add_plan_options(run, *run_args);
  run->get_option("--operator")->required(false);
  run->callback([&action, &daemon, run_args, attach] {
    action = [&daemon, run_args, attach] {
      if (!*attach && run_args->operator_name.empty()) return report_error({ErrorCode::BadInput, "--operator is required (or --attach)", false});
      return run_interactive(daemon, *attach ? nullptr : run_args.get());
    };
  });

  auto json = std::make_shared<bool>(false);
  auto* status = app.add_subcommand("status", "Where the session stands: state, position in the plan, the pending prompt");
  status->add_flag("--json", *json, "Print one JSON object (state, prompt, progress, plan, cursor, last_shot)");
  status->callback([&action, &daemon, json] { action = [&daemon, json] { return simple_call(daemon, "status", {}, *json); }; });

  auto deg = std::make_shared<std::string>(), note = std::make_shared<std::string>();
  auto* confirm = app.add_subcommand("confirm", "Confirm the pending prompt (cleaned, positioned, degradation applied)");
  confirm->add_option("--degradation", *deg, "What you applied (DEGRADE prompt): oil, dust, fingerprint, scratch, other");
  confirm->add_option("--note", *note, "Free text stored with the degradation");
  confirm->callback([&action, &daemon, deg, note] {
    action = [&daemon, deg, note] {
      nlohmann::json p = nlohmann::json::object();
      if (!deg->empty()) p["degradation"] = *deg;
      if (!note->empty()) p["note"] = *note;
      return simple_call(daemon, "confirm", p, false);
    };
  });
  for (auto [name, help] : {std::pair{"retake", "Shoot the rejected shot again"}, std::pair{"skip", "Go on without the rejected shot"},
                            std::pair{"regt", "The camera moved: re-clean and re-shoot the GT, later shots pair with it"},
                            std::pair{"resume", "Resume a paused or suspended session"}}) {
    auto* cmd = app.add_subcommand(name, help);
    const std::string method = name;
    cmd->callback([&action, &daemon, method] { action = [&daemon, method] { return simple_call(daemon, method, {}, false); }; });
  }
  auto now = std::make_shared<bool>(false);
  auto* pause = app.add_subcommand("pause", "Pause when the current series of shots is done (--now: right away)");
  pause->add_flag("--now", *now, "Pause right away, between two shots");
  pause->callback([&action, &daemon, now] { action = [&daemon, now] { return simple_call(daemon, "pause", {{"immediate", *now}}, false); }; });
  auto reason = std::make_shared<std::string>();
  auto* abort = app.add_subcommand("abort", "End the session early; every shot taken so far is kept");
  abort->add_option("--reason", *reason, "Why (stored with the session)")->required();
  abort->callback([&action, &daemon, reason] { action = [&daemon, reason] { return simple_call(daemon, "abort", {{"reason", *reason}}, false); }; });
  auto raw_line = std::make_shared<std::string>();
  auto* rpc = app.add_subcommand("rpc", "Send one raw request line to flarerigd and print its reply (protocol debugging)");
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
