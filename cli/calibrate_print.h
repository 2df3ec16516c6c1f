// How `flarerig calibrate` reports a run: progress with an ETA while it shoots, the result and every
// grid point's score when the analysis is done.
#pragma once
#include <chrono>
#include <string>

#include <nlohmann/json.hpp>

namespace flarerig::cli {

// The engine's "progress" objects, printed to stderr: on a terminal one line rewritten in place, into a
// file or pipe one line per grid point. The ETA comes from the frame rate seen by this process.
class CalibrationProgress {
 public:
  void update(const nlohmann::json& progress);

 private:
  bool tty_ = false, started_ = false;
  int last_point_ = -1, first_frames_done_ = 0;
  std::chrono::steady_clock::time_point start_;
};

// "42 s", "3 min 05 s", "1 h 12 min".
std::string format_duration(double seconds);

// One or two lines on similarity against field distance (summary "field_similarity"): the radius within
// which it stays above the threshold, the fitted footprint shift and d, the flag.
std::string field_similarity_line(const nlohmann::json& field);

// The run's final status (`result` as CalibrationEngine reports it). `root` is the dataset root when
// known: paths are printed absolute and each grid point's score is read from the catalogue; empty when
// only the daemon knows it. Returns the exit code (0 done, 1 aborted or analysis failed, 4 suspended).
int print_calibration_result(const nlohmann::json& status, bool json, const std::string& root);

}  // namespace flarerig::cli
