// Command-line parse errors as flarerig's exit codes (2 for any bad input, 0 for --help / --version),
// with a "did you mean" for a mistyped subcommand.
#pragma once
#include <optional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

namespace flarerig::cli {

// Optimal string alignment distance: insertions, deletions, substitutions and swaps of two
// neighbouring letters each count 1 ("confrim" is 1 from "confirm").
std::size_t edit_distance(const std::string& a, const std::string& b);

// The candidate nearest to `word` if it is close enough to be a typo of it (at most 2 edits, and
// fewer than half the word's letters), else nothing.
std::optional<std::string> closest_name(const std::string& word, const std::vector<std::string>& candidates);

// Prints the parse error (and a suggestion) to stderr and returns the exit code: 0 for help and
// version, 2 for everything else.
int exit_for_parse_error(CLI::App& app, const CLI::ParseError& error, int argc, char** argv);

}  // namespace flarerig::cli
