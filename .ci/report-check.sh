#!/usr/bin/env bash
# The report in a real headless browser. Builds a small store with `frostbed simulate`
# (three short SI-unit runs of one parameter set, below and above T_c) and the stages,
# writes `frostbed report`, loads its index.html in headless Chromium and checks, from
# the DOM dumped after the load event, that every <img> decoded (naturalWidth > 0), and
# that in a window 1200 px wide the summary panel starts within the first 800 px (on the
# first screen): the page's own inline script writes both into <p id="image-check">.
# The store has bed-window fits too, so the seed's Fig. 1 (whole-bed figures) is loaded.
# Installs Debian's chromium if it is missing. About 30 s on 2 cores after the build.
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$HOME/.cache/frostbed-target}"

fail() { echo "report-check: FAIL: $*" >&2; exit 1; }

if ! command -v chromium >/dev/null 2>&1; then
    echo "== installing chromium (Debian package)"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq >/dev/null || fail "apt-get update failed"
    apt-get install -y -qq --no-install-recommends chromium >/dev/null || fail "apt-get install chromium failed"
fi
command -v chromium >/dev/null 2>&1 || fail "chromium is not on PATH"

echo "== build"
cargo build --release --quiet
B="$CARGO_TARGET_DIR/release/frostbed"

W="$(mktemp -d)"
trap 'rm -rf "$W"' EXIT
S="$W/store"

# N = 500 disks, mu = 20 layers (L = 25 D), the seed's disks: m g D = 1.64376e-11 J,
# sqrt(D/g) = 4.515e-3 s, T_c = 1.3383 m g D = 2.1998e-11 J. 100 sqrt(D/g) of
# equilibration, 400 of production (8 cage-test windows), a snapshot every 2.
scene() { # name seed temperature_J
    cat > "$W/$1.toml" <<SCENE
name = "$1"
seed = $2

[system]
units = "si"
n = 500
mu = 20
diameter = 2e-4
mass = 8.378e-9
gravity = 9.81

[initial]
placement = "lattice"
temperature = $3

[thermostat]
temperature = $3
interval = 0.0226

[run]
equilibration = 0.4515
production = 1.806
sample_interval = 0.00903
checkpoint_interval = 1.0
SCENE
}
scene cold 1 9.9e-12     # 0.45 T_c
scene mid 2 1.54e-11     # 0.70 T_c
scene hot 3 2.64e-11     # 1.20 T_c

echo "== simulate (3 runs) and the stages"
t0=$SECONDS
for r in cold mid hot; do
    "$B" simulate "$W/$r.toml" --store "$S" --run "$r" --param-set ci-mu20 --quiet > "$W/sim-$r.log" 2>&1 &
done
for job in $(jobs -p); do wait "$job" || fail "frostbed simulate failed: $(cat "$W"/sim-*.log)"; done
stage() { # name args…
    local name="$1"; shift
    "$B" "$@" --store "$S" --format json > "$W/$name.json" 2> "$W/$name.err" \
        || fail "frostbed $* failed: $(cat "$W/$name.err")"
}
stage bin bin
stage bin-wide bin --area --bin-width 4
stage fit fit
stage fit-bed fit --window bed
stage frozen frozen
stage regress regress
echo "   $((SECONDS - t0)) s"

echo "== report"
"$B" report --store "$S" --out "$W/report" --format json > "$W/report.json" \
    || fail "frostbed report failed"
n_fig=$(grep -c '"file"' "$W/report.json" || true)
n_img=$(grep -o '<img ' "$W/report/index.html" | wc -l)
[ "$n_img" -gt 0 ] || fail "index.html references no image"
[ "$n_img" -eq "$n_fig" ] || fail "index.html has $n_img <img>, the report wrote $n_fig figures"

echo "== headless chromium"
chromium --headless --no-sandbox --disable-gpu --no-first-run --no-default-browser-check \
    --user-data-dir="$W/chromium-profile" --virtual-time-budget=10000 --window-size=1200,900 \
    --dump-dom "file://$W/report/index.html" > "$W/dom.html" 2> "$W/chromium.log" \
    || fail "chromium failed: $(tail -5 "$W/chromium.log")"
check=$(grep -o '<p id="image-check"[^>]*>[^<]*' "$W/dom.html" || true)
[ -n "$check" ] || fail "no image-check element in the DOM (did the load event fire?)"
loaded=$(sed -n 's/.*data-loaded="\([0-9]*\)".*/\1/p' <<< "$check")
total=$(sed -n 's/.*data-total="\([0-9]*\)".*/\1/p' <<< "$check")
[ -n "$loaded" ] && [ -n "$total" ] || fail "the page's load script did not run: $check"
echo "   ${check#*>}"
[ "$total" -eq "$n_img" ] || fail "the browser saw $total images, index.html has $n_img"
[ "$total" -gt 0 ] || fail "no image in the page"
[ "$loaded" -eq "$total" ] || fail "only $loaded of $total images loaded in chromium"
n_bed=$(grep -o '"whole-bed"' "$W/report.json" | wc -l)
[ "$n_bed" -eq 3 ] || fail "$n_bed whole-bed figures, want one per run (3)"
width=$(sed -n 's/.*data-viewport-width="\([0-9]*\)".*/\1/p' <<< "$check")
top=$(sed -n 's/.*data-summary-top="\([0-9]*\)".*/\1/p' <<< "$check")
[ "$width" = 1200 ] || fail "the window is ${width:-?} px wide, not 1200"
[ -n "$top" ] || fail "no summary panel (<section id=\"summary\">) in the DOM"
echo "   summary panel at $top px in a $width px wide window"
[ "$top" -lt 800 ] || fail "the summary panel starts at $top px, below the first 800 px"
echo "report-check: OK: $loaded of $total images loaded, summary panel at $top px"
