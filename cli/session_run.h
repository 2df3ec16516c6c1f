// `flarerig session run`: the interactive front end of a capture session on flarerigd.
#pragma once
#include <optional>

#include <nlohmann/json.hpp>

#include "cli/client.h"

namespace flarerig::cli {

// Starts a session with `plan` (or attaches to the open one without), then asks every prompt's question
// in this terminal while printing every shot's verdict the moment the daemon sends it. At the end of
// the input (Ctrl-D, or the last piped answer) it follows the session to the next prompt it cannot
// answer, prints what happened on the way, and leaves; the daemon keeps the session.
// Returns the exit code: 0 done, aborted or left; 2 nothing to attach to; else the error's code.
int run_session_interactive(const DaemonAddress& daemon, const std::optional<nlohmann::json>& plan);

}  // namespace flarerig::cli
