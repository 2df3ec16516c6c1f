#include "drivers/gphoto2/capture_sequence.h"

#include <algorithm>
#include <cctype>
#include <chrono>
#include <thread>

#include <fmt/format.h>

#include <gphoto2/gphoto2-port-result.h>
#include <gphoto2/gphoto2-result.h>

#include "drivers/gphoto2/gphoto2_errors.h"

namespace flarerig {
namespace {

using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t) { return std::chrono::duration<double, std::milli>(Clock::now() - t).count(); }

bool link_lost(int r) {
  return r == GP_ERROR_IO_USB_FIND || r == GP_ERROR_IO || r == GP_ERROR_TIMEOUT || r == GP_ERROR_IO_READ ||
         r == GP_ERROR_IO_WRITE;
}

// Reads events until the camera has been quiet for timeout_ms (or 100 events); collects added files.
// With `until_complete`, CaptureComplete ends it too: the shot's files are all announced by then.
void drain(CaptureIo& io, int timeout_ms, std::vector<std::string>* added, bool until_complete = false) {
  for (int i = 0; i < 100; ++i) {
    CaptureIo::Event e = CaptureIo::Event::Timeout;
    std::string path;
    if (io.next_event(timeout_ms, e, path) < GP_OK || e == CaptureIo::Event::Timeout) return;
    if (e == CaptureIo::Event::FileAdded && added && std::find(added->begin(), added->end(), path) == added->end())
      added->push_back(path);
    if (until_complete && e == CaptureIo::Event::CaptureComplete) return;
  }
}

}  // namespace

bool is_raw_camera_file(const std::string& name) {
  std::string ext = std::filesystem::path(name).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  for (const char* r :
       {".cr2", ".cr3", ".nef", ".nrw", ".arw", ".dng", ".raf", ".orf", ".rw2", ".pef", ".srw", ".3fr", ".iiq"})
    if (ext == r) return true;
  return false;
}

Result<CaptureSequenceResult> run_capture_sequence(CaptureIo& io, const CaptureSequenceOptions& o,
                                                   const std::filesystem::path& to) {
  CaptureSequenceResult out;
  auto t = Clock::now();
  std::string first;
  int r = GP_OK;
  for (int attempt = 0;; ++attempt) {
    r = io.trigger(first);
    if (r == GP_ERROR_CAMERA_BUSY && out.busy_retries < o.max_busy_retries) {
      ++out.busy_retries;
      drain(io, 100, nullptr);  // a busy body stays busy until its event queue is empty
      std::this_thread::sleep_for(std::chrono::milliseconds(o.backoff_ms << (out.busy_retries - 1)));
      continue;
    }
    if (link_lost(r) && !out.reconnected) {
      out.reconnected = true;
      if (auto s = io.reconnect(); !s) return std::unexpected(s.error());
      continue;
    }
    break;
  }
  out.trigger_ms = ms_since(t);
  if (r < GP_OK) {
    drain(io, 100, nullptr);
    return std::unexpected(translate_gphoto2_error(
        r, out.busy_retries ? "capture (after " + std::to_string(out.busy_retries) + " busy retries)" : "capture"));
  }
  t = Clock::now();
  if (first.empty()) {
    // Event-driven: wait (bounded) for the body to announce the file; CaptureComplete without a file
    // is a failed capture, silence past the deadline a stuck one.
    // (A CaptureComplete seen here may be the previous shot's, late: it does not end the wait.)
    const auto deadline = Clock::now() + std::chrono::milliseconds(o.capture_timeout_ms);
    while (first.empty() && Clock::now() < deadline) {
      if (o.interrupted && o.interrupted())
        return fail(ErrorCode::Interrupted, "the capture was interrupted before the camera announced its file");
      CaptureIo::Event e = CaptureIo::Event::Timeout;
      std::string path;
      const int left =
          static_cast<int>(std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count());
      if (int er = io.next_event(std::clamp(left, 1, o.interrupted ? 50 : 500), e, path); er < GP_OK)
        return std::unexpected(translate_gphoto2_error(er, "wait for the captured file"));
      if (e == CaptureIo::Event::FileAdded) first = path;
    }
    if (first.empty())
      return fail(ErrorCode::Timeout,
                  fmt::format("the camera announced no file within {} s of the trigger (the capture never completed)",
                              o.capture_timeout_ms / 1000.0),
                  true);
  }
  out.files.push_back(first);
  drain(io, o.event_timeout_ms, &out.files, true);
  out.events_ms = ms_since(t);
  // The RAW file is the data; a JPEG companion is a preview.
  auto raw = std::find_if(out.files.begin(), out.files.end(), is_raw_camera_file);
  if (raw != out.files.end()) std::iter_swap(out.files.begin(), raw);
  out.primary = out.files.front();
  t = Clock::now();
  r = io.download(out.primary, to);
  // libgphoto2's PTP/IP reports a connection dropped mid-transfer as a plain GP_ERROR (-1).
  if ((link_lost(r) || r == GP_ERROR) && !out.reconnected) {
    // The link dropped mid-transfer; the file is still on the camera: reconnect and fetch it again.
    out.reconnected = true;
    if (auto s = io.reconnect(); !s) return std::unexpected(s.error());
    r = io.download(out.primary, to);
  }
  out.download_ms = ms_since(t);
  if (r < GP_OK) return std::unexpected(translate_gphoto2_error(r, "download " + out.primary));
  if (o.delete_from_card)
    for (const auto& f : out.files)
      if (int d = io.remove(f); d < GP_OK)
        return std::unexpected(translate_gphoto2_error(d, "delete " + f + " from the card"));
  return out;
}

}  // namespace flarerig
