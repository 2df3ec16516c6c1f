// Subcommand registration: each cmd_*.cpp adds its subcommands to the app and sets what runs.
#pragma once
#include <cstdlib>
#include <functional>
#include <string>

#include <CLI/CLI.hpp>

#include "drivers/core/error.h"

namespace flarerig::cli {

// The action chosen by the parsed command line; returns the process exit code.
using Action = std::function<int()>;

void add_sim_commands(CLI::App& app, Action& action);
void add_check_static_command(CLI::App& app, Action& action);
void add_demo_command(CLI::App& app, Action& action);
void add_catalog_commands(CLI::App& app, Action& action);
void add_catalog_query_commands(CLI::App* catalog, Action& action);
void add_catalog_sync_command(CLI::App* catalog, Action& action);
void add_devices_command(CLI::App& app, Action& action);
void add_plate_command(CLI::App& app, Action& action);
void add_camera_command(CLI::App& app, Action& action);
void add_dataset_commands(CLI::App& app, Action& action);
void add_psf_commands(CLI::App& app, Action& action);
void add_synth_command(CLI::App& app, Action& action);
void add_ghosts_commands(CLI::App& app, Action& action);
void add_reflect_commands(CLI::App& app, Action& action);
void add_report_command(CLI::App& app, Action& action);
struct DaemonAddress;
// `daemon` is the global --socket / --root (see client.h); it is read when the action runs.
void add_calibrate_command(CLI::App& app, Action& action, const DaemonAddress& daemon);
void add_calibration_queries(CLI::App* catalog, Action& action);
void add_operator_commands(CLI::App& app, Action& action, const DaemonAddress& daemon);
void add_ping_command(CLI::App& app, Action& action, const DaemonAddress& daemon);

// Prints "flarerig: <message>" to stderr; returns the exit code for the error kind
// (2 bad input, 3 not found, 4 device busy/claimed/disconnected, 1 anything else).
int report_error(const Error& error);

// Whether a --root conflicts with --catalog: every --root defaults to $FLARERIG_ROOT (main.cpp), and a
// user who keeps that set for the rig must still be able to ask the shared catalogue. So a --root that
// is just $FLARERIG_ROOT's value gives way to --catalog; one typed differently is a conflict.
inline bool root_conflicts_with_catalog(const std::string& root) {
  const char* env = std::getenv("FLARERIG_ROOT");
  return !root.empty() && (env == nullptr || root != env);
}

}  // namespace flarerig::cli
