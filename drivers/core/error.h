// Error values shared by every layer: drivers translate library codes into these, nothing else leaks out.
#pragma once
#include <expected>
#include <string>
#include <string_view>

namespace flarerig {

enum class ErrorCode {
  Timeout,
  Disconnected,
  Busy,
  Claimed,
  Protocol,
  Alarm,
  NotFound,
  Io,
  BadInput,
  Unsupported,
  Interrupted,
  Internal
};

std::string_view to_string(ErrorCode code);

struct Error {
  ErrorCode code = ErrorCode::Internal;
  std::string message;
  bool retryable = false;

  std::string describe() const { return std::string(to_string(code)) + ": " + message; }
};

template <typename T>
using Result = std::expected<T, Error>;
using Status = std::expected<void, Error>;

inline std::unexpected<Error> fail(ErrorCode code, std::string message, bool retryable = false) {
  return std::unexpected(Error{code, std::move(message), retryable});
}

}  // namespace flarerig
