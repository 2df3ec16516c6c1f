// The daemon's methods: what each JSON request does. Types are checked first (check_request_params,
// daemon/api/request_line.h), so the engine only ever sees well-formed calls; status, ping and subscribe
// answer at once from the engine's snapshot, everything else is queued for the engine's worker and
// answered when it has been carried out.
//
//   status | start {plan} | confirm {degradation?, note?} | retake | skip | regt
//   calibrate {plan} | pause {immediate?} | resume | abort {reason?} | subscribe | ping
#pragma once
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "daemon/api/json_line_server.h"
#include "daemon/engine/engine_host.h"

namespace flarerig {

std::optional<Result<nlohmann::json>> handle_request(EngineHost& host, const std::string& method,
                                                     const nlohmann::json& params, bool& subscribe,
                                                     JsonLineServer::Respond later);

// $XDG_RUNTIME_DIR/flarerigd.sock, or <root>/flarerigd.sock when XDG_RUNTIME_DIR is not set
// (root empty: none — the caller must be told).
std::string default_socket_path(const std::string& root);

}  // namespace flarerig
