#include "tests/support/pg_server.h"

#include <cstdlib>
#include <pwd.h>
#include <unistd.h>

#include <fmt/format.h>

#include "daemon/catalog/pg/pg_native_query.h"

namespace flarerig::test {
namespace {

namespace fs = std::filesystem;

// As root: the command runs as nobody (setpriv from util-linux), which owns the server's directory.
std::string as_server_user(const std::string& cmd) {
  if (::geteuid() != 0) return cmd;
  return "setpriv --reuid=nobody --regid=nogroup --clear-groups -- " + cmd;
}

Status run(const std::string& cmd) {
  const int rc = std::system(cmd.c_str());
  if (rc != 0) return fail(ErrorCode::Internal, fmt::format("`{}` failed (status {})", cmd, rc));
  return {};
}

}  // namespace

Result<PgServer> PgServer::start(PgServerOptions options) {
  char tmpl[] = "/tmp/flarerig-pg-XXXXXX";
  if (!::mkdtemp(tmpl)) return fail(ErrorCode::Io, "mkdtemp failed");
  PgServer server(tmpl, options);
  if (::geteuid() == 0) {
    const passwd* nobody = ::getpwnam("nobody");
    if (!nobody) return fail(ErrorCode::NotFound, "running as root and there is no `nobody` user to run PostgreSQL as");
    if (::chown(tmpl, nobody->pw_uid, nobody->pw_gid) != 0)
      return fail(ErrorCode::Io, fmt::format("chown {} failed", tmpl));
  }
  if (auto s = run(as_server_user(
          fmt::format("{}/initdb -D {}/data -U flarerig --auth=trust -E UTF8 --no-sync >{}/initdb.log 2>&1", kBinDir,
                      server.dir_.string(), server.dir_.string())));
      !s)
    return std::unexpected(s.error());
  if (auto s = server.restart(); !s) return std::unexpected(s.error());
  return server;
}

PgServer::PgServer(PgServer&& other) noexcept
    : dir_(std::move(other.dir_)), options_(other.options_), running_(other.running_) {
  other.running_ = false;
  other.dir_.clear();
}

PgServer::~PgServer() {
  if (dir_.empty()) return;
  (void)stop();
  std::error_code ec;
  fs::remove_all(dir_, ec);
}

Status PgServer::pg_ctl(const std::string& args) {
  return run(as_server_user(fmt::format("{}/pg_ctl -D {}/data -l {}/server.log -w {} >/dev/null", kBinDir,
                                        dir_.string(), dir_.string(), args)));
}

std::string PgServer::url(const std::string& database) const {
  return fmt::format("postgresql://flarerig@/{}?host={}", database, dir_.string());
}

Status PgServer::restart() {
  // Without `durable`, no fsync (the tests do not survive a power cut, only a crash of the server, and the OS
  // keeps what was written); commits stay synchronous, so a committed row survives `crash()`.
  const std::string settings = options_.durable ? "" : " -c fsync=off -c full_page_writes=off";
  auto s =
      pg_ctl(fmt::format("-o \"-c listen_addresses='' -k {} -c max_connections=60{}\" start", dir_.string(), settings));
  if (s) running_ = true;
  return s;
}

Status PgServer::crash() {
  auto s = pg_ctl("-m immediate stop");
  running_ = false;
  return s;
}

Status PgServer::stop() {
  if (!running_) return {};
  running_ = false;
  return pg_ctl("-m fast stop");
}

Result<std::string> PgServer::create_database(const std::string& name) {
  auto c = pg::Connection::connect(url());
  if (!c) return fail(ErrorCode::Internal, "CREATE DATABASE: " + c.error().message);
  if (auto r = pg::run_native(**c, "CREATE DATABASE \"" + name + "\""); !r)
    return fail(ErrorCode::Internal, "CREATE DATABASE: " + r.error().message);
  return url(name);
}

}  // namespace flarerig::test
