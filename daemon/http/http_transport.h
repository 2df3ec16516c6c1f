// The HTTP transport under the operator page: GNU libmicrohttpd on one internal epoll thread, which only
// moves bytes and never waits. Why this library (docs/daemon.md, "The HTTP layer"): it has a total
// connection limit, suspended connections (a Server-Sent-Event stream or a request the engine answers
// later costs a socket and a few hundred bytes, never a thread) and counts every body the same whatever its
// transfer encoding. What it lacks is added here:
//   - a whole-header deadline: a connection that has not sent its request's complete headers within
//     `header_deadline` of being accepted is shut down, however slowly it trickles (slowloris);
//   - a cap on such header-less connections: beyond `max_pending`, the oldest of them is cut (once it
//     had `pending_grace` to send its headers), so a flood of idle connects never locks a real client out;
//   - a gate run on the headers (the access check), whose refusal is answered at once and closes the
//     connection before any body is read;
//   - `max_body` on every body (Content-Length refused with 413 up front; a chunked body is cut when it
//     grows past it);
//   - work that may block (catalogue reads, thumbnails) on a small pool of its own, the connection
//     suspended meanwhile.
// The listening socket is made here, without SO_REUSEPORT: a second daemon cannot bind the same port.
#pragma once
#include <chrono>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "daemon/http/event_hub.h"
#include "drivers/core/error.h"

namespace flarerig {

struct HttpRequest {
  std::string method;                          // GET, POST, HEAD, ...
  std::string path;                            // without the query
  std::map<std::string, std::string> headers;  // names lower-case
  std::map<std::string, std::string> params;   // the query, decoded (first of repeated names)
  std::string body;
  std::string header(const std::string& lower_name) const;
  bool has_param(const std::string& key) const { return params.count(key) != 0; }
  std::string param(const std::string& key) const;
};

struct HttpReply {
  int status = 200;
  std::string body;
  std::string content_type = "application/json";
  std::vector<std::pair<std::string, std::string>> headers;
  bool close = false;  // Connection: close after it
};

// What a route does with a request (exactly one member set).
struct HttpDispatch {
  std::optional<HttpReply> now;                               // answered on the event thread (must not block)
  std::function<HttpReply()> blocking;                        // run on the transport's pool
  std::function<void(std::function<void(HttpReply)>)> later;  // started on the event thread; answer once, any thread
  std::shared_ptr<EventHub::Stream> stream;  // an event stream: `stream_first`, then its lines as `data:`
  std::string stream_first;
  HttpReply stream_head;                // status and headers of the stream (body unused)
  std::function<void()> stream_closed;  // when the stream's connection is gone
};

struct HttpTransportOptions {
  std::string host = "127.0.0.1";
  int port = 0;  // 0: any free port
  size_t max_body = 1 << 20;
  std::chrono::milliseconds header_deadline{5000};
  unsigned idle_timeout_s = 20;                   // a keep-alive connection without traffic (SSE beats every 15 s)
  unsigned max_connections = 2048;                // lowered to fit the fd limit
  size_t max_pending = 256;                       // connections still without complete headers ...
  std::chrono::milliseconds pending_grace{1000};  // ... beyond which the oldest is cut, once it had this long
  int workers = 4;
  size_t max_queued_jobs = 256;
  std::chrono::milliseconds heartbeat{15000};
  std::vector<std::pair<std::string, std::string>> common_headers;  // on every reply
};

class HttpTransport {
 public:
  using Gate = std::function<std::optional<HttpReply>(const HttpRequest&)>;  // a reply refuses (and closes)
  using Router = std::function<HttpDispatch(HttpRequest&)>;

  static Result<std::unique_ptr<HttpTransport>> start(const HttpTransportOptions& options, Gate gate, Router router);
  ~HttpTransport();
  HttpTransport(const HttpTransport&) = delete;
  HttpTransport& operator=(const HttpTransport&) = delete;

  int port() const;
  void wake_streams();  // after EventHub::publish: the suspended streams look for new lines
  void stop();          // answers what waits, ends the streams, closes every connection, joins; bounded

  struct Core;

 private:
  explicit HttpTransport(std::shared_ptr<Core> core);
  std::shared_ptr<Core> core_;
};

}  // namespace flarerig
