#!/usr/bin/env bash
# CTest entry of the studio browser tests: node + playwright-core (npm ci here, done by
# toolchain/install-deps.sh) + Debian chromium. Usage: run.sh [--test NAME.test.mjs] FACECAP_BIN WORKDIR [ARGS...]
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
missing=""
command -v node > /dev/null || missing="node (Node.js)"
[ -d "$here/node_modules/playwright-core" ] || missing="${missing:+$missing, }$here/node_modules (run npm ci there)"
[ -x /usr/bin/chromium ] || missing="${missing:+$missing, }/usr/bin/chromium (Debian package chromium)"
if [ -n "$missing" ]; then
  if [ "${FACECAP_REQUIRE_DATA:-}" = 1 ]; then echo "FAIL: missing $missing (toolchain/install-deps.sh installs them)"; exit 1; fi
  echo "SKIPPED: missing $missing"; exit 0
fi
test=studio.test.mjs
if [ "${1:-}" = --test ]; then test="$2"; shift 2; fi
exec node "$here/$test" "$@"
