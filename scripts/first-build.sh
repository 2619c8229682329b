#!/usr/bin/env bash
# Times the README's two commands on a clean clone of HEAD and writes the results page
# docs/results/first-build.md (command, commit, date, machine at the top). The crates are taken
# from cargo's local cache when they are there (downloads are not part of the build time).
# Usage: scripts/first-build.sh [--no-tests]
set -euo pipefail
repo="$(cd "$(dirname "$0")/.." && pwd)"
clone="$(mktemp -d)"
trap 'rm -rf "$clone"' EXIT
git clone --quiet "$repo" "$clone/swarmcast"
cd "$clone/swarmcast"
commit="$(git rev-parse --short=12 HEAD)"

timed() { # seconds the command took; its output goes to a log
  local start=$SECONDS
  "$@" > "$clone/log.txt" 2>&1 || { tail -30 "$clone/log.txt" >&2; exit 1; }
  echo $((SECONDS - start))
}
crates() { grep -c '^ *Compiling ' "$clone/log.txt" || true; }

demo_s="$(timed cargo run --release -- demo)"
demo_crates="$(crates)"
test_row=""
if [[ "${1:-}" != "--no-tests" ]]; then
  test_s="$(timed cargo test --release --workspace --all-features)"
  test_row="| \`cargo test --release --workspace --all-features\` (after the first) | $((test_s / 60)) min $((test_s % 60)) s | $(crates) |"
fi

cpu="$(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2- | sed 's/^ *//')"
cores="$(nproc)"
mem="$(awk '/MemTotal/ {printf "%.0f GiB", $2/1024/1024}' /proc/meminfo)"
mkdir -p "$repo/docs/results"
cat > "$repo/docs/results/first-build.md" <<PAGE
# First build

<!-- Written by \`scripts/first-build.sh\`; not edited by hand: rerun the script to update it. -->

| | |
|---|---|
| command | \`scripts/first-build.sh $*\` |
| commit | \`$commit\` |
| date | $(date -u +%F) (UTC) |
| machine | $cpu, $cores logical cores, $mem, $(uname -s) ($(rustc --version)) |

The README's two commands on a clean clone, one after the other, with cargo's crate cache
already filled (downloading is not counted).

| command | wall time | crates compiled |
|---|---|---|
| \`cargo run --release -- demo\` (the lean default build, then the demo) | $((demo_s / 60)) min $((demo_s % 60)) s | $demo_crates |
$test_row
PAGE
echo "wrote $repo/docs/results/first-build.md"
