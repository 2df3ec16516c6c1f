// JSON lines over a Unix domain socket: one request object per line, one reply per request, and an
// event stream for clients that subscribed. Malformed input gets an error reply, never a crash; a line
// longer than the cap gets an error and the connection is closed (the daemon keeps serving others).
#pragma once
#include <functional>
#include <map>
#include <string>

#include <nlohmann/json.hpp>

#include "drivers/core/error.h"

namespace flarerig {

class JsonLineServer {
 public:
  static constexpr size_t kMaxLine = 64 * 1024;
  // Returns the `result` of a reply, or an error; `subscribe` marks the client as an event subscriber.
  using Handler = std::function<Result<nlohmann::json>(const std::string& method, const nlohmann::json& params, bool& subscribe)>;

  // Binds `path` with mode 0600; a stale socket file (nobody listening) is replaced, a live one is an error.
  static Result<JsonLineServer> listen(const std::string& path, Handler handler);
  JsonLineServer(JsonLineServer&&) noexcept;
  JsonLineServer& operator=(JsonLineServer&&) = delete;
  ~JsonLineServer();

  // Waits up to timeout_ms for activity and serves it. Returns false if interrupted by a signal.
  bool poll_once(int timeout_ms);
  void broadcast(const nlohmann::json& event);
  const std::string& path() const { return path_; }

 private:
  JsonLineServer(int fd, std::string path, Handler handler) : listen_fd_(fd), path_(std::move(path)), handler_(std::move(handler)) {}
  struct Client {
    std::string in;
    bool subscribed = false;
  };
  void accept_clients();
  bool serve(int fd, Client& c);  // false: close the connection
  nlohmann::json handle_line(const std::string& line, Client& c);
  static bool send_line(int fd, const std::string& line);

  int listen_fd_ = -1;
  std::string path_;
  Handler handler_;
  std::map<int, Client> clients_;
};

}  // namespace flarerig
