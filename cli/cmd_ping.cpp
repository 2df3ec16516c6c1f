// flarerig ping: is flarerigd answering, and how fast? N round trips of `ping` (answered by the socket
// thread) and of `status` (the engine's state) on one connection, whatever the session is doing: a shot,
// a plate move, a suspension on a full disk, a catalogue held locked by another process.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <memory>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli/client.h"
#include "cli/commands.h"

namespace flarerig::cli {
namespace {

struct Latency {
  std::vector<double> ms;
  nlohmann::json json() const {
    auto s = ms;
    std::sort(s.begin(), s.end());
    return {{"round_trips", s.size()}, {"median_ms", s[s.size() / 2]}, {"max_ms", s.back()}};
  }
};

// One request's round trip in ms, and its result.
Result<std::pair<double, nlohmann::json>> timed_call(DaemonClient& client, const std::string& method) {
  const auto t0 = std::chrono::steady_clock::now();
  auto r = client.call(method);
  if (!r) return std::unexpected(r.error());
  return std::pair{std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count(),
                   std::move(*r)};
}

int ping(const DaemonAddress& daemon, int count, bool json) {
  auto client = DaemonClient::connect(daemon);
  if (!client) return report_error(client.error());
  Latency ping, status;
  std::string state;
  for (int i = 0; i < count; ++i) {
    auto p = timed_call(*client, "ping");
    if (!p) return report_error(p.error());
    ping.ms.push_back(p->first);
    auto s = timed_call(*client, "status");
    if (!s) return report_error(s.error());
    status.ms.push_back(s->first);
    state = s->second.value("state", "");
  }
  const nlohmann::json out{{"state", state}, {"ping", ping.json()}, {"status", status.json()}};
  if (json) {
    std::printf("%s\n", out.dump().c_str());
    return 0;
  }
  std::printf("flarerigd answers (state %s): %d round trips\n", state.c_str(), count);
  for (const char* what : {"ping", "status"})
    std::printf("  %-6s median %.2f ms, slowest %.2f ms\n", what, out[what]["median_ms"].get<double>(),
                out[what]["max_ms"].get<double>());
  return 0;
}

}  // namespace

void add_ping_command(CLI::App& app, Action& action, const DaemonAddress& daemon) {
  auto count = std::make_shared<int>(10);
  auto json = std::make_shared<bool>(false);
  auto* cmd =
      app.add_subcommand("ping", "Is flarerigd answering? Round-trip times of ping and status on one connection");
  cmd->add_option("--count,-n", *count, "Round trips of each")->check(CLI::Range(1, 100000))->capture_default_str();
  cmd->add_flag("--json", *json, "One JSON object: state, and per request round_trips, median_ms, max_ms");
  cmd->footer(
      "The daemon answers clients on its own thread, whatever the session is doing (a shot, a plate move, a\n"
      "catalogue locked by another process, a suspension on a full disk): both times stay in milliseconds.\n"
      "Exit 3 when no daemon answers at the socket.\n"
      "Example:\n"
      "  flarerig ping -n 100 --json | jq .status.max_ms");
  cmd->callback(
      [&action, &daemon, count, json] { action = [&daemon, count, json] { return ping(daemon, *count, *json); }; });
}

}  // namespace flarerig::cli
