// JSON lines over a Unix domain socket: one request object per line, one reply per request, and an
// event stream for clients that subscribed. Malformed input gets an error reply, never a crash; a line
// longer than the cap gets an error and the connection is closed (the daemon keeps serving others).
// A handler may answer later, from any thread (a request the engine's worker handles): the reply and
// broadcast events are queued and a wake-up pipe makes poll_once() send them, so the thread that serves
// the socket never waits for a device.
#pragma once
#include <functional>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <vector>
#include <string>

#include <nlohmann/json.hpp>

#include "drivers/core/error.h"

namespace flarerig {

class JsonLineServer {
 public:
  static constexpr size_t kMaxLine = 64 * 1024;
  // Sends the reply to a request answered later; callable once, from any thread.
  using Respond = std::function<void(Result<nlohmann::json>)>;
  // Returns the `result` of a reply or an error, or nothing when `later` will be called with it;
  // `subscribe` marks the client as an event subscriber.
  using Handler = std::function<std::optional<Result<nlohmann::json>>(const std::string& method, const nlohmann::json& params, bool& subscribe,
                                                                      Respond later)>;

  // Binds `path` with mode 0600; a stale socket file (nobody listening) is replaced, a live one is an error.
  static Result<JsonLineServer> listen(const std::string& path, Handler handler);
  JsonLineServer(JsonLineServer&&) noexcept;
  JsonLineServer& operator=(JsonLineServer&&) = delete;
  ~JsonLineServer();

  // Waits up to timeout_ms for activity and serves it. Returns false if interrupted by a signal.
  bool poll_once(int timeout_ms);
  void broadcast(const nlohmann::json& event);  // any thread
  const std::string& path() const { return path_; }

 private:
  JsonLineServer(int fd, std::string path, Handler handler);
  struct Client {
    std::uint64_t id = 0;  // fds are reused; a late reply must not reach the next client on the same fd
    std::string in;
    bool subscribed = false;
  };
  struct Outgoing {
    std::uint64_t client = 0;  // 0: a broadcast to the subscribers
    std::string line;
  };
  // Queued replies and events, shared with the threads that answer later.
  struct Outbox {
    std::mutex mutex;
    std::vector<Outgoing> lines;
    int wake_write = -1;
    void push(Outgoing o);
  };
  void accept_clients();
  bool serve(int fd, Client& c);  // false: close the connection
  std::optional<nlohmann::json> handle_line(const std::string& line, Client& c);
  void flush_outbox();
  static bool send_line(int fd, const std::string& line);

  int listen_fd_ = -1;
  int wake_read_ = -1;
  std::string path_;
  Handler handler_;
  std::map<int, Client> clients_;
  std::uint64_t next_client_ = 1;
  std::shared_ptr<Outbox> outbox_;
};

}  // namespace flarerig
