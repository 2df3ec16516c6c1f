// The daemon's methods: what each JSON request does to the capture engine. Types are checked here, so
// the engine only ever sees well-formed calls.
//
//   status | start {plan} | confirm {degradation?, note?} | retake | skip | regt
//   pause {immediate?} | resume | abort {reason} | subscribe | ping
#pragma once
#include <string>

#include <nlohmann/json.hpp>

#include "daemon/engine/engine.h"

namespace flarerig {

Result<nlohmann::json> handle_request(CaptureEngine& engine, const std::string& method, const nlohmann::json& params, bool& subscribe);

// $XDG_RUNTIME_DIR/flarerigd.sock, or <root>/flarerigd.sock when XDG_RUNTIME_DIR is not set
// (root empty: none — the caller must be told).
std::string default_socket_path(const std::string& root);

}  // namespace flarerig
