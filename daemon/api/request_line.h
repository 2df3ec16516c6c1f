// One line a client sends -> the request it names, and a result -> the reply line: the socket API's wire
// format (JsonLineServer), kept apart from the socket so that the unit tests and a fuzz target
// (fuzz/request_line_fuzz.cpp) can drive it with any bytes.
//
//   request: {"id": any?, "method": string, "params": object?}
//   reply:   {"id": ..., "ok": true, "result": ...} | {"id": ..., "ok": false, "error": {"code", "message"}}
#pragma once
#include <expected>
#include <functional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "drivers/core/error.h"

namespace flarerig {

struct ApiRequest {
  nlohmann::json id;  // echoed in the reply; null when the request had none
  std::string method;
  nlohmann::json params = nlohmann::json::object();
};

// Why a line is not a request, with the id it carried (null when none could be read).
struct ApiRequestError {
  nlohmann::json id;
  Error error;
};

// Arrays and objects nested deeper than this are refused before the line becomes a json value: copying,
// comparing and writing one recurse once per level, and a 64 KiB line of "[" overflows the stack.
inline constexpr int kMaxRequestDepth = 64;

std::expected<ApiRequest, ApiRequestError> parse_request_line(std::string_view line);

// The params object of a request that arrives on its own (the body of an HTTP POST /api/METHOD): the same
// depth limit and the same errors as a line's "params".
Result<nlohmann::json> parse_request_params(std::string_view body);

// The session kinds' requests and their parameter checks, by method (the engine's kind registry).
using KindRequestChecks = std::vector<std::pair<std::string, std::function<Status(const nlohmann::json&)>>>;

// Whether `params` fit `method` (types of the known parameters): the engine's own methods here, a
// kind's by its check in `kinds`; an unknown method is BadInput with the list of methods. status, ping
// and subscribe take no parameters.
Status check_request_params(const std::string& method, const nlohmann::json& params,
                            const KindRequestChecks& kinds = {});

nlohmann::json error_reply(const nlohmann::json& id, const std::string& code, const std::string& message);
nlohmann::json reply_to(const nlohmann::json& id, const Result<nlohmann::json>& result);

}  // namespace flarerig
