#include "daemon/catalog/pg/rig_reader.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <random>

#include <fmt/format.h>

#include "daemon/catalog/pg/pg_database.h"
#include "daemon/catalog/pg/rig_identity.h"
#include "daemon/catalog/pg/text_rows.h"

namespace flarerig {
namespace {

Result<pg::TextRows> rows(Database& db, std::string_view sql) { return pg::rows_of(db, sql); }

std::string random_hex(size_t bytes) {
  std::random_device rd;  // the kernel's getrandom
  static constexpr char kHex[] = "0123456789abcdef";
  std::string out;
  for (size_t i = 0; i < bytes; ++i) {
    const unsigned b = rd() & 0xff;
    out.push_back(kHex[b >> 4]);
    out.push_back(kHex[b & 15]);
  }
  return out;
}

// postgresql://[user[:password]@]host... with the user and password replaced.
std::string with_user(const std::string& url, const std::string& user, const std::string& password) {
  const size_t scheme = url.find("://");
  if (scheme == std::string::npos) return url;
  const size_t start = scheme + 3;
  const size_t end = url.find_first_of("/?", start);
  const std::string authority = url.substr(start, end == std::string::npos ? std::string::npos : end - start);
  const size_t at = authority.rfind('@');
  const std::string host = at == std::string::npos ? authority : authority.substr(at + 1);
  return url.substr(0, start) + user + ":" + password + "@" + host + (end == std::string::npos ? "" : url.substr(end));
}

}  // namespace

std::string reader_role_of(const std::string& rig_schema) { return "flarerig_read_" + rig_schema.substr(4); }

Result<RigReader> init_rig_reader(const CatalogLocation& where) {
  auto catalog = open_catalog(where);  // as the admin: the rig registered, its views current
  if (!catalog) return std::unexpected(catalog.error());
  auto uid = shared::rig_uid(*catalog);
  if (!uid) return std::unexpected(uid.error());
  std::string schema = "rig_";
  for (char c : *uid)
    if (c != '-') schema.push_back(c);
  RigReader r;
  r.role = reader_role_of(schema);
  const std::string password = random_hex(24);
  Database& db = catalog->db();
  auto exists = rows(db, fmt::format("SELECT 1 FROM pg_roles WHERE rolname = '{}'", r.role));
  if (!exists) return std::unexpected(exists.error());
  auto super = rows(db, "SELECT rolsuper::text FROM pg_roles WHERE rolname = current_user");
  if (!super) return std::unexpected(super.error());
  const bool admin_is_super = !super->empty() && ((*super)[0][0] == "true" || (*super)[0][0] == "1");
  // PostgreSQL lets any role write large objects (lo_from_bytea) and NOTIFY even in a read-only
  // transaction: those functions are taken from PUBLIC (flarerig uses neither), which needs a superuser.
  if (!admin_is_super)
    return fail(ErrorCode::BadInput,
                "catalog server init needs a superuser in FLARERIG_CATALOG (it takes the large-object writers and "
                "pg_notify from PUBLIC, which read-only transactions do not stop)");
  std::vector<std::string> ddl;
  ddl.push_back(
      "REVOKE EXECUTE ON FUNCTION lo_creat(integer), lo_create(oid), lo_from_bytea(oid, bytea), lo_import(text), "
      "lo_import(text, oid), lo_put(oid, bigint, bytea), lowrite(integer, bytea), lo_truncate(integer, integer), "
      "lo_truncate64(integer, bigint), lo_unlink(oid), pg_notify(text, text) FROM PUBLIC");
  if (exists->empty()) ddl.push_back(fmt::format("CREATE ROLE {} LOGIN", r.role));
  ddl.push_back(
      fmt::format("ALTER ROLE {} LOGIN NOSUPERUSER NOCREATEDB NOCREATEROLE NOINHERIT NOREPLICATION NOBYPASSRLS "
                  "CONNECTION LIMIT 4 PASSWORD '{}'",
                  r.role, password));
  for (const char* setting : {"default_transaction_read_only = on", "statement_timeout = '5s'",
                              "idle_in_transaction_session_timeout = '10s'", "work_mem = '16MB'"})
    ddl.push_back(fmt::format("ALTER ROLE {} SET {}", r.role, setting));
  ddl.push_back(fmt::format("ALTER ROLE {} SET temp_file_limit = '256MB'", r.role));
  ddl.push_back(fmt::format("ALTER ROLE {} SET search_path = {}", r.role, schema));
  ddl.push_back(fmt::format("REVOKE ALL ON ALL TABLES IN SCHEMA public FROM {}", r.role));
  ddl.push_back(fmt::format("GRANT USAGE ON SCHEMA {} TO {}", schema, r.role));
  ddl.push_back(fmt::format("GRANT SELECT ON ALL TABLES IN SCHEMA {} TO {}", schema, r.role));
  for (const auto& sql : ddl)
    if (auto s = db.exec(sql); !s) return fail(s.error().code, "catalog server init: " + s.error().message);

  r.url = with_user(where.url, r.role, password);
  r.url_file = where.root / kReaderUrlFile;
  const std::string tmp = r.url_file.string() + ".tmp";
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC | O_NOFOLLOW, 0600);
  if (fd < 0) return fail(ErrorCode::Io, "cannot write " + tmp + ": " + std::strerror(errno));
  const std::string line = r.url + "\n";
  const bool ok = ::fchmod(fd, 0600) == 0 &&
                  ::write(fd, line.data(), line.size()) == static_cast<ssize_t>(line.size()) && ::fsync(fd) == 0;
  ::close(fd);
  if (!ok || ::rename(tmp.c_str(), r.url_file.c_str()) != 0)
    return fail(ErrorCode::Io, "cannot write " + r.url_file.string());
  return r;
}

Result<std::string> rig_reader_url(const std::filesystem::path& root) {
  if (const char* u = std::getenv("FLARERIG_CATALOG_READER"); u && *u) return std::string(u);
  std::ifstream in(root / kReaderUrlFile);
  std::string url;
  if (in && std::getline(in, url) && !url.empty()) return url;
  return fail(ErrorCode::BadInput,
              fmt::format("`catalog sql` on PostgreSQL runs as the rig's read-only role, and {} has none yet: "
                          "the lab's admin runs `flarerig catalog server init --root {}` once (with FLARERIG_CATALOG "
                          "naming a superuser), or set FLARERIG_CATALOG_READER",
                          root.string(), root.string()));
}

Result<Catalog> open_catalog_as_reader(const std::filesystem::path& root, const std::string& reader_url) {
  auto db = Database::open_postgres(reader_url, Database::Mode::ReadOnly);
  if (!db) return std::unexpected(db.error());
  auto who = rows(*db, "SELECT current_user::text, rolsuper::text FROM pg_roles WHERE rolname = current_user");
  if (!who) return std::unexpected(who.error());
  if (who->empty()) return fail(ErrorCode::BadInput, "catalog sql: cannot tell which role it connected as");
  const std::string role = (*who)[0][0];
  if ((*who)[0][1] == "true" || (*who)[0][1] == "1")
    return fail(ErrorCode::BadInput,
                fmt::format("catalog sql refuses to run as {}, a superuser: it connects as the rig's read-only role "
                            "(flarerig catalog server init)",
                            role));
  auto owns = rows(
      *db,
      "SELECT count(*) FROM pg_tables WHERE schemaname = 'public' AND pg_has_role(current_user, tableowner, 'USAGE')");
  if (!owns) return std::unexpected(owns.error());
  if (!owns->empty() && (*owns)[0][0] != "0")
    return fail(ErrorCode::BadInput,
                fmt::format("catalog sql refuses to run as {}, which owns the shared catalogue's tables: it connects "
                            "as the rig's read-only role (flarerig catalog server init)",
                            role));
  const std::string prefix = "flarerig_read_";
  if (role.rfind(prefix, 0) != 0)
    return fail(ErrorCode::BadInput,
                fmt::format("catalog sql runs as a rig's read-only role (flarerig_read_<uid>), not as {}", role));
  const std::string schema = "rig_" + role.substr(prefix.size());
  if (auto s = pg::enter_rig_schema(*db, schema, false, std::nullopt); !s) return std::unexpected(s.error());
  return Catalog::adopt(std::move(*db), root);
}

}  // namespace flarerig
