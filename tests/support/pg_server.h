// A real PostgreSQL server for tests and benches (Debian's postgresql-15): initdb in a temporary
// directory, listening on a Unix socket in that directory only (no TCP), stopped and removed at the end.
// initdb refuses to run as root, so as root the server runs as `nobody`.
#pragma once
#include <filesystem>
#include <string>

#include "drivers/core/error.h"

namespace flarerig::test {

struct PgServerOptions {
  bool durable = false;  // fsync and synchronous commit as a production server has them (benches)
};

class PgServer {
 public:
  static constexpr const char* kBinDir = "/usr/lib/postgresql/15/bin";
  static Result<PgServer> start(PgServerOptions options = {});
  PgServer(PgServer&& other) noexcept;
  PgServer& operator=(PgServer&&) = delete;
  PgServer(const PgServer&) = delete;
  ~PgServer();

  // postgresql://flarerig@/DATABASE?host=SOCKET_DIR
  std::string url(const std::string& database = "postgres") const;
  // CREATE DATABASE name; its url.
  Result<std::string> create_database(const std::string& name);

  // The server as a crash leaves it: every process gone at once, no checkpoint (pg_ctl -m immediate).
  Status crash();
  // Starts again on the same data directory (crash recovery included).
  Status restart();
  Status stop();

 private:
  PgServer(std::filesystem::path dir, PgServerOptions o) : dir_(std::move(dir)), options_(o) {}
  Status pg_ctl(const std::string& args);
  std::filesystem::path dir_;
  PgServerOptions options_;
  bool running_ = false;
};

}  // namespace flarerig::test
