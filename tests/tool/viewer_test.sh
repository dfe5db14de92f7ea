#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# The interactive viewer (examples/viewer) in a real window under Xvfb: a screenshot of what the
# window shows (its back buffer as swapped onto the screen) is not blank and matches the headless `lightslab render --backend gl` PNG of the
# same field, environment and view (the same display transform; measured: identical, or a level
# off where the two round apart); with the frame-time overlay on, the overlay is drawn.
# Usage: viewer_test.sh <viewer executable> <lightslab executable> <data dir> <scratch dir>
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
viewer=$1 tool=$2 data=$3 work=$4
rm -rf "$work" && mkdir -p "$work" && cd "$work"
source "$here/common.sh"
if ! command -v xvfb-run > /dev/null; then
  [[ "${LIGHTSLAB_REQUIRE_GL:-0}" == 1 ]] && fail "xvfb-run is missing (Debian xvfb xauth)"
  echo "tool.viewer: skipped (no xvfb-run)"; exit 0
fi

"$tool" bake --sphere 0,0,0,1 --ior 1.5 --st-res 8 --uv-res 32 -o sphere.exr --quiet
"$tool" bake --sphere 0,0,0,1 --ior 1.5 --code reflection --st-res 8 --uv-res 32 -o refl.exr --quiet
view=(--eye 0.1,0.05,4 --target 0,0,0 --fov 35 --size 160x120)
# Under ASan, LeakSanitizer reports X11's and Mesa's allocations that live until exit (112 bytes
# in 2 objects, in unsymbolized driver code): not the viewer's to free. lightslab's own GL code is
# leak-checked by tests/gl.
run_viewer() {
  ASAN_OPTIONS="${ASAN_OPTIONS:+$ASAN_OPTIONS:}detect_leaks=0" xvfb-run -a -s "-screen 0 640x480x24" "$viewer" "$@"
}

run_viewer sphere.exr --reflect refl.exr --env "$data/city.exr" --material fresnel "${view[@]}" \
  --screenshot shot.png --frames 3 --no-overlay > viewer.txt
grep -q '^screenshot shot.png 160x120 frame_ms ' viewer.txt || fail "viewer printed no screenshot line"
"$tool" render sphere.exr --reflect refl.exr --env "$data/city.exr" --material fresnel "${view[@]}" \
  -o headless.png --backend gl 2> /dev/null
metrics=$("$tool" compare shot.png headless.png)
echo "$metrics"
psnr=$(awk '$1 == "psnr_8bit" { print $2 }' <<< "$metrics")
max=$(awk '$1 == "max_error" { print $2 }' <<< "$metrics")
awk -v p="$psnr" 'BEGIN { exit !(p == "inf" || p >= 45) }' || fail "screenshot is $psnr dB from the headless render, want >= 45"
awk -v m="$max" 'BEGIN { exit !(m <= 2.5 / 255) }' || fail "screenshot differs from the headless render by $max, want <= 2/255"

# Not blank: the screenshot has contrast (a black or flat image would also be far from the render).
std=$(oiiotool shot.png --printstats | awk '/Stats StdDev/ { print $3 }')
[[ -n "$std" ]] || fail "oiiotool --printstats gave no StdDev"
awk -v s="$std" 'BEGIN { exit !(s > 5) }' || fail "screenshot is (nearly) flat: stddev $std of 255"

# The frame-time overlay is drawn (its pixels differ from the render's, in the bottom-left corner only).
run_viewer sphere.exr --reflect refl.exr --env "$data/city.exr" --material fresnel "${view[@]}" \
  --screenshot overlay.png --frames 3 > /dev/null
o=$("$tool" compare overlay.png headless.png | awk '$1 == "max_error" { print $2 }')
awk -v m="$o" 'BEGIN { exit !(m > 0.2) }' || fail "the overlay is not drawn (max difference $o)"

# No display: one clear error, exit 1.
expect_error 1 "GLFW" env -u DISPLAY "$viewer" sphere.exr --env "$data/city.exr" --screenshot x.png
echo "tool.viewer: all checks passed"
