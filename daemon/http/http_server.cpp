#include "daemon/http/http_server.h"

#include "daemon/api/request_line.h"

#include <arpa/inet.h>

#include <atomic>
#include <charconv>
#include <condition_variable>
#include <deque>
#include <fstream>
#include <future>
#include <sstream>
#include <thread>

#include <fmt/format.h>
#include <httplib.h>

#include "daemon/api/request_line.h"
#include "daemon/catalog/calibration_store.h"
#include "daemon/catalog/catalog_location.h"
#include "daemon/catalog/queries.h"
#include "daemon/http/event_hub.h"
#include "daemon/http/http_auth.h"
#include "daemon/http/report_html.h"
#include "daemon/http/thumbnails.h"
#include "daemon/http/web_assets.h"

namespace flarerig {
namespace {

int http_status_of(ErrorCode code) {
  switch (code) {
    case ErrorCode::BadInput: return 400;
    case ErrorCode::NotFound: return 404;
    case ErrorCode::Busy:
    case ErrorCode::Claimed: return 409;
    case ErrorCode::Timeout: return 504;
    default: return 500;
  }
}

nlohmann::json error_body(const std::string& code, const std::string& message) {
  return {{"ok", false}, {"error", {{"code", code}, {"message", message}}}};
}

void reply_json(httplib::Response& res, const Result<nlohmann::json>& r) {
  res.set_header("Cache-Control", "no-store");
  if (!r) {
    res.status = http_status_of(r.error().code);
    res.set_content(error_body(std::string(to_string(r.error().code)), r.error().message).dump(), "application/json");
    return;
  }
  res.status = 200;
  res.set_content(nlohmann::json{{"ok", true}, {"result", *r}}.dump(), "application/json");
}

Result<std::optional<std::int64_t>> int_param(const httplib::Request& req, const char* key) {
  if (!req.has_param(key)) return std::optional<std::int64_t>{};
  const std::string v = req.get_param_value(key);
  if (v.empty()) return std::optional<std::int64_t>{};
  std::int64_t out = 0;
  const auto [end, ec] = std::from_chars(v.data(), v.data() + v.size(), out);
  if (ec != std::errc() || end != v.data() + v.size()) return fail(ErrorCode::BadInput, std::string("parameter '") + key + "' must be an integer, not '" + v + "'");
  return std::optional<std::int64_t>{out};
}

Result<std::optional<double>> double_param(const httplib::Request& req, const char* key) {
  if (!req.has_param(key) || req.get_param_value(key).empty()) return std::optional<double>{};
  const std::string v = req.get_param_value(key);
  double out = 0;
  const auto [end, ec] = std::from_chars(v.data(), v.data() + v.size(), out);
  if (ec != std::errc() || end != v.data() + v.size()) return fail(ErrorCode::BadInput, std::string("parameter '") + key + "' must be a number, not '" + v + "'");
  return std::optional<double>{out};
}

std::optional<std::string> text_param(const httplib::Request& req, const char* key) {
  if (!req.has_param(key) || req.get_param_value(key).empty()) return std::nullopt;
  return req.get_param_value(key);
}

// The `catalog pairs` filters from a query string (the same names as the CLI's options, without "--").
Result<PairFilter> pair_filter_of(const httplib::Request& req) {
  PairFilter f;
  f.degradation = text_param(req, "degradation");
  f.operator_name = text_param(req, "operator");
  f.camera = text_param(req, "camera");
  f.since = text_param(req, "since");
  f.until = text_param(req, "until");
  if (auto v = text_param(req, "verdict")) f.verdict = *v;
  if (auto v = text_param(req, "sort")) f.sort = *v;
  f.descending = req.has_param("desc") && req.get_param_value("desc") != "0" && req.get_param_value("desc") != "false";
  for (auto [key, dst] : {std::pair{"session", &f.session}, std::pair{"scene", &f.scene}}) {
    auto v = int_param(req, key);
    if (!v) return std::unexpected(v.error());
    *dst = *v;
  }
  for (auto [key, dst] : {std::pair{"min_shift", &f.min_shift_px}, std::pair{"max_shift", &f.max_shift_px}, std::pair{"min_confidence", &f.min_confidence}}) {
    auto v = double_param(req, key);
    if (!v) return std::unexpected(v.error());
    *dst = *v;
  }
  for (auto [key, dst] : {std::pair{"min_light_sources", &f.min_light_sources}, std::pair{"max_light_sources", &f.max_light_sources}}) {
    auto v = int_param(req, key);
    if (!v) return std::unexpected(v.error());
    if (*v) *dst = static_cast<int>(**v);
  }
  auto limit = int_param(req, "limit");
  if (!limit) return std::unexpected(limit.error());
  if (*limit) {
    if (**limit < 0) return fail(ErrorCode::BadInput, "parameter 'limit' must be 0 (all) or more");
    f.limit = static_cast<int>(**limit);
  }
  return f;
}

std::optional<std::string> read_file(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return std::nullopt;
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace

bool is_loopback_host(const std::string& host) {
  if (host == "localhost" || host == "::1") return true;
  in_addr a{};
  if (::inet_pton(AF_INET, host.c_str(), &a) == 1) return (ntohl(a.s_addr) >> 24) == 127;
  return false;
}

struct HttpServer::Impl {
  HttpOptions options;
  JsonLineServer::Handler handler;
  std::string token;
  std::vector<std::string> hosts;  // Host values the page answers to (empty: any, a wildcard bind)
  int port = 0;
  httplib::Server server;
  std::thread thread;
  EventHub hub;
  ThumbnailCache thumbs;
  std::atomic<bool> stopping{false};
  // Thumbnails of new shots are made here, off the engine's worker, once per shot.
  std::mutex thumb_mutex;
  std::condition_variable thumb_ready;
  std::deque<RowId> thumb_queue;
  std::thread thumb_thread;

  explicit Impl(const HttpOptions& o) : options(o), thumbs(o.root, o.catalog_url) {}

  std::string display_host() const { return options.host.find(':') != std::string::npos ? "[" + options.host + "]" : options.host; }

  // One request through the socket API's handler; waits (on this HTTP thread) for a reply given later.
  Result<nlohmann::json> call(const std::string& method, const nlohmann::json& params) {
    auto promise = std::make_shared<std::promise<Result<nlohmann::json>>>();
    auto answer = promise->get_future();
    bool subscribe = false;
    auto now = handler(method, params, subscribe, [promise](Result<nlohmann::json> r) { promise->set_value(std::move(r)); });
    if (now) return std::move(*now);
    while (answer.wait_for(std::chrono::milliseconds(200)) != std::future_status::ready)
      if (stopping) return fail(ErrorCode::Interrupted, "the daemon is shutting down; the request may not have been carried out (check the status)");
    return answer.get();
  }

  void make_thumbnails() {
    for (;;) {
      RowId id = 0;
      {
        std::unique_lock lock(thumb_mutex);
        thumb_ready.wait(lock, [&] { return stopping || !thumb_queue.empty(); });
        if (stopping) return;
        id = thumb_queue.front();
        thumb_queue.pop_front();
      }
      (void)thumbs.capture_thumbnail(id);  // a failure is answered when the page asks for it
    }
  }

  void routes();
};

void HttpServer::Impl::routes() {
  server.set_pre_routing_handler([this](const httplib::Request& req, httplib::Response& res) {
    res.set_header("X-Content-Type-Options", "nosniff");
    res.set_header("Referrer-Policy", "no-referrer");
    res.set_header("X-Frame-Options", "SAMEORIGIN");  // the page frames its own report
    res.set_header("Content-Security-Policy",
                   "default-src 'self'; img-src 'self' data:; style-src 'self' 'unsafe-inline'; script-src 'self'; frame-ancestors 'self'; form-action 'self'");
    RequestFacts f{req.method,
                   req.get_header_value("Host"),
                   req.get_header_value("Origin"),
                   req.get_header_value("Sec-Fetch-Site"),
                   req.get_header_value("Cookie"),
                   req.get_header_value(kTokenHeader),
                   req.has_param("token") ? req.get_param_value("token") : std::string()};
    const AccessDecision d = check_access(f, token, hosts);
    if (d.status != 200) {
      res.status = d.status;
      res.set_content(error_body(d.status == 401 ? "unauthorized" : "forbidden", d.message).dump(), "application/json");
      return httplib::Server::HandlerResponse::Handled;
    }
    if (d.set_cookie) {
      res.set_header("Set-Cookie", std::string(kTokenCookie) + "=" + token + "; Path=/; HttpOnly; SameSite=Strict");
      if (req.path == "/") {  // the token leaves the address bar (and the history)
        res.status = 303;
        res.set_header("Location", "/");
        return httplib::Server::HandlerResponse::Handled;
      }
    }
    return httplib::Server::HandlerResponse::Unhandled;
  });

  // The page carries the token for its POSTs' header (the cookie is HttpOnly; another origin cannot read
  // this page, so the token does not leak through it).
  server.Get("/", [this](const httplib::Request&, httplib::Response& res) {
    const WebAsset* a = find_web_asset("/index.html");
    std::string body(a->body);
    if (const auto at = body.find("{{TOKEN}}"); at != std::string::npos) body.replace(at, 9, token);
    res.set_header("Cache-Control", "no-store");
    res.set_content(std::move(body), std::string(a->content_type));
  });
  server.Get(R"(/(app\.js|app\.css|[a-z_]+\.js))", [](const httplib::Request& req, httplib::Response& res) {
    const WebAsset* a = find_web_asset(req.path);
    if (!a) { res.status = 404; return; }
    res.set_content(std::string(a->body), std::string(a->content_type));
  });

  server.Get("/api/status", [this](const httplib::Request&, httplib::Response& res) { reply_json(res, call("status", nlohmann::json::object())); });
  server.Get("/api/ping", [this](const httplib::Request&, httplib::Response& res) { reply_json(res, call("ping", nlohmann::json::object())); });
  server.Post(R"(/api/([a-z_]+))", [this](const httplib::Request& req, httplib::Response& res) {
    const std::string method = req.matches[1];
    nlohmann::json params = nlohmann::json::object();
    if (!req.body.empty()) {
      auto parsed = parse_request_params(req.body);  // the socket API's depth limit and errors
      if (!parsed) return reply_json(res, std::unexpected(parsed.error()));
      params = std::move(*parsed);
    }
    if (method == "subscribe") return reply_json(res, fail(ErrorCode::BadInput, "over HTTP, subscribe is GET /api/events (Server-Sent Events)"));
    reply_json(res, call(method, params));
  });

  server.Get("/api/events", [this](const httplib::Request&, httplib::Response& res) {
    auto stream = hub.open();  // before the status: no event between the two is lost
    auto first = call("status", nlohmann::json::object());
    nlohmann::json status_event = first ? *first : nlohmann::json::object();
    status_event["event"] = "status";
    res.set_header("Cache-Control", "no-store");
    res.set_chunked_content_provider(
        "text/event-stream",
        [stream, pending = "retry: 1000\ndata: " + status_event.dump() + "\n\n"](size_t, httplib::DataSink& sink) mutable {
          if (!pending.empty()) {
            const bool ok = sink.write(pending.data(), pending.size());
            pending.clear();
            return ok;
          }
          auto line = stream->next(std::chrono::seconds(15));
          if (!line) {
            if (stream->closed()) return false;
            static constexpr char kBeat[] = ": keep-alive\n\n";
            return sink.write(kBeat, sizeof kBeat - 1);
          }
          const std::string out = "data: " + *line + "\n\n";
          return sink.write(out.data(), out.size());
        },
        [this, stream](bool) { hub.release(stream); });
  });

  auto with_catalog = [this](httplib::Response& res, const std::function<Result<nlohmann::json>(Catalog&)>& fn) {
    auto catalog = open_catalog_read_only({options.root, options.catalog_url});
    if (!catalog) return reply_json(res, std::unexpected(catalog.error()));
    reply_json(res, fn(*catalog));
  };
  auto table = [](Result<Table> t) -> Result<nlohmann::json> {
    if (!t) return std::unexpected(t.error());
    return table_to_json(*t);
  };
  server.Get("/api/catalog/sessions", [=](const httplib::Request&, httplib::Response& res) {
    with_catalog(res, [&](Catalog& c) { return table(query_sessions(c)); });
  });
  server.Get("/api/catalog/scenes", [=](const httplib::Request& req, httplib::Response& res) {
    auto session = int_param(req, "session");
    if (!session) return reply_json(res, std::unexpected(session.error()));
    with_catalog(res, [&](Catalog& c) { return table(query_scenes(c, *session)); });
  });
  server.Get("/api/catalog/pairs", [=](const httplib::Request& req, httplib::Response& res) {
    auto filter = pair_filter_of(req);
    if (!filter) return reply_json(res, std::unexpected(filter.error()));
    with_catalog(res, [&](Catalog& c) { return table(query_pairs(c, *filter)); });
  });
  server.Get(R"(/api/catalog/pair/(\d+))", [=](const httplib::Request& req, httplib::Response& res) {
    with_catalog(res, [&](Catalog& c) { return show_pair(c, std::stoll(req.matches[1])); });
  });
  server.Get(R"(/api/catalog/capture/(\d+))", [=](const httplib::Request& req, httplib::Response& res) {
    with_catalog(res, [&](Catalog& c) { return show_capture(c, std::stoll(req.matches[1])); });
  });
  server.Get("/api/catalog/calibrations", [=](const httplib::Request&, httplib::Response& res) {
    with_catalog(res, [&](Catalog& c) { return list_calibrations(c); });
  });
  server.Get(R"(/api/catalog/calibration/(\d+))", [=](const httplib::Request& req, httplib::Response& res) {
    with_catalog(res, [&](Catalog& c) { return calibration_points(c, std::stoll(req.matches[1])); });
  });

  auto send_file = [](httplib::Response& res, const Result<std::filesystem::path>& path, const char* type) {
    if (!path) return reply_json(res, std::unexpected(path.error()));
    auto body = read_file(*path);
    if (!body) return reply_json(res, fail(ErrorCode::Io, "cannot read " + path->string()));
    res.set_header("Cache-Control", "private, max-age=3600");  // a capture never changes; its id is never reused
    res.set_content(std::move(*body), type);
  };
  server.Get(R"(/img/capture/(\d+)\.jpg)", [=, this](const httplib::Request& req, httplib::Response& res) {
    send_file(res, thumbs.capture_thumbnail(std::stoll(req.matches[1])), "image/jpeg");
  });
  server.Get(R"(/img/pair/(\d+)/check\.jpg)", [=, this](const httplib::Request& req, httplib::Response& res) {
    send_file(res, thumbs.pair_check_image(std::stoll(req.matches[1])), "image/jpeg");
  });
  server.Get(R"(/img/calibration/(\d+)/(heatmap|contact_sheet)\.png)", [=, this](const httplib::Request& req, httplib::Response& res) {
    const auto path = options.root / fmt::format("calibrations/c{:04d}", std::stoll(req.matches[1])) / (std::string(req.matches[2]) + ".png");
    if (std::error_code ec; !std::filesystem::exists(path, ec)) return reply_json(res, fail(ErrorCode::NotFound, "no " + path.filename().string() + " for this run (not analysed yet?)"));
    send_file(res, path, "image/png");
  });

  server.Get("/report", [this](const httplib::Request& req, httplib::Response& res) {
    auto session = int_param(req, "session");
    if (!session) return reply_json(res, std::unexpected(session.error()));
    if (!*session) return reply_json(res, fail(ErrorCode::BadInput, "/report needs ?session=N"));
    auto catalog = open_catalog_read_only({options.root, options.catalog_url});
    if (!catalog) return reply_json(res, std::unexpected(catalog.error()));
    auto html = session_report_html(*catalog, **session, &thumbs);
    if (!html) return reply_json(res, std::unexpected(html.error()));
    res.set_header("Cache-Control", "no-store");
    res.set_content(std::move(*html), "text/html; charset=utf-8");
  });
}

Result<std::unique_ptr<HttpServer>> HttpServer::start(const HttpOptions& options, JsonLineServer::Handler handler) {
  auto impl = std::make_unique<Impl>(options);
  impl->handler = std::move(handler);
  auto token = make_access_token();
  if (!token) return std::unexpected(token.error());
  impl->token = *token;
  const size_t threads = static_cast<size_t>(std::max(4, options.threads));
  impl->server.new_task_queue = [threads] { return new httplib::ThreadPool(threads); };
  impl->server.set_keep_alive_timeout(2);
  impl->server.set_payload_max_length(JsonLineServer::kMaxLine);  // the socket's line limit
  impl->routes();
  const bool bound = options.port == 0 ? (impl->port = impl->server.bind_to_any_port(options.host)) > 0
                                       : impl->server.bind_to_port(options.host, options.port);
  if (!bound) return fail(ErrorCode::Io, fmt::format("cannot listen on {}:{} (in use, or not an address of this machine)", options.host, options.port));
  if (options.port != 0) impl->port = options.port;
  const std::string shown = impl->display_host();
  if (options.host == "0.0.0.0" || options.host == "::") {
    impl->hosts.clear();
  } else {
    impl->hosts.push_back(fmt::format("{}:{}", shown, impl->port));
    if (is_loopback_host(options.host)) {
      impl->hosts.push_back(fmt::format("localhost:{}", impl->port));
      impl->hosts.push_back(fmt::format("127.0.0.1:{}", impl->port));
    }
  }
  if (auto s = write_token_file(options.token_file, impl->token); !s) return std::unexpected(s.error());
  Impl* raw = impl.get();
  impl->thread = std::thread([raw] { raw->server.listen_after_bind(); });
  impl->thumb_thread = std::thread([raw] { raw->make_thumbnails(); });
  return std::unique_ptr<HttpServer>(new HttpServer(std::move(impl)));
}

HttpServer::HttpServer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
HttpServer::~HttpServer() { stop(); }

void HttpServer::publish(const nlohmann::json& event) {
  if (impl_->stopping) return;
  impl_->hub.publish(event.dump());
  if (event.value("event", "") == "shot" && event.contains("shot") && event["shot"].contains("capture_id")) {
    {
      std::lock_guard lock(impl_->thumb_mutex);
      impl_->thumb_queue.push_back(event["shot"]["capture_id"].get<RowId>());
    }
    impl_->thumb_ready.notify_one();
  }
}

void HttpServer::stop() {
  if (!impl_ || impl_->stopping.exchange(true)) return;
  impl_->thumb_ready.notify_all();
  impl_->hub.close_all();
  impl_->server.stop();
  if (impl_->thread.joinable()) impl_->thread.join();
  if (impl_->thumb_thread.joinable()) impl_->thumb_thread.join();
}

int HttpServer::port() const { return impl_->port; }
const std::string& HttpServer::token() const { return impl_->token; }
std::string HttpServer::url() const { return fmt::format("http://{}:{}/?token={}", impl_->display_host(), impl_->port, impl_->token); }

}  // namespace flarerig
