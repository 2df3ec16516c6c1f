// Command-line parse errors as flarerig's exit codes, with a "did you mean" for a mistyped subcommand.
#include "cli/parse_errors.h"

#include <algorithm>
#include <cstdio>

namespace flarerig::cli {
namespace {

std::vector<std::string> subcommand_names(CLI::App& app) {
  std::vector<std::string> names;
  for (const CLI::App* sub : app.get_subcommands([](CLI::App*) { return true; })) names.push_back(sub->get_name());
  return names;
}

CLI::App* find_subcommand(CLI::App& app, const std::string& word) {
  auto found = app.get_subcommands([&](CLI::App* sub) { return sub->check_name(word); });
  return found.empty() ? nullptr : found.front();
}

// The option named by `token` on `app` or, through fallthrough, on one of its parents.
const CLI::Option* find_option(CLI::App* app, const std::string& token) {
  for (; app; app = app->get_parent())
    if (const CLI::Option* o = app->get_option_no_throw(token)) return o;
  return nullptr;
}

struct Typo {
  std::string path;  // "flarerig session"
  std::string word, suggestion;
};

// Walks the words as CLI11 does: down through the subcommands they name, past options and their values;
// the first word that should have been a subcommand and is none is the typo.
std::optional<Typo> find_subcommand_typo(CLI::App& app, int argc, char** argv) {
  CLI::App* at = &app;
  std::string path = "flarerig";  // app.get_name() is argv[0] after parsing
  for (int i = 1; i < argc; ++i) {
    const std::string word = argv[i];
    if (word == "--") return std::nullopt;
    if (word.starts_with("-")) {
      const std::string name = word.substr(0, word.find('='));
      const CLI::Option* o = find_option(at, name);
      if (o && word.find('=') == std::string::npos) i += std::max(0, o->get_items_expected_min());  // skip its values
      continue;
    }
    if (CLI::App* sub = find_subcommand(*at, word)) {
      at = sub;
      path += " " + word;
      continue;
    }
    const auto names = subcommand_names(*at);
    if (names.empty()) return std::nullopt;  // a positional argument of a leaf command
    auto near = closest_name(word, names);
    if (!near) return std::nullopt;
    return Typo{path, word, *near};
  }
  return std::nullopt;
}

struct OptionTypo {
  std::string path, word, suggestion;
};

// The first option-like word that no command on the way knows (e.g. `catalog stats --rot ds`), with the
// nearest option of the command it was given to.
std::optional<OptionTypo> find_option_typo(CLI::App& app, int argc, char** argv) {
  CLI::App* at = &app;
  std::string path = "flarerig";
  for (int i = 1; i < argc; ++i) {
    const std::string word = argv[i];
    if (word == "--") return std::nullopt;
    if (word.starts_with("-")) {
      const std::string name = word.substr(0, word.find('='));
      if (const CLI::Option* o = find_option(at, name)) {
        if (word.find('=') == std::string::npos) i += std::max(0, o->get_items_expected_min());
        continue;
      }
      std::vector<std::string> names;
      for (CLI::App* a = at; a; a = a->get_parent())
        for (const CLI::Option* o : a->get_options())
          for (const auto& l : o->get_lnames()) names.push_back("--" + l);
      auto near = closest_name(name, names);
      if (!near) return std::nullopt;
      return OptionTypo{path, name, *near};
    }
    if (CLI::App* sub = find_subcommand(*at, word)) {
      at = sub;
      path += " " + word;
    }
  }
  return std::nullopt;
}

}  // namespace

std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::vector<std::size_t>> d(a.size() + 1, std::vector<std::size_t>(b.size() + 1));
  for (std::size_t i = 0; i <= a.size(); ++i) d[i][0] = i;
  for (std::size_t j = 0; j <= b.size(); ++j) d[0][j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i)
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t cost = a[i - 1] == b[j - 1] ? 0 : 1;
      d[i][j] = std::min({d[i - 1][j] + 1, d[i][j - 1] + 1, d[i - 1][j - 1] + cost});
      if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1])
        d[i][j] = std::min(d[i][j], d[i - 2][j - 2] + 1);
    }
  return d[a.size()][b.size()];
}

std::optional<std::string> closest_name(const std::string& word, const std::vector<std::string>& candidates) {
  std::optional<std::string> best;
  std::size_t best_distance = 0;
  for (const auto& c : candidates) {
    const std::size_t d = edit_distance(word, c);
    if (!best || d < best_distance) {
      best = c;
      best_distance = d;
    }
  }
  if (!best || best_distance == 0 || best_distance > 2 || 2 * best_distance >= word.size()) return std::nullopt;
  return best;
}

int exit_for_parse_error(CLI::App& app, const CLI::ParseError& error, int argc, char** argv) {
  if (error.get_exit_code() == static_cast<int>(CLI::ExitCodes::Success)) return app.exit(error);  // --help, --version
  if (auto typo = find_subcommand_typo(app, argc, argv))
    std::fprintf(stderr, "flarerig: '%s' is not a command of %s; did you mean '%s %s'?\n", typo->word.c_str(),
                 typo->path.c_str(), typo->path.c_str(), typo->suggestion.c_str());
  else if (auto opt = find_option_typo(app, argc, argv))
    std::fprintf(stderr, "flarerig: '%s' is not an option of %s; did you mean '%s'?\n", opt->word.c_str(),
                 opt->path.c_str(), opt->suggestion.c_str());
  else
    std::fprintf(stderr, "flarerig: %s\n", error.what());
  std::fprintf(stderr, "Run with --help for more information.\n");
  return 2;
}

}  // namespace flarerig::cli
