#!/usr/bin/env bash
# The operator page in headless Chromium: tests/web/run.sh BIN_DIR [ARTIFACTS_DIR]
# Installs the test's npm packages (puppeteer-core only: it uses the system's /usr/bin/chromium and
# downloads no browser) from the committed package-lock.json when node_modules is missing.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
bin="$(cd "${1:?usage: run.sh BIN_DIR [ARTIFACTS_DIR]}" && pwd)"
artifacts="${2:-$here/../../build/test-artifacts}"
command -v node >/dev/null || { echo "web test: node is missing (apt-get install nodejs npm)"; exit 1; }
[ -x "${CHROMIUM:-/usr/bin/chromium}" ] || { echo "web test: ${CHROMIUM:-/usr/bin/chromium} is missing (apt-get install chromium)"; exit 1; }
if [ ! -d "$here/node_modules/puppeteer-core" ]; then
  (cd "$here" && PUPPETEER_SKIP_DOWNLOAD=1 npm ci --no-audit --no-fund --loglevel=error)
fi
exec node "$here/web_test.mjs" "$bin" "$artifacts"
