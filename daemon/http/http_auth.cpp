#include "daemon/http/http_auth.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

#include <openssl/crypto.h>
#include <openssl/rand.h>

namespace flarerig {
namespace {

bool same_token(const std::string& given, const std::string& token) {
  return !given.empty() && given.size() == token.size() && CRYPTO_memcmp(given.data(), token.data(), token.size()) == 0;
}

}  // namespace

Result<std::string> make_access_token() {
  unsigned char bytes[32];
  if (RAND_bytes(bytes, sizeof bytes) != 1)
    return fail(ErrorCode::Internal, "cannot draw random bytes for the access token (OpenSSL RAND_bytes)");
  static constexpr char kHex[] = "0123456789abcdef";
  std::string out;
  for (unsigned char b : bytes) {
    out.push_back(kHex[b >> 4]);
    out.push_back(kHex[b & 15]);
  }
  return out;
}

Result<std::filesystem::path> write_token_file(const std::filesystem::path& path, const std::string& token) {
  // A private file of our own (mkstemp: 0600, O_EXCL, a name nobody can plant ahead), then renamed over
  // `path`. In a shared sticky directory someone else's file at `path` cannot be replaced: the token then
  // stays in the private file, whose name the caller reports (#30.7: it used to fail with "File exists").
  std::string tmp = path.string() + ".XXXXXX";
  const int fd = ::mkstemp(tmp.data());
  if (fd < 0)
    return fail(ErrorCode::Io, "cannot write the access token next to " + path.string() + ": " + std::strerror(errno));
  const std::string line = token + "\n";
  const bool ok = ::fchmod(fd, 0600) == 0 && ::write(fd, line.data(), line.size()) == static_cast<ssize_t>(line.size());
  const bool closed = ::close(fd) == 0;
  if (!ok || !closed) {
    ::unlink(tmp.c_str());
    return fail(ErrorCode::Io, "cannot write the access token to " + tmp);
  }
  if (::rename(tmp.c_str(), path.c_str()) == 0) return path;
  if (errno == EPERM || errno == EACCES || errno == EISDIR || errno == ENOTEMPTY) return std::filesystem::path(tmp);
  const std::string why = std::strerror(errno);
  ::unlink(tmp.c_str());
  return fail(ErrorCode::Io, "cannot write the access token to " + path.string() + ": " + why);
}

std::string cookie_value(const std::string& header, const std::string& name) {
  size_t at = 0;
  while (at < header.size()) {
    size_t end = header.find(';', at);
    if (end == std::string::npos) end = header.size();
    std::string part = header.substr(at, end - at);
    const size_t first = part.find_first_not_of(' ');
    part = first == std::string::npos ? "" : part.substr(first);
    if (part.size() > name.size() && part.compare(0, name.size(), name) == 0 && part[name.size()] == '=')
      return part.substr(name.size() + 1);
    at = end + 1;
  }
  return {};
}

AccessDecision check_access(const RequestFacts& r, const std::string& token, const std::vector<std::string>& hosts) {
  // Another site's page (Sec-Fetch-Site cross-site / same-site, or a foreign Origin) is refused before the
  // token is even looked at; a browser sends "none" for an address typed in, "same-origin" for the page.
  if (!r.sec_fetch_site.empty() && r.sec_fetch_site != "same-origin" && r.sec_fetch_site != "none")
    return {403, "cross-origin request refused (Sec-Fetch-Site: " + r.sec_fetch_site + ")", false};
  if (!hosts.empty() && std::find(hosts.begin(), hosts.end(), r.host) == hosts.end())
    return {403, "request for another host refused (Host: " + r.host + ")", false};
  if (!r.origin.empty() && r.origin != "http://" + r.host)
    return {403, "cross-origin request refused (Origin: " + r.origin + ")", false};
  if (r.method == "POST") {
    // A cookie alone never changes state: a form on another page could carry it.
    if (!same_token(r.header_token, token))
      return {401, std::string("a state-changing request needs the access token in the ") + kTokenHeader + " header",
              false};
    return {200, "", false};
  }
  if (same_token(r.query_token, token)) return {200, "", true};
  if (same_token(cookie_value(r.cookie, kTokenCookie), token) || same_token(r.header_token, token))
    return {200, "", false};
  return {401, "the access token is missing or wrong: open the URL flarerigd printed (it carries ?token=...)", false};
}

}  // namespace flarerig
