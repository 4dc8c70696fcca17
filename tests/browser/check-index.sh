#!/usr/bin/env bash
# Opens reports/index.html, every fit's report.html and every compare.html,
# plan.html, posterior.html, compounds page (predict.html) and sensitivity summary.html in headless Chromium (Debian's
# package, installed here when missing) and checks that each page loads, every
# picture on it has a non-zero rendered size, and a fit report has its tables. Each
# page's own script writes "images=N zero=M [tables=T]" into #render-check after the
# load event; --dump-dom prints the DOM after it ran.
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
index="$root/reports/index.html"
[ -f "$index" ] || { echo "browser: $index is missing (run atiim report)"; echo "0 passed, 1 failed"; exit 1; }
if ! command -v chromium >/dev/null 2>&1; then
  echo "browser: installing Debian's chromium"
  (apt-get update -qq && apt-get install -y -qq chromium) >/dev/null 2>&1 || { echo "browser: cannot install chromium"; echo "0 passed, 1 failed"; exit 1; }
fi
profile=$(mktemp -d)
trap 'rm -rf "$profile"' EXIT
passed=0
failed=0
check_page() { # PAGE MIN_TABLES
  local page=$1 min_tables=$2 dom check images zero tables
  dom=$(timeout 120 chromium --headless --no-sandbox --disable-gpu --disable-quic --no-first-run \
    --disable-background-networking --disable-component-update --disable-sync \
    --user-data-dir="$profile" --virtual-time-budget=15000 --dump-dom "file://$page" 2>/dev/null || true)
  check=$(printf '%s' "$dom" | grep -o 'images=[0-9]* zero=[0-9]*\( tables=[0-9]*\)\?' || true)
  if [ -z "$check" ]; then
    echo "browser: ${page#$root/}: the page did not load or its check did not run"
    failed=$((failed + 1)); return
  fi
  images=$(printf '%s' "$check" | sed 's/images=\([0-9]*\).*/\1/')
  zero=$(printf '%s' "$check" | sed 's/.*zero=\([0-9]*\).*/\1/')
  tables=$(printf '%s' "$check" | sed -n 's/.*tables=\([0-9]*\).*/\1/p')
  tables=${tables:-0}
  echo "browser: ${page#$root/} loaded: $images pictures, $zero with zero rendered size, $tables tables"
  if [ "$images" -gt 0 ] && [ "$zero" -eq 0 ] && [ "$tables" -ge "$min_tables" ]; then
    passed=$((passed + 1))
  else
    failed=$((failed + 1))
  fi
}
check_page "$index" 0
# Every fit report folder (it has fit.json) must have a report.html that passes.
for fit in "$root"/reports/*/fit.json; do
  [ -e "$fit" ] || continue
  page="$(dirname "$fit")/report.html"
  if [ -f "$page" ]; then
    # statistics, free inputs and starts: at least three tables per page
    check_page "$page" 3
  else
    echo "browser: ${page#$root/} is missing"
    failed=$((failed + 1))
  fi
done
# Every comparison (of experiments or of campaigns), test plan, posterior, compounds page and sensitivity report (their
# tables and pictures).
for page in "$root"/reports/*/compare.html "$root"/reports/*/campaigns.html "$root"/reports/*/plan.html "$root"/reports/*/posterior.html "$root"/reports/*/summary.html; do
  [ -e "$page" ] || continue
  check_page "$page" 1
done
# Every compounds page the index links (a fit of two tires or more): it must be
# linked, and hold the compounds table and the held conditions (two tables).
compounds=0
for page in "$root"/reports/*/predict.html; do
  [ -e "$page" ] || continue
  compounds=$((compounds + 1))
  rel=${page#$root/reports/}
  if ! grep -q "href=\"$rel\"" "$index"; then
    echo "browser: reports/index.html does not link $rel"
    failed=$((failed + 1))
  fi
  check_page "$page" 2
done
if [ "$compounds" -eq 0 ]; then
  echo "browser: no compounds page (reports/*/predict.html): run atiim report"
  failed=$((failed + 1))
fi
echo "browser: $passed passed, $failed failed"
[ "$failed" -eq 0 ]
