#include "daemon/synth/synth_merge.h"

#include <algorithm>
#include <fstream>
#include <iterator>
#include <map>
#include <regex>
#include <set>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "drivers/core/durable_file.h"

namespace flarerig::synth {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

Result<json> read_json(const fs::path& p) {
  std::ifstream f(p);
  if (!f) return fail(ErrorCode::Io, "cannot read " + p.string());
  auto j = json::parse(f, nullptr, false);
  if (j.is_discarded() || !j.is_object())
    return fail(ErrorCode::BadInput, p.string() + " is not a synth manifest (not a JSON object)");
  return j;
}

// What every shard of one run shares: the manifest without its own items, skipped files and shard.
json run_part(json m) {
  m.erase("items");
  m.erase("skipped");
  m.erase("shard");
  return m;
}

}  // namespace

Result<MergeReport> merge_shards(const fs::path& out) {
  std::error_code ec;
  if (!fs::is_directory(out, ec)) return fail(ErrorCode::NotFound, "no synth output folder " + out.string());
  const std::regex name(R"(manifest-shard-(\d+)-of-(\d+)\.json)");
  std::map<int, fs::path> shards;
  int count = 0;
  for (const auto& e : fs::directory_iterator(out, ec)) {
    std::smatch m;
    const std::string file = e.path().filename().string();
    if (!std::regex_match(file, m, name)) continue;
    const int i = std::stoi(m[1]), n = std::stoi(m[2]);
    if (count != 0 && n != count)
      return fail(ErrorCode::BadInput,
                  fmt::format("{} holds shards of {} and of {} parts: one run's shards only", out.string(), count, n));
    count = n;
    shards[i] = e.path();
  }
  if (shards.empty())
    return fail(ErrorCode::NotFound, "no shard manifest (manifest-shard-i-of-N.json) in " + out.string());
  for (int i = 0; i < count; ++i)
    if (!shards.contains(i))
      return fail(
          ErrorCode::BadInput,
          fmt::format("shard {0} of {1} is missing: run the same flarerig synth with --shard {0}/{1}", i, count));
  json merged;
  std::set<std::string> items;
  std::map<std::string, json> skipped;  // by file: a background two shards both skipped is listed once
  for (const auto& [i, path] : shards) {
    auto m = read_json(path);
    if (!m) return std::unexpected(m.error());
    const json run = run_part(*m);
    if (merged.is_null()) merged = run;
    if (run != merged) {
      for (const auto& [key, value] : run.items())
        if (!merged.contains(key) || merged[key] != value)
          return fail(
              ErrorCode::BadInput,
              fmt::format(
                  "shard {} of {} was made with another {} ({}) than shard 0 ({}): re-run it with the same options", i,
                  count, key, value.dump(), merged.contains(key) ? merged[key].dump() : "none"));
      return fail(ErrorCode::BadInput,
                  fmt::format("shard {} of {} was made with other options than shard 0", i, count));
    }
    const int total = run.value("count", 0);
    std::set<std::string> expected;
    for (int k = i; k < total; k += count) expected.insert(fmt::format("{:06d}", k));
    std::set<std::string> have;
    for (const auto& it : (*m)["items"]) have.insert(it.get<std::string>());
    if (have != expected) {
      std::vector<std::string> missing;
      std::set_difference(expected.begin(), expected.end(), have.begin(), have.end(), std::back_inserter(missing));
      return fail(ErrorCode::BadInput, fmt::format("shard {0} of {1} is incomplete ({2} of {3} items{4}): re-run it "
                                                   "with --shard {0}/{1} (done items are skipped)",
                                                   i, count, have.size(), expected.size(),
                                                   missing.empty() ? "" : ", first missing " + missing.front()));
    }
    for (const auto& item : have) {
      for (const char* dir : {"input", "gt", "flare", "mask"})
        if (!fs::is_regular_file(out / dir / (item + ".png"), ec))
          return fail(ErrorCode::BadInput,
                      fmt::format("item {} of shard {} has no {}/{}.png: re-run the shard with --shard {}/{}", item, i,
                                  dir, item, i, count));
      if (!fs::is_regular_file(out / "meta" / (item + ".json"), ec))
        return fail(
            ErrorCode::BadInput,
            fmt::format("item {} of shard {} has no meta: re-run the shard with --shard {}/{}", item, i, i, count));
    }
    items.insert(have.begin(), have.end());
    for (const auto& s : (*m)["skipped"]) skipped.emplace(s.value("file", ""), s);
  }
  merged["shard"] = {{"count", 1}, {"index", 0}};
  merged["items"] = json(std::vector<std::string>(items.begin(), items.end()));
  json listed = json::array();
  for (const auto& [file, s] : skipped) listed.push_back(s);
  merged["skipped"] = listed;
  MergeReport r;
  r.shards = count;
  r.items = static_cast<int>(items.size());
  r.skipped = static_cast<int>(listed.size());
  r.manifest = out / "manifest.json";
  const std::string text = merged.dump(2) + "\n";
  if (fs::exists(r.manifest, ec)) {  // merged before: the same result is fine, another one is not overwritten
    std::ifstream f(r.manifest, std::ios::binary);
    const std::string before((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
    if (before == text) return r;
    return fail(ErrorCode::BadInput,
                r.manifest.string() +
                    " exists and differs from these shards' merge (an unsharded run, or other shards): "
                    "remove it to merge again");
  }
  const fs::path temp = temp_path_for(r.manifest);
  {
    std::ofstream f(temp, std::ios::binary | std::ios::trunc);
    f << text;
    if (!f.flush()) return fail(ErrorCode::Io, "cannot write " + temp.string() + " (disk full?)");
  }
  if (auto s = make_durable(temp, r.manifest); !s) return std::unexpected(s.error());
  return r;
}

}  // namespace flarerig::synth
