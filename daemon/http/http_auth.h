// Who may use the operator page: a random access token (printed with the URL, written 0600 to the
// runtime directory) on every request, a cookie after the first visit through `/?token=`, the token in
// a header on every state-changing POST, and nothing from another origin (Origin, Sec-Fetch-Site and
// Host are checked, so a page elsewhere — or a DNS name rebound to this address — cannot drive the rig).
#pragma once
#include <filesystem>
#include <string>
#include <vector>

#include "drivers/core/error.h"

namespace flarerig {

inline constexpr const char* kTokenCookie = "flarerig_token";
inline constexpr const char* kTokenHeader = "X-Flarerig-Token";

// 32 random bytes (OpenSSL's RAND_bytes) as 64 hex digits.
Result<std::string> make_access_token();
// Writes the token and a newline, mode 0600 from creation on (an old file of ours is replaced). Returns
// where it is: `path`, or — when someone else's file there cannot be replaced (a shared sticky
// directory) — a private file next to it, path + ".XXXXXX".
Result<std::filesystem::path> write_token_file(const std::filesystem::path& path, const std::string& token);

// What the checks need of a request (header values empty when absent).
struct RequestFacts {
  std::string method;  // GET | POST | ...
  std::string host;    // Host header
  std::string origin;  // Origin header
  std::string sec_fetch_site;
  std::string cookie;  // the whole Cookie header
  std::string header_token;
  std::string query_token;  // ?token=
};

struct AccessDecision {
  int status = 200;         // 200 allowed, 401 no or wrong token, 403 cross-origin
  std::string message;      // why not
  bool set_cookie = false;  // the request carried a valid ?token=: give it the cookie
};

// `hosts`: the Host values the page is served under ("127.0.0.1:8080", "localhost:8080"); empty: any
// (a wildcard bind). An Origin, when sent, must be "http://" + the request's Host: the page's own.
AccessDecision check_access(const RequestFacts& request, const std::string& token,
                            const std::vector<std::string>& hosts);

// The value of cookie `name` in a Cookie header, or "".
std::string cookie_value(const std::string& cookie_header, const std::string& name);

}  // namespace flarerig
