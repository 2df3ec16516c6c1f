// flarerig: the operator's and the dataset user's command-line tool.
#include <cstdio>

#include "cli/commands.h"

namespace flarerig::cli {

int report_error(const Error& error) {
  std::fprintf(stderr, "flarerig: %s\n", error.message.c_str());
  switch (error.code) {
    case ErrorCode::BadInput: return 2;
    case ErrorCode::NotFound: return 3;
    case ErrorCode::Busy:
    case ErrorCode::Claimed:
    case ErrorCode::Disconnected: return 4;
    default: return 1;
  }
}

}  // namespace flarerig::cli

int main(int argc, char** argv) {
  CLI::App app{
      "flarerig: build real-captured lens-flare datasets whose GT/flare pairs can be trusted.\n"
      "Offline tools work on image files; the operator commands talk to flarerigd."};
  app.require_subcommand(1);
  app.set_version_flag("--version", "flarerig 0.1.0");
  flarerig::cli::Action action;
  std::string socket;
  app.add_option("--socket", socket, "flarerigd socket (default: $FLARERIG_SOCKET, else $XDG_RUNTIME_DIR/flarerigd.sock)");
  flarerig::cli::add_check_static_command(app, action);
  flarerig::cli::add_sim_commands(app, action);
  flarerig::cli::add_demo_command(app, action);
  flarerig::cli::add_catalog_commands(app, action);
  flarerig::cli::add_devices_command(app, action);
  flarerig::cli::add_plate_command(app, action);
  flarerig::cli::add_camera_command(app, action);
  flarerig::cli::add_dataset_commands(app, action);
  flarerig::cli::add_psf_commands(app, action);
  flarerig::cli::add_calibrate_command(app, action, socket);
  flarerig::cli::add_operator_commands(app, action, socket);
  app.footer(
      "Examples:\n"
      "  flarerig sim render --out gt.png --lens clean\n"
      "  flarerig sim render --out flare.png --lens oil --shift 0.3 0\n"
      "  flarerig check-static gt.png flare.png --json --overlay check.png\n"
      "  flarerig demo --root /tmp/dataset\n"
      "  flarerig catalog stats --root /tmp/dataset --json\n"
      "Operator (with flarerigd --root DIR --sim --socket S running):\n"
      "  flarerig --socket S session run --operator ana --scenes 2 --degradations 3 --shots 2\n"
      "  flarerig --socket S status | confirm --degradation oil --note \"thumb\" | retake | pause | watch");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  try {
    return action ? action() : 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "flarerig: internal error: %s\n", e.what());
    return 1;
  }
}
