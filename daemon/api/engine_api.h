// The daemon's methods: what each JSON request does to the capture engine or the calibration engine.
// Types are checked here, so the engines only ever see well-formed calls. One of the two runs at a time;
// pause / resume / abort go to whichever is open.
//
//   status | start {plan} | confirm {degradation?, note?} | retake | skip | regt
//   calibrate {plan} | pause {immediate?} | resume | abort {reason} | subscribe | ping
#pragma once
#include <string>

#include <nlohmann/json.hpp>

#include "daemon/engine/calibration_engine.h"
#include "daemon/engine/engine.h"

namespace flarerig {

struct Engines {
  CaptureEngine& capture;
  CalibrationEngine& calibration;
};

// The daemon's status: the capture engine's, with the calibration run's under "calibration" and
// "mode" saying which one is open (capture | calibration).
nlohmann::json daemon_status(const Engines& engines);

Result<nlohmann::json> handle_request(Engines& engines, const std::string& method, const nlohmann::json& params, bool& subscribe);

// $XDG_RUNTIME_DIR/flarerigd.sock, or <root>/flarerigd.sock when XDG_RUNTIME_DIR is not set
// (root empty: none — the caller must be told).
std::string default_socket_path(const std::string& root);

}  // namespace flarerig
