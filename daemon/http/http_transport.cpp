#include "daemon/http/http_transport.h"

#include <fcntl.h>
#include <netdb.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <charconv>
#include <condition_variable>
#include <cstring>
#include <deque>
#include <list>
#include <mutex>
#include <set>
#include <thread>

#include <fmt/format.h>
#include <microhttpd.h>

namespace flarerig {

std::string HttpRequest::header(const std::string& lower_name) const {
  auto it = headers.find(lower_name);
  return it == headers.end() ? std::string() : it->second;
}

std::string HttpRequest::param(const std::string& key) const {
  auto it = params.find(key);
  return it == params.end() ? std::string() : it->second;
}

namespace {

using Clock = std::chrono::steady_clock;

std::int64_t now_ms() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(Clock::now().time_since_epoch()).count();
}

// A connection from accept to close. Until its first request's headers are complete it is "pending": it
// holds a dup of the socket, so the reaper can shut it down from its own thread without racing the
// event thread's close (the dup keeps the number from being reused).
struct ConnectionEntry {
  int dup_fd = -1;
  Clock::time_point accepted;
  bool pending = true;
  std::list<ConnectionEntry*>::iterator at;
};

struct RequestState {
  MHD_Connection* connection = nullptr;
  HttpRequest request;
  bool dispatched = false;
  bool body_too_large = false;
  // Guarded by Core::suspend_mutex:
  bool answered = false;
  bool suspended = false;
  std::optional<HttpReply> answer;
};

struct StreamState {
  HttpTransport::Core* core = nullptr;
  MHD_Connection* connection = nullptr;
  std::shared_ptr<EventHub::Stream> stream;
  std::function<void()> closed;
  std::string out;
  size_t sent = 0;
  std::atomic<std::int64_t> last_write_ms{0};
  bool suspended = false;  // guarded by Core::suspend_mutex
};

int make_listener(const std::string& host, int port, std::string& why) {
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_STREAM;
  hints.ai_flags = AI_PASSIVE | AI_NUMERICSERV;
  addrinfo* found = nullptr;
  const std::string service = std::to_string(port);
  if (int rc = ::getaddrinfo(host.c_str(), service.c_str(), &hints, &found); rc != 0) {
    why = ::gai_strerror(rc);
    return -1;
  }
  int fd = -1;
  for (addrinfo* a = found; a; a = a->ai_next) {
    fd = ::socket(a->ai_family, a->ai_socktype | SOCK_CLOEXEC | SOCK_NONBLOCK, a->ai_protocol);
    if (fd < 0) continue;
    // SO_REUSEADDR only lets a restart bind over connections in TIME_WAIT; on Linux it never lets two
    // sockets listen on one address. SO_REUSEPORT (which would) is never set.
    const int one = 1;
    ::setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
    if (::bind(fd, a->ai_addr, a->ai_addrlen) == 0 && ::listen(fd, SOMAXCONN) == 0) break;
    why = std::strerror(errno);
    ::close(fd);
    fd = -1;
  }
  ::freeaddrinfo(found);
  return fd;
}

}  // namespace

struct HttpTransport::Core {
  std::weak_ptr<Core> self;  // for answers that may come after the transport is gone
  HttpTransportOptions options;
  Gate gate;
  Router router;
  MHD_Daemon* daemon = nullptr;
  int port = 0;

  std::mutex connection_mutex;
  std::list<ConnectionEntry*> pending;  // in accept order: the oldest first

  std::mutex suspend_mutex;
  bool stopping = false;
  std::set<RequestState*> waiting;
  std::set<StreamState*> idle_streams;

  std::mutex job_mutex;
  std::condition_variable job_ready;
  std::deque<std::function<void()>> jobs;
  bool jobs_stopping = false;
  std::vector<std::thread> workers;

  std::mutex reaper_mutex;
  std::condition_variable reaper_wake;
  bool reaper_stopping = false;
  std::thread reaper;

  HttpReply finish(HttpReply r) const {
    for (const auto& h : options.common_headers) r.headers.push_back(h);
    return r;
  }

  static MHD_Result queue(MHD_Connection* c, const HttpReply& r) {
    MHD_Response* resp =
        MHD_create_response_from_buffer(r.body.size(), const_cast<char*>(r.body.data()), MHD_RESPMEM_MUST_COPY);
    if (!resp) return MHD_NO;
    if (!r.content_type.empty()) MHD_add_response_header(resp, "Content-Type", r.content_type.c_str());
    for (const auto& [k, v] : r.headers) MHD_add_response_header(resp, k.c_str(), v.c_str());
    if (r.close) MHD_add_response_header(resp, "Connection", "close");
    const MHD_Result ok = MHD_queue_response(c, static_cast<unsigned>(r.status), resp);
    MHD_destroy_response(resp);
    return ok;
  }

  HttpReply refusal(int status, const std::string& code, const std::string& message) const {
    HttpReply r;
    r.status = status;
    r.body = fmt::format(R"({{"ok":false,"error":{{"code":"{}","message":"{}"}}}})", code, message);
    r.close = true;
    return finish(std::move(r));
  }

  // Any thread, once per request: the reply, and the connection resumed if it waits for it.
  void answer(const std::shared_ptr<RequestState>& s, HttpReply reply) {
    std::lock_guard lock(suspend_mutex);
    if (s->answered) return;
    s->answered = true;
    s->answer = finish(std::move(reply));
    if (s->suspended) {
      s->suspended = false;
      waiting.erase(s.get());
      MHD_resume_connection(s->connection);
    }
  }

  // On the event thread after handing the request on: the reply if it is there, else suspended.
  MHD_Result wait_or_reply(const std::shared_ptr<RequestState>& s) {
    std::unique_lock lock(suspend_mutex);
    if (s->answered) {
      HttpReply r = std::move(*s->answer);
      lock.unlock();
      return queue(s->connection, r);
    }
    if (stopping) {
      s->answered = true;
      lock.unlock();
      return queue(
          s->connection,
          refusal(503, "Interrupted",
                  "the daemon is shutting down; the request may not have been carried out (check the status)"));
    }
    s->suspended = true;
    waiting.insert(s.get());
    MHD_suspend_connection(s->connection);
    return MHD_YES;
  }

  bool submit(std::function<void()> job) {
    std::lock_guard lock(job_mutex);
    if (jobs_stopping || jobs.size() >= options.max_queued_jobs) return false;
    jobs.push_back(std::move(job));
    job_ready.notify_one();
    return true;
  }

  void work() {
    for (;;) {
      std::function<void()> job;
      {
        std::unique_lock lock(job_mutex);
        job_ready.wait(lock, [&] { return jobs_stopping || !jobs.empty(); });
        if (jobs_stopping) return;
        job = std::move(jobs.front());
        jobs.pop_front();
      }
      job();
    }
  }

  void headers_done(MHD_Connection* c) {
    const MHD_ConnectionInfo* info = MHD_get_connection_info(c, MHD_CONNECTION_INFO_SOCKET_CONTEXT);
    auto* e = info ? static_cast<ConnectionEntry*>(info->socket_context) : nullptr;
    if (!e) return;
    std::lock_guard lock(connection_mutex);
    if (!e->pending) return;
    e->pending = false;
    pending.erase(e->at);
    ::close(e->dup_fd);
    e->dup_fd = -1;
  }

  // Called with connection_mutex held: cuts a connection that is still without its headers.
  void cut(ConnectionEntry* e) {
    e->pending = false;
    pending.erase(e->at);
    if (e->dup_fd >= 0) ::shutdown(e->dup_fd, SHUT_RDWR);  // the event thread sees the end and closes it
  }

  // Too many without headers: the oldest goes (it had the longest to send them), never the newcomer — but
  // only once it had a moment to send them: a burst of real clients is accepted before any of their
  // requests is read, and must not cut itself. Called with connection_mutex held.
  void trim_pending(Clock::time_point now) {
    while (pending.size() > options.max_pending && now - pending.front()->accepted >= options.pending_grace)
      cut(pending.front());
  }

  void reap() {
    auto last_beat_check = Clock::now();
    std::unique_lock lock(reaper_mutex);
    while (!reaper_stopping) {
      reaper_wake.wait_for(lock, std::chrono::milliseconds(100));
      const auto now = Clock::now();
      {
        std::lock_guard cl(connection_mutex);
        while (!pending.empty() && now - pending.front()->accepted >= options.header_deadline) cut(pending.front());
        trim_pending(now);
      }
      if (now - last_beat_check >= std::chrono::milliseconds(500)) {
        last_beat_check = now;
        const std::int64_t due = now_ms() - options.heartbeat.count();
        std::lock_guard sl(suspend_mutex);
        for (auto it = idle_streams.begin(); it != idle_streams.end();) {
          if ((*it)->last_write_ms <= due) {
            (*it)->suspended = false;
            MHD_resume_connection((*it)->connection);
            it = idle_streams.erase(it);
          } else {
            ++it;
          }
        }
      }
    }
  }

  void wake_streams() {
    std::lock_guard lock(suspend_mutex);
    for (StreamState* s : idle_streams) {
      s->suspended = false;
      MHD_resume_connection(s->connection);
    }
    idle_streams.clear();
  }

  static ssize_t read_stream(void* cls, uint64_t, char* buf, size_t max) {
    auto* s = static_cast<StreamState*>(cls);
    Core* core = s->core;
    if (s->sent >= s->out.size()) {
      s->out.clear();
      s->sent = 0;
      while (s->out.size() < 64 * 1024) {
        auto line = s->stream->next(std::chrono::milliseconds(0));
        if (!line) break;
        s->out += "data: " + *line + "\n\n";
      }
      if (s->out.empty()) {
        if (s->stream->closed()) return MHD_CONTENT_READER_END_OF_STREAM;
        if (s->last_write_ms <= now_ms() - core->options.heartbeat.count()) {
          s->out = ": keep-alive\n\n";
        } else {
          std::lock_guard lock(core->suspend_mutex);
          if (core->stopping) return MHD_CONTENT_READER_END_OF_STREAM;
          if (s->stream->ready()) return 0;  // published since the look above: called again at once
          s->suspended = true;
          core->idle_streams.insert(s);
          MHD_suspend_connection(s->connection);  // resumed by wake_streams() or the heartbeat
          return 0;
        }
      }
    }
    const size_t n = std::min(max, s->out.size() - s->sent);
    std::memcpy(buf, s->out.data() + s->sent, n);
    s->sent += n;
    s->last_write_ms = now_ms();
    return static_cast<ssize_t>(n);
  }

  static void free_stream(void* cls) {
    auto* s = static_cast<StreamState*>(cls);
    {
      std::lock_guard lock(s->core->suspend_mutex);
      s->core->idle_streams.erase(s);
    }
    if (s->closed) s->closed();
    delete s;
  }

  MHD_Result start_stream(MHD_Connection* c, HttpDispatch& d) {
    auto* s = new StreamState;
    s->core = this;
    s->connection = c;
    s->stream = d.stream;
    s->out = std::move(d.stream_first);
    s->closed = std::move(d.stream_closed);
    s->last_write_ms = now_ms();
    MHD_Response* resp =
        MHD_create_response_from_callback(MHD_SIZE_UNKNOWN, 16 * 1024, &Core::read_stream, s, &Core::free_stream);
    if (!resp) {
      free_stream(s);
      return MHD_NO;
    }
    HttpReply head = finish(std::move(d.stream_head));
    MHD_add_response_header(resp, "Content-Type", "text/event-stream");
    for (const auto& [k, v] : head.headers) MHD_add_response_header(resp, k.c_str(), v.c_str());
    const MHD_Result ok = MHD_queue_response(c, static_cast<unsigned>(head.status), resp);
    MHD_destroy_response(resp);
    return ok;
  }

  MHD_Result dispatch(MHD_Connection* c, const std::shared_ptr<RequestState>& s) {
    HttpDispatch d = router(s->request);
    if (d.now) return queue(c, finish(std::move(*d.now)));
    if (d.stream) return start_stream(c, d);
    if (d.blocking) {
      auto job = [this, s, fn = std::move(d.blocking)] { answer(s, fn()); };
      if (!submit(std::move(job))) return queue(c, refusal(503, "Busy", "the daemon is busy; try again"));
      return wait_or_reply(s);
    }
    if (d.later) {
      d.later([weak = self, s](HttpReply r) {
        if (auto core = weak.lock()) core->answer(s, std::move(r));
      });
      return wait_or_reply(s);
    }
    return queue(c, refusal(500, "Io", "no reply"));
  }

  static MHD_Result collect(void* cls, MHD_ValueKind, const char* key, const char* value) {
    auto* into = static_cast<std::map<std::string, std::string>*>(cls);
    into->emplace(key ? key : "", value ? value : "");
    return MHD_YES;
  }

  static MHD_Result on_request(void* cls, MHD_Connection* c, const char* url, const char* method, const char*,
                               const char* upload, size_t* upload_size, void** request_context) {
    Core* core = static_cast<Core*>(cls);
    auto* holder = static_cast<std::shared_ptr<RequestState>*>(*request_context);
    if (!holder) {  // the headers are complete
      core->headers_done(c);
      holder = new std::shared_ptr<RequestState>(std::make_shared<RequestState>());
      *request_context = holder;
      RequestState& s = **holder;
      s.connection = c;
      s.request.method = method;
      s.request.path = url;
      std::map<std::string, std::string> headers;
      MHD_get_connection_values(c, MHD_HEADER_KIND, &Core::collect, &headers);
      for (auto& [k, v] : headers) {
        std::string lower = k;
        std::transform(lower.begin(), lower.end(), lower.begin(),
                       [](unsigned char ch) { return static_cast<char>(std::tolower(ch)); });
        s.request.headers.emplace(std::move(lower), std::move(v));
      }
      MHD_get_connection_values(c, MHD_GET_ARGUMENT_KIND, &Core::collect, &s.request.params);
      if (auto refused = core->gate(s.request)) {
        refused->close = true;
        s.dispatched = true;
        return queue(c, core->finish(std::move(*refused)));
      }
      const std::string length = s.request.header("content-length");
      if (!length.empty()) {
        std::uint64_t n = 0;
        const auto [end, ec] = std::from_chars(length.data(), length.data() + length.size(), n);
        if (ec != std::errc() || end != length.data() + length.size() || n > core->options.max_body) {
          s.dispatched = true;
          return queue(c,
                       core->refusal(413, "BadInput",
                                     fmt::format("the request body is larger than {} bytes", core->options.max_body)));
        }
      }
      return MHD_YES;
    }
    const std::shared_ptr<RequestState> s = *holder;
    if (*upload_size != 0) {  // a piece of the body, whatever its transfer encoding
      if (s->body_too_large || s->request.body.size() + *upload_size > core->options.max_body) {
        s->body_too_large = true;
        return MHD_NO;  // a chunked body past the limit: the connection is closed, nothing more is read
      }
      s->request.body.append(upload, *upload_size);
      *upload_size = 0;
      return MHD_YES;
    }
    if (s->dispatched) {  // resumed: the reply is there
      std::unique_lock lock(core->suspend_mutex);
      if (!s->answer) return MHD_NO;
      HttpReply r = std::move(*s->answer);
      s->answer.reset();
      lock.unlock();
      return queue(c, r);
    }
    s->dispatched = true;
    return core->dispatch(c, s);
  }

  static void on_completed(void*, MHD_Connection*, void** request_context, MHD_RequestTerminationCode) {
    delete static_cast<std::shared_ptr<RequestState>*>(*request_context);
    *request_context = nullptr;
  }

  static void on_connection(void* cls, MHD_Connection* c, void** socket_context, MHD_ConnectionNotificationCode code) {
    Core* core = static_cast<Core*>(cls);
    if (code == MHD_CONNECTION_NOTIFY_STARTED) {
      auto* e = new ConnectionEntry;
      e->accepted = Clock::now();
      if (const MHD_ConnectionInfo* info = MHD_get_connection_info(c, MHD_CONNECTION_INFO_CONNECTION_FD))
        e->dup_fd = ::fcntl(info->connect_fd, F_DUPFD_CLOEXEC, 0);
      *socket_context = e;
      std::lock_guard lock(core->connection_mutex);
      e->at = core->pending.insert(core->pending.end(), e);
      core->trim_pending(e->accepted);
      return;
    }
    auto* e = static_cast<ConnectionEntry*>(*socket_context);
    if (!e) return;
    {
      std::lock_guard lock(core->connection_mutex);
      if (e->pending) core->pending.erase(e->at);
      e->pending = false;
    }
    if (e->dup_fd >= 0) ::close(e->dup_fd);
    delete e;
    *socket_context = nullptr;
  }
};

Result<std::unique_ptr<HttpTransport>> HttpTransport::start(const HttpTransportOptions& options, Gate gate,
                                                            Router router) {
  auto core = std::make_shared<Core>();
  core->self = core;
  core->options = options;
  core->gate = std::move(gate);
  core->router = std::move(router);
  std::string why;
  const int fd = make_listener(options.host, options.port, why);
  if (fd < 0) return fail(ErrorCode::Io, fmt::format("cannot listen on {}:{}: {}", options.host, options.port, why));
  sockaddr_storage addr{};
  socklen_t len = sizeof addr;
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len);
  core->port = ntohs(addr.ss_family == AF_INET6 ? reinterpret_cast<sockaddr_in6*>(&addr)->sin6_port
                                                : reinterpret_cast<sockaddr_in*>(&addr)->sin_port);
  // Each connection costs one fd (two while pending): stay well inside the process's limit.
  unsigned limit = options.max_connections;
  if (rlimit rl{}; ::getrlimit(RLIMIT_NOFILE, &rl) == 0 && rl.rlim_cur != RLIM_INFINITY) {
    const rlim_t room = rl.rlim_cur > 256 + 2 * options.max_pending ? rl.rlim_cur - 256 - options.max_pending : 16;
    limit = static_cast<unsigned>(std::min<rlim_t>(limit, room));
  }
  const unsigned flags = MHD_USE_INTERNAL_POLLING_THREAD | MHD_USE_EPOLL | MHD_ALLOW_SUSPEND_RESUME;
  core->daemon = MHD_start_daemon(
      flags, 0, nullptr, nullptr, &Core::on_request, core.get(), MHD_OPTION_LISTEN_SOCKET, fd,
      MHD_OPTION_CONNECTION_LIMIT, limit, MHD_OPTION_CONNECTION_TIMEOUT, options.idle_timeout_s,
      MHD_OPTION_CONNECTION_MEMORY_LIMIT, static_cast<size_t>(64 * 1024), MHD_OPTION_NOTIFY_COMPLETED,
      &Core::on_completed, core.get(), MHD_OPTION_NOTIFY_CONNECTION, &Core::on_connection, core.get(), MHD_OPTION_END);
  if (!core->daemon) {
    ::close(fd);
    return fail(ErrorCode::Io,
                fmt::format("cannot serve on {}:{} (libmicrohttpd did not start)", options.host, core->port));
  }
  for (int i = 0; i < std::max(1, options.workers); ++i) core->workers.emplace_back([c = core.get()] { c->work(); });
  core->reaper = std::thread([c = core.get()] { c->reap(); });
  return std::unique_ptr<HttpTransport>(new HttpTransport(std::move(core)));
}

HttpTransport::HttpTransport(std::shared_ptr<Core> core) : core_(std::move(core)) {}
HttpTransport::~HttpTransport() { stop(); }

int HttpTransport::port() const { return core_->port; }

void HttpTransport::wake_streams() {
  if (core_) core_->wake_streams();
}

void HttpTransport::stop() {
  if (!core_ || !core_->daemon) return;
  Core& c = *core_;
  {
    std::lock_guard lock(c.suspend_mutex);
    c.stopping = true;
    for (RequestState* s : c.waiting) {  // what the engine has not answered yet gets its answer now
      s->answered = true;
      s->suspended = false;
      s->answer =
          c.refusal(503, "Interrupted",
                    "the daemon is shutting down; the request may not have been carried out (check the status)");
      MHD_resume_connection(s->connection);
    }
    c.waiting.clear();
    for (StreamState* s : c.idle_streams) {
      s->suspended = false;
      MHD_resume_connection(s->connection);
    }
    c.idle_streams.clear();
  }
  {
    std::lock_guard lock(c.reaper_mutex);
    c.reaper_stopping = true;
  }
  c.reaper_wake.notify_all();
  if (c.reaper.joinable()) c.reaper.join();
  MHD_stop_daemon(c.daemon);  // closes the listener and every connection, joins the event thread
  c.daemon = nullptr;
  {
    std::lock_guard lock(c.job_mutex);
    c.jobs_stopping = true;
    c.jobs.clear();
  }
  c.job_ready.notify_all();
  for (auto& t : c.workers)
    if (t.joinable()) t.join();
}

}  // namespace flarerig
