#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Relighting on the command line, end to end: bake --code surface (a field file of
# covered_surface samples), render --surface --highlight --lobe (the highlights of point and
# directional lights added to the frame, relight_ms with --repeat), reference --highlight (the
# same highlights at traced first hits), and the refusals. With a GL context (LIGHTSLAB_REQUIRE_GL
# or one found), render --backend gl relights in its shaders (set_highlights), as the CPU does.
# Usage: relight_test.sh <lightslab executable> <data dir> <scratch dir>
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
tool=$1 data=$2 work=$3
rm -rf "$work" && mkdir -p "$work" && cd "$work"
source "$here/common.sh"

slab=(--slab view:0,0,4,0.3 --st-res 8 --uv-res 48)
"$tool" bake --sphere 0,0,0,1 --ior 1.5 "${slab[@]}" -o dir.exr --quiet
"$tool" bake --sphere 0,0,0,1 --ior 1.5 "${slab[@]}" --code surface -o surf.exr --quiet
"$tool" info surf.exr > info.txt
grep -q "code covered_surface, precision f16" info.txt || fail "info: a surface field's code"
grep -q "max bounces 1" info.txt || fail "bake --code surface: the first surface only"

cam=(--eye 0.05,0.04,4 --target 0,0,0 --fov 35 --size 96x96)
lights=(--highlight point:2,2.5,3,40 --highlight dir:-0.6,0.3,1,3,2.5,2 --lobe ggx:0.15)
env=(--env "$data/studio.exr")
"$tool" render dir.exr "${env[@]}" "${cam[@]}" -o plain.exr
"$tool" render dir.exr "${env[@]}" "${cam[@]}" --surface surf.exr "${lights[@]}" -o lit.exr --repeat 2 > lit.txt
grep -qE '^frame_ms [0-9.]+$' lit.txt && grep -qE '^relight_ms [0-9.]+$' lit.txt || fail "render --repeat: frame_ms and relight_ms"
"$tool" reference --sphere 0,0,0,1 --ior 1.5 "${env[@]}" "${cam[@]}" -o ref.exr
"$tool" reference --sphere 0,0,0,1 --ior 1.5 "${env[@]}" "${cam[@]}" "${lights[@]}" -o ref_lit.exr

# The highlights show (on the 8-bit image, up to 0.5 of white in this view) ...
at_least "$(metric lit.exr plain.exr max_error)" 0.2 || fail "render --highlight: no visible highlight"
at_least "$(metric ref_lit.exr ref.exr max_error)" 0.2 || fail "reference --highlight: no visible highlight"
# ... and add no error of their own: the relit frame is as close to the relit reference as the
# plain frame to the plain one (measured 20.59 and 20.61 dB at 160 x 160).
p_plain=$(metric plain.exr ref.exr psnr_8bit) p_lit=$(metric lit.exr ref_lit.exr psnr_8bit)
at_least "$p_lit" "$(awk -v p="$p_plain" 'BEGIN { print p - 0.5 }')" ||
  fail "relit render $p_lit dB from the relit reference, the plain one $p_plain dB"
# Phong, and f32 surface samples
"$tool" bake --sphere 0,0,0,1 --ior 1.5 "${slab[@]}" --code surface --precision f32 -o surf32.exr --quiet
"$tool" render dir.exr "${env[@]}" "${cam[@]}" --surface surf32.exr --highlight dir:0,0.3,1,2 --lobe phong:40 -o phong.exr
at_least "$(metric phong.exr plain.exr max_error)" 0.05 || fail "render --lobe phong: no visible highlight"

# Refusals: one line each, exit 2 for arguments, 1 for files.
expect_error 2 "needs --surface" "$tool" render dir.exr "${env[@]}" "${cam[@]}" --highlight dir:0,1,0,1 -o x.exr
expect_error 2 "relights with the lights of --highlight" "$tool" render dir.exr "${env[@]}" "${cam[@]}" --surface surf.exr -o x.exr
expect_error 1 "needs a dense covered_surface field" "$tool" render dir.exr "${env[@]}" "${cam[@]}" --surface dir.exr \
  --highlight dir:0,1,0,1 -o x.exr
expect_error 2 "precision f32 or f16" "$tool" bake --sphere 0,0,0,1 --ior 1.5 "${slab[@]}" --code surface \
  --precision unorm8 -o x.exr
expect_error 2 "alpha must be finite and at least 0.001" "$tool" render dir.exr "${env[@]}" "${cam[@]}" \
  --surface surf.exr --highlight dir:0,1,0,1 --lobe ggx:0 -o x.exr
expect_error 2 "is not ggx:ALPHA or phong:K" "$tool" reference --sphere 0,0,0,1 --ior 1.5 "${env[@]}" "${cam[@]}" \
  --highlight dir:0,1,0,1 --lobe blinn:3 -o x.exr
expect_error 2 "is not point:X,Y,Z,I or dir:DX,DY,DZ,E" "$tool" render dir.exr "${env[@]}" "${cam[@]}" \
  --surface surf.exr --highlight spot:1,2,3,4 -o x.exr
expect_error 2 "the direction is zero" "$tool" render dir.exr "${env[@]}" "${cam[@]}" --surface surf.exr \
  --highlight dir:0,0,0,1 -o x.exr
expect_error 2 "the power must be >= 0" "$tool" reference --sphere 0,0,0,1 --ior 1.5 "${env[@]}" "${cam[@]}" \
  --highlight point:1,2,3,-1 -o x.exr
[[ ! -e x.exr ]] || fail "a refused command wrote its output"

# The GL backend relights in its shaders: within the GL conformance of gl_test.sh of the CPU's.
if [[ "${LIGHTSLAB_REQUIRE_GL:-0}" == 1 ]]; then
  "$tool" render dir.exr "${env[@]}" "${cam[@]}" --surface surf.exr "${lights[@]}" -o gl_lit.exr --backend gl 2> /dev/null
  at_least "$(metric gl_lit.exr lit.exr psnr_linear)" 50 || fail "render --backend gl --surface: not the CPU's relit frame"
  # f32 surface samples and Phong, and Phong's exponent 0 (pow(0, 0) = 1 where r . v = 0, as std::pow)
  # (measured 82.5 and 88.0 dB)
  for k in 40 0; do
    "$tool" render dir.exr "${env[@]}" "${cam[@]}" --surface surf32.exr --highlight dir:0,0.3,1,2 --lobe phong:$k \
      -o cpu_phong$k.exr
    "$tool" render dir.exr "${env[@]}" "${cam[@]}" --surface surf32.exr --highlight dir:0,0.3,1,2 --lobe phong:$k \
      -o gl_phong$k.exr --backend gl 2> /dev/null
    at_least "$(metric gl_phong$k.exr cpu_phong$k.exr psnr_linear)" 50 || fail "render --backend gl --lobe phong:$k (f32 surface)"
  done
fi
echo "relight_test: ok"
