#include "daemon/api/request_line.h"

namespace flarerig {
namespace {

std::unexpected<ApiRequestError> bad(const nlohmann::json& id, std::string message) {
  return std::unexpected(ApiRequestError{id, Error{ErrorCode::BadInput, std::move(message)}});
}

Status check_string(const nlohmann::json& p, const char* key, bool required) {
  if (!p.contains(key)) {
    if (required) return fail(ErrorCode::BadInput, std::string("missing parameter '") + key + "'");
    return {};
  }
  if (!p[key].is_string()) return fail(ErrorCode::BadInput, std::string("parameter '") + key + "' must be a string");
  return {};
}

// Reads a line with nlohmann's SAX parser and stops at the first level past kMaxRequestDepth (or at the
// first syntax error): nothing is built, so any depth is safe here.
class DepthCheck final : public nlohmann::json_sax<nlohmann::json> {
 public:
  bool too_deep = false;
  bool null() override { return true; }
  bool boolean(bool) override { return true; }
  bool number_integer(number_integer_t) override { return true; }
  bool number_unsigned(number_unsigned_t) override { return true; }
  bool number_float(number_float_t, const string_t&) override { return true; }
  bool string(string_t&) override { return true; }
  bool binary(binary_t&) override { return true; }
  bool start_object(std::size_t) override { return enter(); }
  bool key(string_t&) override { return true; }
  bool end_object() override { return --depth_, true; }
  bool start_array(std::size_t) override { return enter(); }
  bool end_array() override { return --depth_, true; }
  bool parse_error(std::size_t, const std::string&, const nlohmann::detail::exception&) override { return false; }

 private:
  bool enter() {
    too_deep = ++depth_ > kMaxRequestDepth;
    return !too_deep;
  }
  int depth_ = 0;
};

}  // namespace

std::expected<ApiRequest, ApiRequestError> parse_request_line(std::string_view line) {
  DepthCheck depth;
  (void)nlohmann::json::sax_parse(line, &depth);
  if (depth.too_deep)
    return bad(nullptr, "a request nested deeper than " + std::to_string(kMaxRequestDepth) + " levels");
  nlohmann::json req = nlohmann::json::parse(line, nullptr, false);
  if (req.is_discarded()) return bad(nullptr, "invalid JSON");
  if (!req.is_object()) return bad(nullptr, "a request is a JSON object");
  ApiRequest r;
  if (auto it = req.find("id"); it != req.end()) r.id = std::move(*it);
  const auto method = req.find("method");
  if (method == req.end() || !method->is_string()) return bad(r.id, "the request needs a string 'method'");
  r.method = method->get<std::string>();
  if (auto params = req.find("params"); params != req.end()) {
    if (!params->is_object()) return bad(r.id, "'params' must be an object");
    r.params = std::move(*params);
  }
  return r;
}

Result<nlohmann::json> parse_request_params(std::string_view body) {
  DepthCheck depth;
  (void)nlohmann::json::sax_parse(body, &depth);
  if (depth.too_deep)
    return fail(ErrorCode::BadInput, "a request nested deeper than " + std::to_string(kMaxRequestDepth) + " levels");
  nlohmann::json params = nlohmann::json::parse(body, nullptr, false);
  if (params.is_discarded()) return fail(ErrorCode::BadInput, "invalid JSON");
  if (!params.is_object()) return fail(ErrorCode::BadInput, "'params' must be an object");
  return params;
}

Status check_request_params(const std::string& method, const nlohmann::json& p, const KindRequestChecks& kinds) {
  if (method == "ping" || method == "status" || method == "subscribe" || method == "resume") return {};
  if (method == "pause") {
    if (p.contains("immediate") && !p["immediate"].is_boolean())
      return fail(ErrorCode::BadInput, "parameter 'immediate' must be true or false");
    return {};
  }
  if (method == "abort") return check_string(p, "reason", false);
  for (const auto& [name, check] : kinds)
    if (name == method) return check ? check(p) : Status{};
  std::string known = "status";
  for (const auto& k : kinds) known += ", " + k.first;
  return fail(ErrorCode::BadInput,
              "unknown method '" + method + "' (" + known + ", pause, resume, abort, subscribe, ping)");
}

nlohmann::json error_reply(const nlohmann::json& id, const std::string& code, const std::string& message) {
  return {{"id", id}, {"ok", false}, {"error", {{"code", code}, {"message", message}}}};
}

nlohmann::json reply_to(const nlohmann::json& id, const Result<nlohmann::json>& r) {
  if (!r) return error_reply(id, std::string(to_string(r.error().code)), r.error().message);
  return {{"id", id}, {"ok", true}, {"result", *r}};
}

}  // namespace flarerig
