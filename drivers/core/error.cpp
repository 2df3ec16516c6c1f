// Names of error codes, for messages and JSON.
#include "drivers/core/error.h"

namespace flarerig {

std::string_view to_string(ErrorCode code) {
  switch (code) {
    case ErrorCode::Timeout:
      return "timeout";
    case ErrorCode::Disconnected:
      return "disconnected";
    case ErrorCode::Busy:
      return "busy";
    case ErrorCode::Claimed:
      return "claimed";
    case ErrorCode::Protocol:
      return "protocol";
    case ErrorCode::Alarm:
      return "alarm";
    case ErrorCode::NotFound:
      return "not-found";
    case ErrorCode::Io:
      return "io";
    case ErrorCode::BadInput:
      return "bad-input";
    case ErrorCode::Unsupported:
      return "unsupported";
    case ErrorCode::Interrupted:
      return "interrupted";
    case ErrorCode::Internal:
      return "internal";
  }
  return "internal";
}

}  // namespace flarerig
