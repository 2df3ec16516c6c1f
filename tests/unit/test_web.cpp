// The operator page's server side: access checks, the event fan-out, the thumbnail cache (outside what
// verify and reconcile look at), the session report, and the HTTP server end to end on a free port.
#include <sys/resource.h>
#include <sys/stat.h>

#include <atomic>
#include <csignal>
#include <chrono>
#include <fstream>
#include <thread>

#include <sys/wait.h>

#include <gtest/gtest.h>
#include <httplib.h>
#include <opencv2/imgcodecs.hpp>

#include "daemon/catalog/dataset_files.h"
#include "daemon/catalog/queries.h"
#include "daemon/catalog/verify.h"
#include "daemon/http/event_hub.h"
#include "daemon/http/http_auth.h"
#include "daemon/http/http_server.h"
#include "daemon/http/report_html.h"
#include "daemon/http/thumbnails.h"
#include "tests/unit/sim_dataset.h"

namespace flarerig {
namespace {

const std::vector<std::string> kHosts{"127.0.0.1:8080", "localhost:8080"};

RequestFacts get(std::string cookie = "", std::string query = "") {
  RequestFacts r;
  r.method = "GET";
  r.host = "127.0.0.1:8080";
  r.cookie = std::move(cookie);
  r.query_token = std::move(query);
  return r;
}

TEST(WebAccess, TokenIsRandomHex) {
  auto a = make_access_token(), b = make_access_token();
  ASSERT_TRUE(a && b);
  EXPECT_EQ(a->size(), 64u);
  EXPECT_EQ(a->find_first_not_of("0123456789abcdef"), std::string::npos);
  EXPECT_NE(*a, *b);
}

TEST(WebAccess, GetNeedsTheTokenOnceThenTheCookie) {
  const std::string t(64, 'a');
  EXPECT_EQ(check_access(get(), t, kHosts).status, 401);
  EXPECT_EQ(check_access(get("", std::string(64, 'b')), t, kHosts).status, 401);
  const auto first = check_access(get("", t), t, kHosts);
  EXPECT_EQ(first.status, 200);
  EXPECT_TRUE(first.set_cookie);
  const auto later = check_access(get("theme=dark; flarerig_token=" + t), t, kHosts);
  EXPECT_EQ(later.status, 200);
  EXPECT_FALSE(later.set_cookie);
  EXPECT_EQ(check_access(get("flarerig_token=" + t.substr(1)), t, kHosts).status, 401);
}

TEST(WebAccess, PostNeedsTheHeaderNotJustTheCookie) {
  const std::string t(64, 'c');
  RequestFacts r = get("flarerig_token=" + t);
  r.method = "POST";
  EXPECT_EQ(check_access(r, t, kHosts).status, 401);
  r.header_token = t;
  EXPECT_EQ(check_access(r, t, kHosts).status, 200);
}

TEST(WebAccess, CrossOriginAndForeignHostsAreRefused) {
  const std::string t(64, 'd');
  RequestFacts r = get();
  r.method = "POST";
  r.header_token = t;
  r.origin = "http://127.0.0.1:8080";
  EXPECT_EQ(check_access(r, t, kHosts).status, 200);
  r.origin = "http://evil.example";
  EXPECT_EQ(check_access(r, t, kHosts).status, 403);
  r.origin = "http://127.0.0.1:9999";  // another port of this machine is another origin
  EXPECT_EQ(check_access(r, t, kHosts).status, 403);
  r.origin.clear();
  r.sec_fetch_site = "same-site";
  EXPECT_EQ(check_access(r, t, kHosts).status, 403);
  r.sec_fetch_site = "same-origin";
  EXPECT_EQ(check_access(r, t, kHosts).status, 200);
  r.host = "rebound.example:8080";  // a DNS name rebound to 127.0.0.1
  EXPECT_EQ(check_access(r, t, kHosts).status, 403);
  EXPECT_EQ(check_access(r, t, {}).status, 200);  // a wildcard bind takes any Host (its Origin must still match)
}

TEST(WebAccess, TokenFileIsPrivate) {
  const auto dir = std::filesystem::temp_directory_path() / ("flarerig-token-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const auto file = dir / "t";
  { std::ofstream(file) << "old"; }
  std::filesystem::permissions(file, std::filesystem::perms::all);
  auto written = write_token_file(file, "abc");
  ASSERT_TRUE(written);
  EXPECT_EQ(*written, file);
  struct stat st {};
  ASSERT_EQ(::stat(file.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600u);
  std::ifstream in(file);
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "abc");
  std::filesystem::remove_all(dir);
}

TEST(WebEvents, EveryStreamGetsEveryEventAndALaggardIsClosed) {
  EventHub hub;
  auto a = hub.open(), b = hub.open();
  hub.publish("one");
  EXPECT_EQ(a->next(std::chrono::milliseconds(10)).value_or(""), "one");
  EXPECT_EQ(b->next(std::chrono::milliseconds(10)).value_or(""), "one");
  EXPECT_FALSE(a->next(std::chrono::milliseconds(5)));  // nothing more: a heartbeat is due
  EXPECT_FALSE(a->closed());
  for (size_t i = 0; i <= EventHub::kMaxQueued; ++i) hub.publish("x");
  EXPECT_TRUE(a->closed());
  hub.release(a);
  EXPECT_EQ(hub.streams(), 1u);
  std::thread closer([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    hub.close_all();
  });
  auto c = hub.open();
  EXPECT_FALSE(c->next(std::chrono::seconds(5)));  // woken by close_all, not the timeout
  EXPECT_TRUE(c->closed());
  closer.join();
  EXPECT_TRUE(hub.open()->closed());
}

class WebDataset : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = std::filesystem::temp_directory_path() / ("flarerig-web-" + std::to_string(::getpid()));
    std::filesystem::remove_all(root_);
    ASSERT_TRUE(make_sim_dataset(root_, "bump@5"));
  }
  void TearDown() override { std::filesystem::remove_all(root_); }
  std::filesystem::path root_;
};

TEST_F(WebDataset, ThumbnailsAreMadeOnceSmallAndOutsideVerify) {
  ThumbnailCache cache(root_);
  auto cat = Catalog::open_read_only(root_);
  ASSERT_TRUE(cat);
  auto captures = query_captures(*cat, std::nullopt, std::nullopt, 0);
  ASSERT_TRUE(captures);
  const auto rows = table_to_json(*captures);
  ASSERT_GE(rows.size(), 5u);
  for (const auto& row : rows) {
    auto t = cache.capture_thumbnail(row["capture_id"].get<RowId>());
    ASSERT_TRUE(t) << t.error().message;
    EXPECT_EQ(t->parent_path(), thumbnail_dir(root_));
    const cv::Mat img = cv::imread(t->string());
    ASSERT_FALSE(img.empty());
    EXPECT_LE(std::max(img.cols, img.rows), kThumbnailMaxSide);
    EXPECT_EQ(img.cols, 384);  // the sim frames are 384 px wide: no upscaling
  }
  const auto first = rows.front()["capture_id"].get<RowId>();
  const auto made = std::filesystem::last_write_time(*cache.capture_thumbnail(first));
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  EXPECT_EQ(std::filesystem::last_write_time(*cache.capture_thumbnail(first)), made);  // once per shot
  EXPECT_EQ(cache.capture_thumbnail(999999).error().code, ErrorCode::NotFound);

  PairFilter all;
  all.verdict = "all";
  auto pairs = query_pairs(*cat, all);
  ASSERT_TRUE(pairs);
  auto check = cache.pair_check_image(table_to_json(*pairs).front()["pair_id"].get<RowId>());
  ASSERT_TRUE(check) << check.error().message;
  EXPECT_FALSE(cv::imread(check->string()).empty());

  // The cache is not a capture folder: reconcile and verify never see it (no orphans, nothing quarantined).
  auto on_disk = capture_files_on_disk(root_);
  ASSERT_TRUE(on_disk);
  for (const auto& f : *on_disk) EXPECT_EQ(f.find(".cache"), std::string::npos) << f;
  EXPECT_EQ(on_disk->size(), rows.size());
  auto rw = Catalog::open(root_);
  ASSERT_TRUE(rw);
  auto report = verify_dataset(*rw, 1);
  ASSERT_TRUE(report);
  EXPECT_TRUE(report->ok()) << report->to_json().dump();
}

// #30.7: thumbnails on a full disk left 0-byte .tmp files in .cache/thumbs. A file-size limit of 100 bytes
// stands in for the full disk (the write fails with EFBIG as it would with ENOSPC).
TEST_F(WebDataset, AThumbnailThatCannotBeWrittenLeavesNoTmpFile) {
  ThumbnailCache cache(root_);
  auto cat = Catalog::open_read_only(root_);
  ASSERT_TRUE(cat);
  auto captures = query_captures(*cat, std::nullopt, std::nullopt, 0);
  ASSERT_TRUE(captures);
  const auto id = table_to_json(*captures).front()["capture_id"].get<RowId>();
  rlimit old{};
  ASSERT_EQ(::getrlimit(RLIMIT_FSIZE, &old), 0);
  auto* old_handler = std::signal(SIGXFSZ, SIG_IGN);
  rlimit tiny = old;
  tiny.rlim_cur = 100;
  ASSERT_EQ(::setrlimit(RLIMIT_FSIZE, &tiny), 0);
  auto t = cache.capture_thumbnail(id);
  ::setrlimit(RLIMIT_FSIZE, &old);
  std::signal(SIGXFSZ, old_handler);
  ASSERT_FALSE(t);
  EXPECT_EQ(t.error().code, ErrorCode::Io);
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(thumbnail_dir(root_), ec))
    EXPECT_NE(e.path().extension(), ".tmp") << e.path();
  EXPECT_TRUE(cache.capture_thumbnail(id)) << "made once there is room";
}

TEST_F(WebDataset, SessionReportCountsAndInlinesEveryPicture) {
  auto cat = Catalog::open_read_only(root_);
  ASSERT_TRUE(cat);
  ThumbnailCache cache(root_);
  auto html = session_report_html(*cat, 1, &cache);
  ASSERT_TRUE(html) << html.error().message;
  PairFilter all;
  all.verdict = "all";
  all.session = 1;
  const auto pairs = table_to_json(*query_pairs(*cat, all));
  int accepted = 0;
  for (const auto& p : pairs) accepted += p["verdict"] == "accepted";
  const int rejected = static_cast<int>(pairs.size()) - accepted;
  ASSERT_GT(rejected, 0);  // bump@5
  EXPECT_NE(html->find(std::to_string(accepted) + " accepted"), std::string::npos);
  EXPECT_NE(html->find(std::to_string(rejected) + " rejected"), std::string::npos);
  size_t uris = 0;
  for (size_t at = 0; (at = html->find("src='data:image/jpeg;base64,", at)) != std::string::npos; ++at) ++uris;
  EXPECT_EQ(uris, 2 * pairs.size());                   // GT and flare of every pair, inlined
  EXPECT_EQ(html->find("src='/"), std::string::npos);  // nothing to fetch: one file
  EXPECT_EQ(session_report_html(*cat, 42, &cache).error().code, ErrorCode::NotFound);
}

// #30.7: a flarerigd-http.token planted by another user in a shared (sticky) socket directory made --http
// fail with "File exists". Now the token goes to a private file next to it, and the planted one is left.
TEST(WebAccess, APlantedTokenFileDoesNotStopTheServer) {
  if (::geteuid() != 0) GTEST_SKIP() << "needs root to play two users";
  const auto dir = std::filesystem::temp_directory_path() / ("flarerig-shared-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  ::chmod(dir.c_str(), 01777);  // like /tmp
  const auto file = dir / "flarerigd-http.token";
  { std::ofstream(file) << "planted\n"; }  // root's file: another user to the child below
  const pid_t child = ::fork();
  if (child == 0) {
    if (::setgid(65534) != 0 || ::setuid(65534) != 0) ::_exit(3);
    auto w = write_token_file(file, "abc");
    if (!w) ::_exit(1);
    std::ifstream in(*w);
    std::string line;
    std::getline(in, line);
    struct stat st {};
    ::stat(w->c_str(), &st);
    ::_exit(*w != file && line == "abc" && (st.st_mode & 0777) == 0600 && st.st_uid == 65534 ? 0 : 2);
  }
  int status = 0;
  ::waitpid(child, &status, 0);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "child status " << status;
  std::ifstream planted(file);
  std::string line;
  std::getline(planted, line);
  EXPECT_EQ(line, "planted");
  std::filesystem::remove_all(dir);
}

// The server over a fake handler: the real one is exercised with the engine in tests/web/.
TEST(WebServer, ApiMirrorsTheHandlerAndStreamsEvents) {
  const auto dir = std::filesystem::temp_directory_path() / ("flarerig-http-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  std::vector<std::thread> later_threads;
  std::mutex m;
  HttpOptions o;
  o.port = 0;
  o.root = dir;
  o.token_file = dir / "token";
  auto server = HttpServer::start(o,
                                  [&](const std::string& method, const nlohmann::json& params, bool&,
                                      JsonLineServer::Respond later) -> std::optional<Result<nlohmann::json>> {
                                    if (method == "status") return nlohmann::json{{"state", "idle"}};
                                    if (method == "confirm" && params.contains("note") && !params["note"].is_string())
                                      return fail(ErrorCode::BadInput, "parameter 'note' must be a string");
                                    std::lock_guard lock(m);
                                    later_threads.emplace_back([later, method, params] {
                                      std::this_thread::sleep_for(std::chrono::milliseconds(30));
                                      later(nlohmann::json{{"did", method}, {"params", params}});
                                    });
                                    return std::nullopt;
                                  });
  ASSERT_TRUE(server) << server.error().message;
  const std::string token = (*server)->token();
  httplib::Client c("127.0.0.1", (*server)->port());
  EXPECT_EQ(c.Get("/api/status")->status, 401);
  const httplib::Headers auth{{kTokenHeader, token}};
  auto st = c.Get("/api/status", auth);
  ASSERT_TRUE(st);
  EXPECT_EQ(st->status, 200);
  EXPECT_EQ(nlohmann::json::parse(st->body)["result"]["state"], "idle");
  auto bad = c.Post("/api/confirm", auth, R"({"note": 5})", "application/json");
  EXPECT_EQ(bad->status, 400);
  EXPECT_EQ(nlohmann::json::parse(bad->body)["error"]["message"], "parameter 'note' must be a string");
  // A body nested 1000 deep is refused as the socket refuses such a line (before it becomes a value).
  auto deep = c.Post("/api/confirm", auth, R"({"note": )" + std::string(1000, '[') + std::string(1000, ']') + "}",
                     "application/json");
  ASSERT_TRUE(deep);
  EXPECT_EQ(deep->status, 400);
  EXPECT_NE(nlohmann::json::parse(deep->body)["error"]["message"].get<std::string>().find("nested deeper than"),
            std::string::npos);
  auto ok =
      c.Post("/api/pause", auth, R"({"immediate": true})", "application/json");  // answered later, from another thread
  ASSERT_TRUE(ok);
  EXPECT_EQ(ok->status, 200);
  const auto okj = nlohmann::json::parse(ok->body);
  EXPECT_EQ(okj["result"]["did"], "pause");
  EXPECT_EQ(okj["result"]["params"]["immediate"], true);
  auto page = c.Get("/?token=" + token);
  EXPECT_EQ(page->status, 303);
  EXPECT_NE(page->get_header_value("Set-Cookie").find("HttpOnly"), std::string::npos);
  auto html = c.Get("/", {{"Cookie", std::string(kTokenCookie) + "=" + token}});
  EXPECT_EQ(html->status, 200);
  EXPECT_NE(html->body.find(token), std::string::npos);  // for the POST header
  EXPECT_EQ(html->body.find("{{TOKEN}}"), std::string::npos);

  // Events: the status first, then what is published.
  std::atomic<bool> publishing{true};
  std::thread pub([&] {
    while (publishing) {
      (*server)->publish({{"event", "shot"}, {"n", 1}});
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  });
  std::string got;
  httplib::Client sse("127.0.0.1", (*server)->port());
  sse.Get("/api/events", auth, [&](const char* data, size_t n) {
    got.append(data, n);
    return got.find("\"event\":\"shot\"") == std::string::npos;  // stop once an event came
  });
  publishing = false;
  pub.join();
  EXPECT_NE(got.find("\"event\":\"status\""), std::string::npos) << got;
  EXPECT_LT(got.find("\"event\":\"status\""), got.find("\"event\":\"shot\"")) << got;
  (*server)->stop();
  for (auto& t : later_threads) t.join();
  std::filesystem::remove_all(dir);
}

// #30.4: two daemons bound one port (SO_REUSEPORT) and a valid token got 401 a third of the time. The
// second server on a port is refused; the first keeps its token.
TEST(WebServer, APortServesOneServerOnly) {
  const auto dir = std::filesystem::temp_directory_path() / ("flarerig-port-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  auto handler = [](const std::string&, const nlohmann::json&, bool&,
                    JsonLineServer::Respond) -> std::optional<Result<nlohmann::json>> {
    return nlohmann::json{{"state", "idle"}};
  };
  HttpOptions o;
  o.port = 0;
  o.root = dir;
  o.token_file = dir / "a.token";
  auto first = HttpServer::start(o, handler);
  ASSERT_TRUE(first) << first.error().message;
  o.port = (*first)->port();
  o.token_file = dir / "b.token";
  auto second = HttpServer::start(o, handler);
  ASSERT_FALSE(second);
  EXPECT_NE(second.error().message.find("in use"), std::string::npos) << second.error().message;
  httplib::Client c("127.0.0.1", (*first)->port());
  for (int i = 0; i < 10; ++i) {
    auto r = c.Get("/api/status", {{kTokenHeader, (*first)->token()}});
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 200);
  }
  (*first)->stop();
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace flarerig
