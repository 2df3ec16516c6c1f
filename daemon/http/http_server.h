// flarerigd --http: the operator page and an HTTP API that mirrors the socket API. Every request of the
// socket protocol goes through the same handler (engine_api.h handle_request), so validation and error
// texts are the socket's:
//   GET  /api/status, /api/ping                    answered at once from the engine's snapshot
//   POST /api/<method>  body: the params object    start, confirm, retake, skip, regt, calibrate, pause,
//                                                  resume, abort — answered when the worker has done it
//   GET  /api/events                               Server-Sent Events: a "status" event, then every
//                                                  event a socket subscriber gets, as JSON `data:` lines
//   GET  /api/catalog/{sessions,scenes,pairs,pair/N,capture/N,calibrations,calibration/N}   read-only
//   GET  /img/capture/N.jpg, /img/pair/N/check.jpg, /img/calibration/N/{heatmap,contact_sheet}.png
//   GET  /report?session=N                         the session report (report_html.h), one HTML file
// Replies: {"ok": true, "result": ...} or {"ok": false, "error": {"code", "message"}} with 400 bad input,
// 404 not found, 409 busy, 503 shutting down, 500 otherwise. Access: http_auth.h. The transport
// (http_transport.h, libmicrohttpd) moves bytes on one event thread and holds no thread per connection: an
// event stream or a request the engine answers later is a suspended connection; catalogue and image reads
// run on a small pool. Nothing here runs on the engine's worker or the socket thread, and the engine's
// event sink only queues (EventHub::publish).
#pragma once
#include <chrono>
#include <filesystem>
#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "daemon/api/json_line_server.h"
#include "drivers/core/error.h"

namespace flarerig {

struct HttpOptions {
  std::string host = "127.0.0.1";
  int port = 8080;                                  // 0: any free port
  std::filesystem::path root;                       // dataset root (catalogue, images, ROOT/.cache/thumbs)
  std::string catalog_url;                          // the rig's catalogue on PostgreSQL; empty: ROOT/catalog.sqlite
  std::filesystem::path token_file;                 // written 0600 with the access token
  int threads = 4;                                  // the pool for catalogue and image reads
  std::chrono::milliseconds header_deadline{5000};  // a request's headers complete within this of the connect
  unsigned max_connections = 2048;                  // in all (lowered to fit the fd limit)
  size_t max_pending = 256;                         // connections still without their headers; the oldest is cut
};

bool is_loopback_host(const std::string& host);

class HttpServer {
 public:
  // Binds, writes the token file and serves on its own threads. BadInput for an address that is not
  // loopback (the caller decides whether that was asked for), Io when the port cannot be bound.
  static Result<std::unique_ptr<HttpServer>> start(const HttpOptions& options, JsonLineServer::Handler handler);
  ~HttpServer();
  HttpServer(const HttpServer&) = delete;
  HttpServer& operator=(const HttpServer&) = delete;

  void publish(const nlohmann::json& event);  // any thread, never blocks: to every event stream
  void stop();                                // closes the streams, stops serving, joins its threads
  int port() const;
  std::string url() const;  // the page with ?token=
  const std::string& token() const;
  const std::filesystem::path& token_file() const;  // where the token is (see write_token_file)

  struct Impl;

 private:
  explicit HttpServer(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace flarerig
