#include "daemon/http/http_server.h"

#include <arpa/inet.h>

#include <atomic>
#include <charconv>
#include <climits>
#include <condition_variable>
#include <deque>
#include <fstream>
#include <sstream>
#include <thread>

#include <fmt/format.h>

#include "daemon/api/request_line.h"
#include "daemon/catalog/calibration_store.h"
#include "daemon/catalog/catalog_location.h"
#include "daemon/catalog/queries.h"
#include "daemon/http/event_hub.h"
#include "daemon/http/http_auth.h"
#include "daemon/http/http_transport.h"
#include "daemon/http/report_html.h"
#include "daemon/http/thumbnails.h"
#include "daemon/http/web_assets.h"

namespace flarerig {
namespace {

int http_status_of(ErrorCode code) {
  switch (code) {
    case ErrorCode::BadInput:
      return 400;
    case ErrorCode::NotFound:
      return 404;
    case ErrorCode::Busy:
    case ErrorCode::Claimed:
      return 409;
    case ErrorCode::Timeout:
      return 504;
    case ErrorCode::Interrupted:
      return 503;
    default:
      return 500;
  }
}

nlohmann::json error_body(const std::string& code, const std::string& message) {
  return {{"ok", false}, {"error", {{"code", code}, {"message", message}}}};
}

HttpReply json_reply(const Result<nlohmann::json>& r) {
  HttpReply res;
  res.headers.emplace_back("Cache-Control", "no-store");
  if (!r) {
    res.status = http_status_of(r.error().code);
    res.body = error_body(std::string(to_string(r.error().code)), r.error().message).dump();
    return res;
  }
  res.body = nlohmann::json{{"ok", true}, {"result", *r}}.dump();
  return res;
}

HttpDispatch now(HttpReply r) {
  HttpDispatch d;
  d.now = std::move(r);
  return d;
}
HttpDispatch now(const Result<nlohmann::json>& r) { return now(json_reply(r)); }
HttpDispatch blocking(std::function<HttpReply()> fn) {
  HttpDispatch d;
  d.blocking = std::move(fn);
  return d;
}

// An integer from text: BadInput (never an exception) for anything else, an overflow included.
Result<std::int64_t> parse_integer(const std::string& v, const std::string& what) {
  std::int64_t out = 0;
  const auto [end, ec] = std::from_chars(v.data(), v.data() + v.size(), out);
  if (ec == std::errc::result_out_of_range) return fail(ErrorCode::BadInput, what + " is out of range: '" + v + "'");
  if (ec != std::errc() || end != v.data() + v.size())
    return fail(ErrorCode::BadInput, what + " must be an integer, not '" + v + "'");
  return out;
}

Result<std::optional<std::int64_t>> int_param(const HttpRequest& req, const char* key) {
  const std::string v = req.param(key);
  if (v.empty()) return std::optional<std::int64_t>{};
  auto n = parse_integer(v, std::string("parameter '") + key + "'");
  if (!n) return std::unexpected(n.error());
  return std::optional<std::int64_t>{*n};
}

// An int-typed filter: out of int's range is refused, as the CLI refuses it (never wrapped to another value).
Result<std::optional<int>> small_int_param(const HttpRequest& req, const char* key) {
  auto v = int_param(req, key);
  if (!v) return std::unexpected(v.error());
  if (!*v) return std::optional<int>{};
  if (**v < INT_MIN || **v > INT_MAX)
    return fail(ErrorCode::BadInput, fmt::format("parameter '{}' is out of range: {} (at most {})", key, **v, INT_MAX));
  return std::optional<int>{static_cast<int>(**v)};
}

Result<std::optional<double>> double_param(const HttpRequest& req, const char* key) {
  const std::string v = req.param(key);
  if (v.empty()) return std::optional<double>{};
  double out = 0;
  const auto [end, ec] = std::from_chars(v.data(), v.data() + v.size(), out);
  if (ec != std::errc() || end != v.data() + v.size())
    return fail(ErrorCode::BadInput, std::string("parameter '") + key + "' must be a number, not '" + v + "'");
  return std::optional<double>{out};
}

std::optional<std::string> text_param(const HttpRequest& req, const char* key) {
  std::string v = req.param(key);
  if (v.empty()) return std::nullopt;
  return v;
}

// The `catalog pairs` filters from a query string (the same names as the CLI's options, without "--").
Result<PairFilter> pair_filter_of(const HttpRequest& req) {
  PairFilter f;
  f.degradation = text_param(req, "degradation");
  f.operator_name = text_param(req, "operator");
  f.camera = text_param(req, "camera");
  f.since = text_param(req, "since");
  f.until = text_param(req, "until");
  if (auto v = text_param(req, "verdict")) f.verdict = *v;
  if (auto v = text_param(req, "sort")) f.sort = *v;
  f.descending = req.has_param("desc") && req.param("desc") != "0" && req.param("desc") != "false";
  for (auto [key, dst] : {std::pair{"session", &f.session}, std::pair{"scene", &f.scene}}) {
    auto v = int_param(req, key);
    if (!v) return std::unexpected(v.error());
    *dst = *v;
  }
  for (auto [key, dst] : {std::pair{"min_shift", &f.min_shift_px}, std::pair{"max_shift", &f.max_shift_px},
                          std::pair{"min_confidence", &f.min_confidence}}) {
    auto v = double_param(req, key);
    if (!v) return std::unexpected(v.error());
    *dst = *v;
  }
  for (auto [key, dst] :
       {std::pair{"min_light_sources", &f.min_light_sources}, std::pair{"max_light_sources", &f.max_light_sources}}) {
    auto v = small_int_param(req, key);
    if (!v) return std::unexpected(v.error());
    if (*v) *dst = **v;
  }
  auto limit = small_int_param(req, "limit");
  if (!limit) return std::unexpected(limit.error());
  if (*limit) {
    if (**limit < 0) return fail(ErrorCode::BadInput, "parameter 'limit' must be 0 (all) or more");
    f.limit = **limit;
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

// "/api/catalog/pair/12" with prefix "/api/catalog/pair/" and suffix "": "12"; nullopt when the shape differs.
std::optional<std::string> id_in(const std::string& path, std::string_view prefix, std::string_view suffix) {
  if (path.size() <= prefix.size() + suffix.size() || path.compare(0, prefix.size(), prefix) != 0 ||
      path.compare(path.size() - suffix.size(), suffix.size(), suffix) != 0)
    return std::nullopt;
  std::string id = path.substr(prefix.size(), path.size() - prefix.size() - suffix.size());
  if (id.empty() || id.find_first_not_of("0123456789") != std::string::npos) return std::nullopt;
  return id;
}

bool is_asset_path(const std::string& path) {
  if (path == "/app.js" || path == "/app.css") return true;
  if (path.size() < 5 || path[0] != '/' || path.compare(path.size() - 3, 3, ".js") != 0) return false;
  const std::string name = path.substr(1, path.size() - 4);
  return !name.empty() && name.find_first_not_of("abcdefghijklmnopqrstuvwxyz_") == std::string::npos;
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
  std::filesystem::path
      token_file;  // where the token was written (options.token_file, unless someone else's file is there)
  std::vector<std::string> hosts;  // Host values the page answers to (empty: any, a wildcard bind)
  int port = 0;
  std::unique_ptr<HttpTransport> transport;
  EventHub hub;
  ThumbnailCache thumbs;
  std::atomic<bool> stopping{false};
  // Thumbnails of new shots are made here, off the engine's worker, once per shot.
  std::mutex thumb_mutex;
  std::condition_variable thumb_ready;
  std::deque<RowId> thumb_queue;
  std::thread thumb_thread;

  explicit Impl(const HttpOptions& o) : options(o), thumbs(o.root, o.catalog_url) {}

  std::string display_host() const {
    return options.host.find(':') != std::string::npos ? "[" + options.host + "]" : options.host;
  }

  // One request through the socket API's handler: answered at once (the engine's snapshot), or later by
  // the engine's worker; no HTTP thread waits for it.
  HttpDispatch call(const std::string& method, const nlohmann::json& params) {
    HttpDispatch d;
    d.later = [this, method, params](std::function<void(HttpReply)> answer) {
      auto shared = std::make_shared<std::function<void(HttpReply)>>(std::move(answer));
      bool subscribe = false;
      auto at_once =
          handler(method, params, subscribe, [shared](Result<nlohmann::json> r) { (*shared)(json_reply(r)); });
      if (at_once) (*shared)(json_reply(*at_once));
    };
    return d;
  }

  // The status from the snapshot, here and now (for the first event of a stream).
  nlohmann::json status_now() {
    bool subscribe = false;
    auto r = handler("status", nlohmann::json::object(), subscribe, [](Result<nlohmann::json>) {});
    return r && *r ? **r : nlohmann::json::object();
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

  std::optional<HttpReply> gate(const HttpRequest& req) const;
  HttpDispatch route(HttpRequest& req);
  HttpDispatch catalog_route(const HttpRequest& req);
};

std::optional<HttpReply> HttpServer::Impl::gate(const HttpRequest& req) const {
  RequestFacts f{req.method,           req.header("host"),
                 req.header("origin"), req.header("sec-fetch-site"),
                 req.header("cookie"), req.header("x-flarerig-token"),
                 req.param("token")};
  const AccessDecision d = check_access(f, token, hosts);
  if (d.status != 200) {
    HttpReply r;
    r.status = d.status;
    r.body = error_body(d.status == 401 ? "unauthorized" : "forbidden", d.message).dump();
    return r;
  }
  return std::nullopt;
}

HttpDispatch HttpServer::Impl::route(HttpRequest& req) {
  const std::string& path = req.path;
  const bool get = req.method == "GET" || req.method == "HEAD";
  // The gate let it through; a valid ?token= gets the cookie, and the page's address loses the token.
  const bool set_cookie =
      !req.param("token").empty() &&
      check_access({req.method, req.header("host"), req.header("origin"), req.header("sec-fetch-site"),
                    req.header("cookie"), req.header("x-flarerig-token"), req.param("token")},
                   token, hosts)
          .set_cookie;  // constant-time, as the gate
  if (set_cookie) {
    HttpReply cookie;
    cookie.headers.emplace_back("Set-Cookie",
                                std::string(kTokenCookie) + "=" + token + "; Path=/; HttpOnly; SameSite=Strict");
    if (path == "/") {
      cookie.status = 303;
      cookie.content_type.clear();
      cookie.headers.emplace_back("Location", "/");
      return now(std::move(cookie));
    }
  }
  auto with_cookie = [&](HttpDispatch d) {
    if (set_cookie && d.now)
      d.now->headers.emplace_back("Set-Cookie",
                                  std::string(kTokenCookie) + "=" + token + "; Path=/; HttpOnly; SameSite=Strict");
    return d;
  };
  if (get && path == "/") {
    // The page carries the token for its POSTs' header (the cookie is HttpOnly; another origin cannot
    // read this page, so the token does not leak through it).
    const WebAsset* a = find_web_asset("/index.html");
    HttpReply r;
    r.body = std::string(a->body);
    if (const auto at = r.body.find("{{TOKEN}}"); at != std::string::npos) r.body.replace(at, 9, token);
    r.content_type = std::string(a->content_type);
    r.headers.emplace_back("Cache-Control", "no-store");
    return with_cookie(now(std::move(r)));
  }
  if (get && is_asset_path(path)) {
    const WebAsset* a = find_web_asset(path);
    HttpReply r;
    if (!a) {
      r.status = 404;
      r.content_type.clear();
      return now(std::move(r));
    }
    r.body = std::string(a->body);
    r.content_type = std::string(a->content_type);
    return with_cookie(now(std::move(r)));
  }
  if (get && path == "/api/status") return call("status", nlohmann::json::object());
  if (get && path == "/api/ping") return call("ping", nlohmann::json::object());
  if (req.method == "POST" && path.rfind("/api/", 0) == 0 && path.size() > 5 &&
      path.find_first_not_of("abcdefghijklmnopqrstuvwxyz_", 5) == std::string::npos) {
    const std::string method = path.substr(5);
    nlohmann::json params = nlohmann::json::object();
    if (!req.body.empty()) {
      auto parsed = parse_request_params(req.body);  // the socket API's depth limit and errors
      if (!parsed) return now(std::unexpected(parsed.error()));
      params = std::move(*parsed);
    }
    if (method == "subscribe")
      return now(fail(ErrorCode::BadInput, "over HTTP, subscribe is GET /api/events (Server-Sent Events)"));
    return call(method, params);
  }
  if (get && path == "/api/events") {
    HttpDispatch d;
    d.stream = hub.open();  // before the status: no event between the two is lost
    nlohmann::json status_event = status_now();
    status_event["event"] = "status";
    d.stream_first = "retry: 1000\ndata: " + status_event.dump() + "\n\n";
    d.stream_head.headers.emplace_back("Cache-Control", "no-store");
    d.stream_closed = [this, stream = d.stream] { hub.release(stream); };
    return d;
  }
  if (get) {
    HttpDispatch d = catalog_route(req);
    if (d.now || d.blocking) return d;
  }
  HttpReply missing;
  missing.status = 404;
  missing.body = error_body("NotFound", "no such page: " + req.method + " " + path).dump();
  return now(std::move(missing));
}

// Reads of the catalogue and the images: on the transport's pool (they touch the disk or the server).
HttpDispatch HttpServer::Impl::catalog_route(const HttpRequest& req) {
  const std::string& path = req.path;
  auto with_catalog = [this](std::function<Result<nlohmann::json>(Catalog&)> fn) {
    return blocking([this, fn = std::move(fn)] {
      auto catalog = open_catalog_read_only({options.root, options.catalog_url});
      if (!catalog) return json_reply(std::unexpected(catalog.error()));
      return json_reply(fn(*catalog));
    });
  };
  auto table = [](Result<Table> t) -> Result<nlohmann::json> {
    if (!t) return std::unexpected(t.error());
    return table_to_json(*t);
  };
  auto id_of = [](const std::string& digits) { return parse_integer(digits, "the id"); };
  if (path == "/api/catalog/sessions") return with_catalog([=](Catalog& c) { return table(query_sessions(c)); });
  if (path == "/api/catalog/scenes") {
    auto session = int_param(req, "session");
    if (!session) return now(std::unexpected(session.error()));
    return with_catalog([=, s = *session](Catalog& c) { return table(query_scenes(c, s)); });
  }
  if (path == "/api/catalog/pairs") {
    auto filter = pair_filter_of(req);
    if (!filter) return now(std::unexpected(filter.error()));
    return with_catalog([=, f = *filter](Catalog& c) { return table(query_pairs(c, f)); });
  }
  if (path == "/api/catalog/calibrations") return with_catalog([](Catalog& c) { return list_calibrations(c); });
  using Shower = Result<nlohmann::json> (*)(Catalog&, RowId);
  for (auto [prefix, fn] :
       {std::pair<const char*, Shower>{"/api/catalog/pair/", [](Catalog&c, RowId id) { return show_pair(c, id); }},
        std::pair<const char*, Shower>{"/api/catalog/capture/",
                                       [](Catalog&c, RowId id) { return show_capture(c, id); }},
        std::pair<const char*, Shower>{"/api/catalog/calibration/",
                                       [](Catalog&c, RowId id) { return calibration_points(c, id); }}}) {
    if (auto digits = id_in(path, prefix, "")) {
      auto id = id_of(*digits);
      if (!id) return now(std::unexpected(id.error()));
      return with_catalog([fn, id = *id](Catalog& c) { return fn(c, id); });
    }
  }

  auto send_file = [](const Result<std::filesystem::path>& file, const char* type) {
    if (!file) return json_reply(std::unexpected(file.error()));
    auto body = read_file(*file);
    if (!body) return json_reply(fail(ErrorCode::Io, "cannot read " + file->string()));
    HttpReply r;
    r.headers.emplace_back("Cache-Control",
                           "private, max-age=3600");  // a capture never changes; its id is never reused
    r.body = std::move(*body);
    r.content_type = type;
    return r;
  };
  if (auto digits = id_in(path, "/img/capture/", ".jpg")) {
    auto id = id_of(*digits);
    if (!id) return now(std::unexpected(id.error()));
    return blocking([=, this, id = *id] { return send_file(thumbs.capture_thumbnail(id), "image/jpeg"); });
  }
  if (auto digits = id_in(path, "/img/pair/", "/check.jpg")) {
    auto id = id_of(*digits);
    if (!id) return now(std::unexpected(id.error()));
    return blocking([=, this, id = *id] { return send_file(thumbs.pair_check_image(id), "image/jpeg"); });
  }
  for (const char* kind : {"heatmap", "contact_sheet"}) {
    if (auto digits = id_in(path, "/img/calibration/", std::string("/") + kind + ".png")) {
      auto id = id_of(*digits);
      if (!id) return now(std::unexpected(id.error()));
      const auto file = options.root / fmt::format("calibrations/c{:04d}", *id) / (std::string(kind) + ".png");
      return blocking([=] {
        if (std::error_code ec; !std::filesystem::exists(file, ec))
          return json_reply(
              fail(ErrorCode::NotFound, "no " + file.filename().string() + " for this run (not analysed yet?)"));
        return send_file(file, "image/png");
      });
    }
  }
  if (path == "/report") {
    auto session = int_param(req, "session");
    if (!session) return now(std::unexpected(session.error()));
    if (!*session) return now(fail(ErrorCode::BadInput, "/report needs ?session=N"));
    return blocking([this, s = **session] {
      auto catalog = open_catalog_read_only({options.root, options.catalog_url});
      if (!catalog) return json_reply(std::unexpected(catalog.error()));
      auto html = session_report_html(*catalog, s, &thumbs);
      if (!html) return json_reply(std::unexpected(html.error()));
      HttpReply r;
      r.headers.emplace_back("Cache-Control", "no-store");
      r.body = std::move(*html);
      r.content_type = "text/html; charset=utf-8";
      return r;
    });
  }
  return {};
}

Result<std::unique_ptr<HttpServer>> HttpServer::start(const HttpOptions& options, JsonLineServer::Handler handler) {
  auto impl = std::make_unique<Impl>(options);
  impl->handler = std::move(handler);
  auto token = make_access_token();
  if (!token) return std::unexpected(token.error());
  impl->token = *token;
  HttpTransportOptions t;
  t.host = options.host;
  t.port = options.port;
  t.max_body = JsonLineServer::kMaxLine;  // the socket's line limit
  t.header_deadline = options.header_deadline;
  t.max_connections = options.max_connections;
  t.max_pending = options.max_pending;
  t.workers = std::max(1, options.threads);
  t.common_headers = {{"X-Content-Type-Options", "nosniff"},
                      {"Referrer-Policy", "no-referrer"},
                      {"X-Frame-Options", "SAMEORIGIN"},  // the page frames its own report
                      {"Content-Security-Policy",
                       "default-src 'self'; img-src 'self' data:; style-src 'self' 'unsafe-inline'; script-src 'self'; "
                       "frame-ancestors 'self'; form-action 'self'"}};
  Impl* raw = impl.get();
  auto transport = HttpTransport::start(
      t, [raw](const HttpRequest& req) { return raw->gate(req); }, [raw](HttpRequest& req) { return raw->route(req); });
  if (!transport)
    return fail(ErrorCode::Io,
                fmt::format("{} (in use, or not an address of this machine)", transport.error().message));
  impl->transport = std::move(*transport);
  impl->port = impl->transport->port();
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
  auto written = write_token_file(options.token_file, impl->token);
  if (!written) return std::unexpected(written.error());
  impl->token_file = *written;
  impl->thumb_thread = std::thread([raw] { raw->make_thumbnails(); });
  return std::unique_ptr<HttpServer>(new HttpServer(std::move(impl)));
}

HttpServer::HttpServer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
HttpServer::~HttpServer() { stop(); }

void HttpServer::publish(const nlohmann::json& event) {
  if (impl_->stopping) return;
  impl_->hub.publish(event.dump());
  impl_->transport->wake_streams();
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
  impl_->transport->stop();
  if (impl_->thumb_thread.joinable()) impl_->thumb_thread.join();
}

int HttpServer::port() const { return impl_->port; }
const std::filesystem::path& HttpServer::token_file() const { return impl_->token_file; }
const std::string& HttpServer::token() const { return impl_->token; }
std::string HttpServer::url() const {
  return fmt::format("http://{}:{}/?token={}", impl_->display_host(), impl_->port, impl_->token);
}

}  // namespace flarerig
