#!/usr/bin/env bash
# Opens reports/index.html in headless Chromium (Debian's package, installed here
# when missing) and checks that the page loads and every picture on it has a
# non-zero rendered size. The page's own script writes "images=N zero=M" into
# #render-check after the load event; --dump-dom prints the DOM after it ran.
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
page="$root/reports/index.html"
[ -f "$page" ] || { echo "browser: $page is missing (run atiim report)"; echo "0 passed, 1 failed"; exit 1; }
if ! command -v chromium >/dev/null 2>&1; then
  echo "browser: installing Debian's chromium"
  (apt-get update -qq && apt-get install -y -qq chromium) >/dev/null 2>&1 || { echo "browser: cannot install chromium"; echo "0 passed, 1 failed"; exit 1; }
fi
profile=$(mktemp -d)
trap 'rm -rf "$profile"' EXIT
dom=$(timeout 120 chromium --headless --no-sandbox --disable-gpu --disable-quic --no-first-run \
  --disable-background-networking --disable-component-update --disable-sync \
  --user-data-dir="$profile" --virtual-time-budget=15000 --dump-dom "file://$page" 2>/dev/null || true)
check=$(printf '%s' "$dom" | grep -o 'images=[0-9]* zero=[0-9]*' || true)
if [ -z "$check" ]; then
  echo "browser: the page did not load or its check did not run"
  echo "0 passed, 1 failed"; exit 1
fi
images=$(printf '%s' "$check" | sed 's/images=\([0-9]*\).*/\1/')
zero=$(printf '%s' "$check" | sed 's/.*zero=\([0-9]*\)/\1/')
echo "browser: reports/index.html loaded: $images pictures, $zero with zero rendered size"
if [ "$images" -gt 0 ] && [ "$zero" -eq 0 ]; then
  echo "browser: 1 passed, 0 failed"
else
  echo "browser: 0 passed, 1 failed"; exit 1
fi
