// flarerig: the operator's and the dataset user's command-line tool.
#include <cstdio>
#include <cstdlib>

#include "cli/client.h"
#include "cli/commands.h"
#include "cli/parse_errors.h"

namespace flarerig::cli {

int report_error(const Error& error) {
  std::fprintf(stderr, "flarerig: %s\n", error.message.c_str());
  switch (error.code) {
    case ErrorCode::BadInput:
      return 2;
    case ErrorCode::NotFound:
      return 3;
    case ErrorCode::Busy:
    case ErrorCode::Claimed:
    case ErrorCode::Disconnected:
      return 4;
    default:
      return 1;
  }
}

namespace {

// Every --root and --socket option, wherever it is registered, defaults to $FLARERIG_ROOT / $FLARERIG_SOCKET.
void use_environment_defaults(CLI::App& app) {
  for (CLI::Option* o : app.get_options()) {
    if (o->check_lname("root")) o->envname("FLARERIG_ROOT");
    if (o->check_lname("socket")) o->envname("FLARERIG_SOCKET");
  }
  for (CLI::App* sub : app.get_subcommands([](CLI::App*) { return true; })) use_environment_defaults(*sub);
}

}  // namespace
}  // namespace flarerig::cli

int main(int argc, char** argv) {
  CLI::App app{
      "flarerig: build real-captured lens-flare datasets whose GT/flare pairs can be trusted.\n"
      "Offline tools work on image files; the operator commands talk to flarerigd."};
  app.require_subcommand(1);
  app.set_version_flag("--version", "flarerig 0.1.0");
  // Options a subcommand does not know fall through to its parents: the global --socket and --root may
  // stand before or after the subcommand. Set before the subcommands are added, which inherit it.
  app.fallthrough();
  flarerig::cli::Action action;
  flarerig::cli::DaemonAddress daemon;
  app.add_option("--socket", daemon.socket,
                 "flarerigd socket (default: $XDG_RUNTIME_DIR/flarerigd.sock, else ROOT/flarerigd.sock)");
  // Before a subcommand it is also that subcommand's own --root, handed on through the option's
  // $FLARERIG_ROOT default (CLI11 reads environment defaults once the whole command line is parsed).
  app.add_option("--root", daemon.root,
                 "Dataset root: where the operator commands look for flarerigd.sock without XDG_RUNTIME_DIR; "
                 "before a subcommand, that subcommand's --root")
      ->each([](const std::string& root) { ::setenv("FLARERIG_ROOT", root.c_str(), 1); })
      ->trigger_on_parse();
  flarerig::cli::add_check_static_command(app, action);
  flarerig::cli::add_sim_commands(app, action);
  flarerig::cli::add_demo_command(app, action);
  flarerig::cli::add_catalog_commands(app, action);
  flarerig::cli::add_devices_command(app, action);
  flarerig::cli::add_plate_command(app, action);
  flarerig::cli::add_camera_command(app, action);
  flarerig::cli::add_dataset_commands(app, action);
  flarerig::cli::add_psf_commands(app, action);
  flarerig::cli::add_synth_command(app, action);
  flarerig::cli::add_ghosts_commands(app, action);
  flarerig::cli::add_reflect_commands(app, action);
  flarerig::cli::add_report_command(app, action);
  flarerig::cli::add_calibrate_command(app, action, daemon);
  flarerig::cli::add_operator_commands(app, action, daemon);
  flarerig::cli::add_ping_command(app, action, daemon);
  app.footer(
      "Examples:\n"
      "  flarerig sim render --out gt.png --lens clean\n"
      "  flarerig sim render --out flare.png --lens oil --shift 0.3 0\n"
      "  flarerig check-static gt.png flare.png --json --overlay check.png\n"
      "  flarerig demo --root /tmp/dataset\n"
      "  flarerig catalog stats --root /tmp/dataset --json\n"
      "Operator (with flarerigd --root DIR --sim --socket S running):\n"
      "  flarerig --socket S session run --operator ana --scenes 2 --degradations 3 --shots 2\n"
      "  flarerig --socket S status | confirm --degradation oil --note \"thumb\" | retake | pause | watch\n"
      "  flarerig status --root DIR        # finds DIR/flarerigd.sock when XDG_RUNTIME_DIR is not set\n"
      "Environment: FLARERIG_ROOT and FLARERIG_SOCKET are the defaults of every --root and --socket.\n"
      "  FLARERIG_CATALOG=postgresql://...: the rigs keep their catalogues on that server (flarerigd --catalog);\n"
      "  every --root command then opens the root's catalogue there instead of ROOT/catalog.sqlite (docs/lab.md).\n"
      "Exit codes: 0 ok, 2 bad input, 3 not found, 4 device busy/claimed/disconnected, 10 not static, 1 anything "
      "else.");
  flarerig::cli::use_environment_defaults(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return flarerig::cli::exit_for_parse_error(app, e, argc, argv);
  }
  try {
    return action ? action() : 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "flarerig: internal error: %s\n", e.what());
    return 1;
  }
}
