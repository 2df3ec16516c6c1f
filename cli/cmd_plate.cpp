// `flarerig plate --device SPEC status|home|move X Y|led INDEX LEVEL|off`: drive a point-source plate by
// hand — the first thing to try on a new rig, and what a lab user does when a calibration run looks wrong.
#include <cstdio>
#include <memory>

#include <nlohmann/json.hpp>

#include "cli/commands.h"
#include "compose/backends.h"

namespace flarerig::cli {
namespace {

struct PlateArgs {
  std::string device = "sim";
  bool json = false;
  double x = 0, y = 0;
  std::string index = "all";
  double level = 1.0;
};

int run_plate(const PlateArgs& a, const std::string& what) {
  auto plate = make_default_registry().make_plate(a.device);
  if (!plate) return report_error(plate.error());
  if (auto s = (*plate)->open(); !s) return report_error(s.error());
  Status done;
  auto act = [&]() -> Status {
    if (what == "home") return (*plate)->home();
    if (what == "move") return (*plate)->move_to(a.x, a.y);
    if (what == "off") return (*plate)->set_source(-1, 0);
    if (what == "led") {
      int index = -1;
      if (a.index != "all") {
        char* end = nullptr;
        index = static_cast<int>(std::strtol(a.index.c_str(), &end, 10));
        if (end == a.index.c_str() || *end || index < 0)
          return fail(ErrorCode::BadInput, "LED index must be a number >= 0 or 'all', got '" + a.index + "'");
      }
      return (*plate)->set_source(index, a.level);
    }
    return {};
  };
  done = act();
  // Opening a GRBL port resets the board, which then boots in Alarm when homing is enabled: the policy is
  // to home (never to unlock blindly and move unhomed), then do what was asked.
  if (!done && done.error().code == ErrorCode::Alarm && what != "home") {
    std::fprintf(stderr, "flarerig: the plate is in Alarm (not homed since its reset): homing first\n");
    done = (*plate)->home();
    if (done) done = act();
  }
  if (!done) return report_error(done.error());
  auto info = (*plate)->info();
  if (!info) return report_error(info.error());
  auto pos = (*plate)->position();
  if (!pos) return report_error(pos.error());
  if (a.json) {
    std::printf(
        "%s\n",
        nlohmann::json{
            {"device", a.device},
            {"model", info->model},
            {"serial", info->serial},
            {"leds", {{"columns", info->led_columns}, {"rows", info->led_rows}, {"pitch_mm", info->led_pitch_mm}}},
            {"x_mm", pos->x_mm},
            {"y_mm", pos->y_mm}}
            .dump(2)
            .c_str());
  } else {
    std::printf("%s %s on %s: LEDs %dx%d (pitch %g mm), at (%.3f, %.3f) mm\n", info->model.c_str(),
                info->serial.c_str(), a.device.c_str(), info->led_columns, info->led_rows, info->led_pitch_mm,
                pos->x_mm, pos->y_mm);
  }
  (*plate)->close();
  return 0;
}

}  // namespace

void add_plate_command(CLI::App& app, Action& action) {
  auto a = std::make_shared<PlateArgs>();
  auto* plate = app.add_subcommand("plate", "Drive a point-source plate: status, home, move, LEDs");
  plate->add_option("--device", a->device, "grbl:PATH, psfp:PATH or sim (see `flarerig devices`)");
  plate->add_flag("--json", a->json, "Print one JSON object");
  plate->require_subcommand(1);
  plate->fallthrough();  // --device / --json may also come after the action
  plate->footer(
      "Examples:\n  flarerig plate --device grbl:/dev/ttyUSB0 home\n  flarerig plate --device grbl:/dev/ttyUSB0 move "
      "10 5\n"
      "  flarerig plate --device psfp:/dev/ttyACM0 led 13 0.5\n  flarerig plate --device sim status --json");
  auto* status = plate->add_subcommand("status", "Identity, LED grid and reported position");
  auto* home = plate->add_subcommand("home", "Home the stage (GRBL: $H, or unlock when homing is disabled)");
  auto* move = plate->add_subcommand("move", "Move to X Y mm; returns when the plate reports it is idle there");
  move->add_option("x", a->x, "X, mm")->required();
  move->add_option("y", a->y, "Y, mm")->required();
  auto* led = plate->add_subcommand("led", "Set one LED (or all) to a level 0..1");
  led->add_option("index", a->index, "LED index (row-major) or 'all'")->required();
  led->add_option("level", a->level, "0..1")->required()->check(CLI::Range(0.0, 1.0));
  auto* off = plate->add_subcommand("off", "Every LED off");
  for (auto [cmd, name] : {std::pair{status, "status"}, std::pair{home, "home"}, std::pair{move, "move"},
                           std::pair{led, "led"}, std::pair{off, "off"}}) {
    const std::string what = name;
    cmd->callback([&action, a, what] { action = [a, what] { return run_plate(*a, what); }; });
  }
}

}  // namespace flarerig::cli
