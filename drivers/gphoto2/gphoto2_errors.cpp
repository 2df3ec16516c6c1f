// Every gphoto2 code we handle on purpose is listed here; the rest keep gphoto2's own text.
#include "drivers/gphoto2/gphoto2_errors.h"

#include <gphoto2/gphoto2-port-result.h>
#include <gphoto2/gphoto2-result.h>

namespace flarerig {

Error translate_gphoto2_error(int r, const std::string& what) {
  const std::string gp = gp_result_as_string(r);
  const std::string base = what + ": " + gp + " (gphoto2 " + std::to_string(r) + ")";
  switch (r) {
    case GP_ERROR_IO_USB_CLAIM:
      return {ErrorCode::Claimed,
              base +
                  "; another process holds the camera — usually gvfs-gphoto2-volume-monitor: "
                  "run `pkill -f gvfs-gphoto2` or unmount the camera in the file manager",
              true};
    case GP_ERROR_CAMERA_BUSY:
      return {ErrorCode::Busy, base + "; the camera is still busy (pending events are drained before retrying)", true};
    case GP_ERROR_TIMEOUT:
      return {ErrorCode::Timeout, base, true};
    case GP_ERROR_MODEL_NOT_FOUND:
    case GP_ERROR_IO_USB_FIND:
    case GP_ERROR_FILE_NOT_FOUND:
    case GP_ERROR_DIRECTORY_NOT_FOUND:
      return {ErrorCode::NotFound, base, false};
    case GP_ERROR_IO:
    case GP_ERROR_IO_READ:
    case GP_ERROR_IO_WRITE:
    case GP_ERROR_IO_USB_CLEAR_HALT:
      return {ErrorCode::Disconnected, base + "; check the cable and that the camera is on", true};
    case GP_ERROR_IO_LOCK:
      return {ErrorCode::Claimed, base + "; the port is locked by another process", true};
    case GP_ERROR_NOT_SUPPORTED:
      return {ErrorCode::Unsupported, base, false};
    case GP_ERROR_BAD_PARAMETERS:
      return {ErrorCode::BadInput, base, false};
    case GP_ERROR_CORRUPTED_DATA:
      return {ErrorCode::Protocol, base, true};
    default:
      return {ErrorCode::Io, base, false};
  }
}

}  // namespace flarerig
