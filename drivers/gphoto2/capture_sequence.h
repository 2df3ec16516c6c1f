// One tethered capture, the way libgphoto2 users learn to do it: trigger (retrying -110 busy with
// back-off after draining events), reconnect once on a lost link (-52 / -7 / -10), drain events until
// every file of the shot is announced (RAW+JPEG bodies add a second file), download the primary file
// (RAW when there is one), and delete the shot from the card only when asked. Runs against CaptureIo so
// the sequence and every error code can be tested without a camera.
#pragma once
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "drivers/core/error.h"

namespace flarerig {

class CaptureIo {
 public:
  enum class Event { Timeout, FileAdded, CaptureComplete, Other };
  virtual ~CaptureIo() = default;
  // gphoto2 result; camera_path = "/folder/name", or empty when the file will be announced by an event
  // (an event-driven trigger: InitiateCapture returns at once, FileAdded follows).
  virtual int trigger(std::string& camera_path) = 0;
  virtual int next_event(int timeout_ms, Event& event, std::string& camera_path) = 0;
  virtual int download(const std::string& camera_path, const std::filesystem::path& to) = 0;
  virtual int remove(const std::string& camera_path) = 0;
  virtual Status reconnect() = 0;
};

struct CaptureSequenceOptions {
  int max_busy_retries = 3;
  int backoff_ms = 200;               // doubles every retry
  bool delete_from_card = false;      // only meaningful when the capture target is the card
  int event_timeout_ms = 300;         // quiet time that ends the event drain
  int capture_timeout_ms = 30000;     // event-driven trigger: the longest wait for the first FileAdded
  std::function<bool()> interrupted;  // raised during the wait for the file: Interrupted, nothing downloaded
};

struct CaptureSequenceResult {
  std::string primary;             // the downloaded file, on the camera
  std::vector<std::string> files;  // every file the shot made (primary first)
  int busy_retries = 0;
  bool reconnected = false;
  double trigger_ms = 0, events_ms = 0, download_ms = 0;
};

Result<CaptureSequenceResult> run_capture_sequence(CaptureIo& io, const CaptureSequenceOptions& options,
                                                   const std::filesystem::path& download_to);

bool is_raw_camera_file(const std::string& name);

}  // namespace flarerig
