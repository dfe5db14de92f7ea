#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# `lightslab render --backend gl`, end to end: the same flags and output as the CPU, the image
# within float (and half-output) rounding of the CPU's, for direction and coordinate codes, every
# material and a VQ field; a machine without a GL driver (glvnd given no vendor) is one clear error line,
# exit 1, and no output file; a dispersive (three-field) render.
# Usage: gl_test.sh <lightslab executable> <data dir> <scratch dir>
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
tool=$1 data=$2 work=$3
rm -rf "$work" && mkdir -p "$work" && cd "$work"
source "$here/common.sh"

"$tool" bake --sphere 0,0,0,1 --ior 1.5 --st-res 8 --uv-res 32 -o sphere.exr --quiet
"$tool" bake --sphere 0,0,0,1 --ior 1.5 --code reflection --st-res 8 --uv-res 32 -o refl.exr --quiet
"$tool" bake --sphere 0,0,0,1 --ior 1.5 --code texcoord:cube_map --st-res 8 --uv-res 32 -o cube.exr --quiet
cam=(--size 64x64 --eye 0.1,0.05,4 --fov 35)

# psnr <a> <b>: the linear PSNR of a against b (peak 1)
psnr() { metric "$1" "$2" psnr_linear; }

for material in refract mirror fresnel; do
  "$tool" render sphere.exr --reflect refl.exr --material $material --env "$data/studio.exr" "${cam[@]}" -o cpu.exr
  "$tool" render sphere.exr --reflect refl.exr --material $material --env "$data/studio.exr" "${cam[@]}" -o gl.exr \
    --backend gl --repeat 2 > gl.txt 2> gl-err.txt
  grep -qE '^frame_ms [0-9.]+$' gl.txt || fail "render --backend gl --repeat prints frame_ms"
  grep -q 'backend gl on ' gl-err.txt || fail "render --backend gl names the renderer"
  p=$(psnr gl.exr cpu.exr)
  # measured: 57-82 dB with peak 1 on an HDR map (pixels up to 180): the differences are one
  # half-float ULP of the written image (0.125 at 128), where CPU and GPU round a value apart
  at_least "$p" 50 || fail "$material: GL image is $p dB from the CPU's, want >= 50"
done
"$tool" render cube.exr --env "$data/studio.exr" "${cam[@]}" -o cpu.exr
"$tool" render cube.exr --env "$data/studio.exr" "${cam[@]}" -o gl.exr --backend gl 2> /dev/null
p=$(psnr gl.exr cpu.exr)
at_least "$p" 50 || fail "texcoord:cube_map: GL image is $p dB from the CPU's, want >= 50"

# No GL driver: glvnd finds no EGL vendor. One line, exit 1, nothing written.
rm -f none.exr
expect_error 1 "no headless EGL display" env __EGL_VENDOR_LIBRARY_FILENAMES=/dev/null \
  "$tool" render sphere.exr --env "$data/studio.exr" "${cam[@]}" -o none.exr --backend gl
[[ ! -e none.exr ]] || fail "a failed GL render left an output file"
ls -a | grep -q '\.tmp' && fail "a failed GL render left a temporary file"

# Bad flags, and what the GL backend refuses (so far).
expect_error 2 "is not cpu or gl" "$tool" render sphere.exr --env "$data/studio.exr" -o x.exr --backend vulkan
# A VQ field renders from its compressed form on the GPU as on the CPU.
"$tool" compress sphere.exr --codebook 256 -o sphere.vq.exr --quiet
"$tool" compress refl.exr --codebook 256 -o refl.vq.exr --quiet
"$tool" render sphere.vq.exr --reflect refl.vq.exr --material fresnel --env "$data/studio.exr" "${cam[@]}" -o cpu.exr
"$tool" render sphere.vq.exr --reflect refl.vq.exr --material fresnel --env "$data/studio.exr" "${cam[@]}" -o gl.exr \
  --backend gl 2> /dev/null
p=$(psnr gl.exr cpu.exr)
at_least "$p" 50 || fail "VQ: GL image is $p dB from the CPU's, want >= 50"
# A dispersive object: three fields, one per channel, on the GPU as on the CPU.
for c in R G B; do
  "$tool" bake --sphere 0,0,0,1 --ior 1.45,1.5,1.6 --channel $c --st-res 8 --uv-res 32 -o disp-$c.exr --quiet
done
"$tool" render disp-R.exr disp-G.exr disp-B.exr --reflect refl.exr --material fresnel --env "$data/studio.exr" \
  "${cam[@]}" -o cpu.exr
"$tool" render disp-R.exr disp-G.exr disp-B.exr --reflect refl.exr --material fresnel --env "$data/studio.exr" \
  "${cam[@]}" -o gl.exr --backend gl 2> /dev/null
p=$(psnr gl.exr cpu.exr)
at_least "$p" 50 || fail "dispersion: GL image is $p dB from the CPU's, want >= 50"
# Near-field illumination: Ray4 codes in a captured illumination light field of six slabs, with
# the map as the fallback, on the GPU as on the CPU.
room=(--room -1.5,-0.6,-1.2,1.5,2,3.2 --wall-texture "$data/bricks.png" --floor-texture "$data/tiles.png")
"$tool" capture --bound 0,0,0,0.55 "${room[@]}" --st-res 4 --uv-res 8 -o illum.exr > /dev/null
"$tool" bake --sphere 0,0,0,0.5 --ior 1.5 --slab view:0.15,0.25,2.6,0.2 --st-res 4 --uv-res 32 --code ray4 \
  --illumination illum.exr -o ray4.exr --quiet
ncam=(--eye 0.15,0.25,2.6 --target 0,0,0 --fov 26 --size 64x64)
"$tool" render ray4.exr --illumination illum.exr --env "$data/studio.exr" "${ncam[@]}" -o cpu.exr
"$tool" render ray4.exr --illumination illum.exr --env "$data/studio.exr" "${ncam[@]}" -o gl.exr --backend gl 2> /dev/null
p=$(psnr gl.exr cpu.exr)
at_least "$p" 50 || fail "illumination: GL image is $p dB from the CPU's, want >= 50"
# and with the first surface's reflection, its rays looked up in the same light field
"$tool" bake --sphere 0,0,0,0.5 --ior 1.5 --slab view:0.15,0.25,2.6,0.2 --st-res 4 --uv-res 32 --code surface \
  -o surf.exr --quiet
for material in mirror fresnel; do
  "$tool" render ray4.exr --illumination illum.exr --material $material --surface surf.exr "${ncam[@]}" -o cpu.exr
  "$tool" render ray4.exr --illumination illum.exr --material $material --surface surf.exr "${ncam[@]}" -o gl.exr \
    --backend gl 2> /dev/null
  p=$(psnr gl.exr cpu.exr)
  at_least "$p" 50 || fail "illumination, $material: GL image is $p dB from the CPU's, want >= 50"
done
# glossy: the reflected rays read the illumination prefiltered with the lobe, on the GPU as on the CPU
"$tool" render ray4.exr --illumination illum.exr --material mirror --surface surf.exr --roughness 0.5 "${ncam[@]}" \
  -o cpu.exr 2> /dev/null
"$tool" render ray4.exr --illumination illum.exr --material mirror --surface surf.exr --roughness 0.5 "${ncam[@]}" \
  -o gl.exr --backend gl 2> /dev/null
p=$(psnr gl.exr cpu.exr)
at_least "$p" 50 || fail "illumination, glossy mirror: GL image is $p dB from the CPU's, want >= 50"
"$tool" render ray4.exr --illumination illum.exr --material mirror --surface surf.exr "${ncam[@]}" -o sharp.exr
q=$(psnr gl.exr sharp.exr)
awk -v q="$q" 'BEGIN { exit !(q < 45) }' || fail "illumination, glossy mirror: the GL image is the sharp one ($q dB)"
echo "tool.gl: all checks passed"
