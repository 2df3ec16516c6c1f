// How the operator commands print the daemon's status, prompts, shots and events for a person.
#pragma once
#include <nlohmann/json.hpp>

namespace flarerig::cli {

// State, position in the plan and the pending prompt. `answer_hint` adds the "answer: flarerig confirm"
// line, for commands run one at a time (not for `session run`, which asks the question itself).
void print_status(const nlohmann::json& status, bool answer_hint = true);
// One shot's verdict line (GT, flare with its shift and verdict, closing GT).
void print_shot(const nlohmann::json& shot);
void print_summary(const nlohmann::json& summary);
// Any event line of `watch`.
void print_event(const nlohmann::json& event);

}  // namespace flarerig::cli
