#!/usr/bin/env bash
# Checks (default) or applies (--fix) the project's C++ style, .clang-format, on every tracked C++ file.
# `./run.sh test` runs the check first; `./run.sh format` applies it. The style is clang-format 14's (Debian 12).
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
mapfile -t files < <(git ls-files '*.cpp' '*.h' '*.hpp' '*.cc' 2>/dev/null || find daemon drivers cli mocks tests bench fuzz -name '*.cpp' -o -name '*.h')
if [ "${1:-}" = "--fix" ]; then
  clang-format -i "${files[@]}"
  exit 0
fi
bad=()
for f in "${files[@]}"; do
  clang-format --dry-run -Werror "$f" >/dev/null 2>&1 || bad+=("$f")
done
if [ ${#bad[@]} -gt 0 ]; then
  echo "check_format: ${#bad[@]} file(s) are not in the project's style (.clang-format):" >&2
  printf '  %s\n' "${bad[@]}" >&2
  echo "run ./run.sh format (or clang-format -i FILE) and commit the result" >&2
  exit 1
fi
echo "check_format: ${#files[@]} files in style"
