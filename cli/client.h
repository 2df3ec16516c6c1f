// The CLI's side of the daemon socket: connect, one request / one reply, or a stream of events.
#pragma once
#include <string>

#include <nlohmann/json.hpp>

#include "drivers/core/error.h"

namespace flarerig::cli {

// Where the operator commands find flarerigd: the global --socket and --root options (whose defaults
// are $FLARERIG_SOCKET and $FLARERIG_ROOT).
struct DaemonAddress {
  std::string socket, root;
};

// --socket, else the socket flarerigd picks by default: $XDG_RUNTIME_DIR/flarerigd.sock, else
// ROOT/flarerigd.sock (when both can be named, the one that exists). Empty with no way to tell.
std::string resolve_socket(const DaemonAddress& where);

class DaemonClient {
 public:
  static Result<DaemonClient> connect(const std::string& socket_path);
  // connect(resolve_socket(where)), or BadInput saying what to pass when no socket can be named.
  static Result<DaemonClient> connect(const DaemonAddress& where);
  DaemonClient(DaemonClient&& o) noexcept : fd_(o.fd_), buffer_(std::move(o.buffer_)) { o.fd_ = -1; }
  DaemonClient& operator=(DaemonClient&&) = delete;
  ~DaemonClient();

  // Sends a request; returns its `result`, or the daemon's error as an Error.
  Result<nlohmann::json> call(const std::string& method, const nlohmann::json& params = nlohmann::json::object());
  // Sends `line` exactly as given (plus a newline) and returns the reply line: for debugging the protocol.
  Result<nlohmann::json> raw(const std::string& line);
  // Next event line (after subscribe); Timeout if none within timeout_ms (< 0: wait forever).
  Result<nlohmann::json> next_event(int timeout_ms);
  // For poll(): the socket, and whether a whole line is already buffered (poll would not report it).
  int fd() const { return fd_; }
  bool has_buffered_line() const { return buffer_.find('\n') != std::string::npos; }

 private:
  explicit DaemonClient(int fd) : fd_(fd) {}
  Result<nlohmann::json> read_line(int timeout_ms);
  int fd_ = -1;
  std::string buffer_;
  int next_id_ = 1;
};

}  // namespace flarerig::cli
