// Error values shared by every layer: drivers translate library codes into these, nothing else leaks out.
#pragma once
#include <expected>
#include <string>
#include <string_view>
#include <utility>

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

// A value or the Error that stopped it. [[nodiscard]]: a Result or a Status nobody looks at is a failure
// nobody hears of; where dropping one is right, cast it to (void) and say why on that line.
template <typename T>
class [[nodiscard]] Result : public std::expected<T, Error> {
 public:
  using std::expected<T, Error>::expected;
  Result(const std::expected<T, Error>& e) : std::expected<T, Error>(e) {}
  Result(std::expected<T, Error>&& e) : std::expected<T, Error>(std::move(e)) {}
};

class [[nodiscard]] Status : public std::expected<void, Error> {
 public:
  using std::expected<void, Error>::expected;
  Status(const std::expected<void, Error>& e) : std::expected<void, Error>(e) {}
  Status(std::expected<void, Error>&& e) : std::expected<void, Error>(std::move(e)) {}
};

inline std::unexpected<Error> fail(ErrorCode code, std::string message, bool retryable = false) {
  return std::unexpected(Error{code, std::move(message), retryable});
}

}  // namespace flarerig
