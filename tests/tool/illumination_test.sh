#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# End-to-end tests of near-field illumination on the `lightslab` command line (the paper's
# section 4.1): capture a textured room around a glass sphere, bake Ray4 codes in the capture's
# slabs, render, and measure the render against the direct reference traced in the same room;
# then the refusals.
# Usage: illumination_test.sh <lightslab executable> <data dir> <scratch dir>
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
tool=$1 data=$2 work=$3
rm -rf "$work" && mkdir -p "$work" && cd "$work"
source "$here/common.sh"

# A room (open ceiling) around a glass sphere of radius 0.5 at the origin, bound 0.55.
room=(--room -1.5,-0.6,-1.2,1.5,2,3.2 --wall-texture "$data/bricks.png" --floor-texture "$data/tiles.png")
cam=(--eye 0.15,0.25,2.6 --target 0,0,0 --fov 26 --size 64x64)
psnr() { "$tool" compare "$1" "$2" | awk '$1 == "psnr_8bit" { print $2 }'; }

# capture: six slabs around the bound, one summary line, a self-describing file.
"$tool" capture --bound 0,0,0,0.55 "${room[@]}" --st-res 8 --uv-res 12 -o illum.exr > capture.txt
grep -qE '^captured 6 slab\(s\), 55296 samples, [0-9.]+ MiB in [0-9.]+ s \([0-9.]+ M lines/s\); wrote illum.exr$' capture.txt ||
  { cat capture.txt >&2; fail "capture: summary line"; }
ls -a | grep -q 'tmp' && fail "a temporary file was left behind"
"$tool" info illum.exr > info.txt
grep -q "code rgb, precision f16" info.txt || fail "capture: code/precision"
grep -q "illumination = box" info.txt && grep -q "bound = 0,0,0,0.550000012" info.txt || fail "capture: extra keys"

# bake --code ray4: codes in the capture's atlas; no ray leaving the sphere falls back.
"$tool" bake --sphere 0,0,0,0.5 --ior 1.5 --slab view:0.15,0.25,2.6,0.2 --st-res 6 --uv-res 48 --code ray4 \
  --illumination illum.exr -o ray4.exr > bake.txt
grep -qE '^  ray4 in 6 illumination slab\(s\): 0 of [1-9][0-9]* covered samples fell back' bake.txt ||
  { cat bake.txt >&2; fail "bake: fallback line"; }
"$tool" info ray4.exr > info4.txt
grep -q "code covered_ray4, precision f16" info4.txt || fail "bake: ray4 code"
grep -q "illumination = illum.exr" info4.txt && grep -q "illumination.slabs = 6" info4.txt || fail "bake: illumination keys"

# render against the reference in the same room. Measured (Debug build): 20.4 dB (8-bit PSNR);
# most of the error is the 8 x 12 capture's blur of the textures seen around the sphere.
"$tool" render ray4.exr --illumination illum.exr "${cam[@]}" -o lf.exr --repeat 2 > render.txt
grep -qE '^frame_ms [0-9.]+$' render.txt || fail "render --repeat prints frame_ms"
"$tool" reference --sphere 0,0,0,0.5 --ior 1.5 "${room[@]}" "${cam[@]}" -o ref.exr
p=$(psnr lf.exr ref.exr)
echo "near-field render vs reference: $p dB"
awk -v p="$p" 'BEGIN { exit !(p > 18.4) }' || fail "near-field render vs reference: $p dB, want > 18.4"
# The render shows this room: it is farther from the reference of a room with the textures swapped.
"$tool" reference --sphere 0,0,0,0.5 --ior 1.5 --room -1.5,-0.6,-1.2,1.5,2,3.2 --wall-texture "$data/tiles.png" \
  --floor-texture "$data/bricks.png" "${cam[@]}" -o other_ref.exr
q=$(psnr lf.exr other_ref.exr)
echo "near-field render vs the other room's reference: $q dB"
awk -v p="$p" -v q="$q" 'BEGIN { exit !(p > q + 3) }' || fail "the render is not closer to its own room ($p vs $q dB)"
# An f32 capture renders too (converted to f16); one at another resolution of the same slabs
# fits the same codes.
"$tool" capture --bound 0,0,0,0.55 "${room[@]}" --st-res 4 --uv-res 6 --precision f32 -o illum32.exr > /dev/null
"$tool" info illum32.exr | grep -q "precision f32" || fail "capture --precision f32"
"$tool" render ray4.exr --illumination illum32.exr "${cam[@]}" -o lf32.exr
[[ -s lf32.exr ]] || fail "render with an f32 illumination wrote nothing"

# Mirror and fresnel: the reflected rays leave the first surfaces of a surface field and are
# looked up in the same light field. Measured (Debug build): mirror 19.2 dB against the mirror
# reference of this room, 14.9 against the other room's, 15.3 for the refraction render;
# fresnel 20.9 dB against the fresnel reference (the refraction render 20.7: F is small here).
"$tool" bake --sphere 0,0,0,0.5 --ior 1.5 --slab view:0.15,0.25,2.6,0.2 --st-res 6 --uv-res 48 --code surface \
  -o surf.exr --quiet
"$tool" render ray4.exr --illumination illum.exr --material mirror --surface surf.exr "${cam[@]}" -o lf_m.exr
"$tool" reference --sphere 0,0,0,0.5 --ior 1.5 --material mirror "${room[@]}" "${cam[@]}" -o ref_m.exr
"$tool" reference --sphere 0,0,0,0.5 --ior 1.5 --material mirror --room -1.5,-0.6,-1.2,1.5,2,3.2 \
  --wall-texture "$data/tiles.png" --floor-texture "$data/bricks.png" "${cam[@]}" -o other_m.exr
m=$(psnr lf_m.exr ref_m.exr) mo=$(psnr lf_m.exr other_m.exr) mr=$(psnr lf.exr ref_m.exr)
echo "mirror render vs reference: $m dB (vs the other room's: $mo dB; the refraction render: $mr dB)"
at_least "$m" 17.5 || fail "mirror render vs reference: $m dB, want >= 17.5"
awk -v a="$m" -v b="$mo" -v c="$mr" 'BEGIN { exit !(a > b + 2.5 && a > c + 2.5) }' ||
  fail "the mirror render is not closer to the mirror reference of its room ($m dB; $mo, $mr)"
"$tool" render ray4.exr --illumination illum.exr --material fresnel --surface surf.exr "${cam[@]}" -o lf_f.exr \
  --repeat 2 > render_f.txt
grep -qE '^frame_ms [0-9.]+$' render_f.txt || fail "render --material fresnel --repeat prints frame_ms"
"$tool" reference --sphere 0,0,0,0.5 --ior 1.5 --material fresnel "${room[@]}" "${cam[@]}" -o ref_f.exr
f=$(psnr lf_f.exr ref_f.exr) fr=$(psnr lf.exr ref_f.exr)
echo "fresnel render vs reference: $f dB (the refraction render: $fr dB)"
at_least "$f" 19.0 || fail "fresnel render vs reference: $f dB, want >= 19"
awk -v a="$f" -v b="$fr" 'BEGIN { exit !(a > b + 0.1) }' || fail "fresnel render $f dB, not above the refraction's $fr"

# Highlights on the mirror, from an f16 and an f32 surface field (the f32 one is read once and
# converted to half for the reflected rays): the highlight shows, and both frames agree.
"$tool" bake --sphere 0,0,0,0.5 --ior 1.5 --slab view:0.15,0.25,2.6,0.2 --st-res 6 --uv-res 48 --code surface \
  --precision f32 -o surf32.exr --quiet
hl=(--highlight point:1,1.5,2.5,20 --lobe ggx:0.2)
"$tool" render ray4.exr --illumination illum.exr --material mirror --surface surf.exr "${hl[@]}" "${cam[@]}" -o lf_h16.exr
"$tool" render ray4.exr --illumination illum.exr --material mirror --surface surf32.exr "${hl[@]}" "${cam[@]}" -o lf_h32.exr
at_least "$(metric lf_h16.exr lf_m.exr max_error)" 0.2 || fail "render --illumination --highlight: no visible highlight"
h=$(metric lf_h32.exr lf_h16.exr psnr_8bit)
echo "mirror with highlights, f32 surface vs f16 surface: $h dB"
at_least "$h" 45 || fail "render --illumination --highlight: f32 and f16 surface fields differ ($h dB)"

# Glossy mirror (GGX 0.6): the illumination prefiltered with the lobe about each line (a finer
# capture of the same slabs: the 8 x 12 one blurs as much as the lobe), against the reference that
# integrates the lobe over the room at each first hit. Measured (Debug): 21.6 dB against the glossy
# reference, 17.8 against the sharp one; the sharp render 21.3 against the glossy reference.
"$tool" capture --bound 0,0,0,0.55 "${room[@]}" --st-res 12 --uv-res 16 -o illum_fine.exr > /dev/null
"$tool" render ray4.exr --illumination illum_fine.exr --material mirror --surface surf.exr --roughness 0.6 "${cam[@]}" \
  -o lf_g.exr 2> glossy.txt
grep -qE '^prefiltered the illumination with GGX 0.6 \(32 lobe rays per sample\) in [0-9.]+ s$' glossy.txt ||
  { cat glossy.txt >&2; fail "render --roughness with --illumination: the prefilter line"; }
"$tool" reference --sphere 0,0,0,0.5 --ior 1.5 --material mirror --roughness 0.6 "${room[@]}" "${cam[@]}" -o ref_g.exr
g=$(psnr lf_g.exr ref_g.exr) gs=$(psnr lf_g.exr ref_m.exr)
echo "glossy render vs glossy reference: $g dB (vs the sharp reference: $gs dB)"
at_least "$g" 20.5 || fail "glossy render vs glossy reference: $g dB, want >= 20.5"
awk -v a="$g" -v b="$gs" 'BEGIN { exit !(a > b + 2) }' || fail "the glossy render is not closer to the glossy reference ($g, $gs dB)"

# Refusals: one line on standard error, non-zero exit.
"$tool" bake --sphere 0,0,0,0.5 --ior 1.5 --st-res 4 --uv-res 16 -o dir3.exr --quiet
"$tool" capture --bound 0,0,0,0.58 "${room[@]}" --st-res 4 --uv-res 4 -o other.exr > /dev/null
expect_error 2 "needs --illumination" "$tool" bake --sphere 0,0,0,0.5 --code ray4 -o x.exr
expect_error 2 "only for --code ray4" "$tool" bake --sphere 0,0,0,0.5 --code dir3 --illumination illum.exr -o x.exr
expect_error 2 "does not contain" "$tool" capture --bound 0,0,0,0.7 "${room[@]}" -o x.exr
expect_error 2 "describe a --room" "$tool" reference --sphere 0,0,0,0.5 --env "$data/studio.exr" --wall-texture "$data/bricks.png" -o x.exr
expect_error 2 "not a side" "$tool" capture --bound 0,0,0,0.55 "${room[@]}" --open up -o x.exr
expect_error 2 "f16 or f32" "$tool" capture --bound 0,0,0,0.55 "${room[@]}" --precision unorm8 -o x.exr
expect_error 1 "not an illumination light field" "$tool" bake --sphere 0,0,0,0.5 --code ray4 --illumination dir3.exr -o x.exr
expect_error 1 "render it with --illumination" "$tool" render ray4.exr --env "$data/studio.exr" -o x.png
expect_error 1 "renders covered_ray4 fields" "$tool" render dir3.exr --illumination illum.exr -o x.png
expect_error 1 "another illumination" "$tool" render ray4.exr --illumination other.exr -o x.png
expect_error 2 "needs --surface" "$tool" render ray4.exr --illumination illum.exr --material fresnel -o x.png
expect_error 2 "--reflect is not used" "$tool" render ray4.exr --illumination illum.exr --material mirror --surface surf.exr \
  --reflect surf.exr -o x.png
expect_error 1 "needs a dense covered_surface" "$tool" render ray4.exr --illumination illum.exr --material mirror \
  --surface dir3.exr -o x.png
"$tool" bake --sphere 0,0,0,0.5 --mirror --slab view:0.15,0.25,2.6,0.2 --st-res 2 --uv-res 8 --code surface -o msurf.exr --quiet
expect_error 1 "render it with --material mirror" "$tool" render ray4.exr --illumination illum.exr --material fresnel \
  --surface msurf.exr -o x.png
[[ ! -e x.exr && ! -e x.png ]] || fail "a refused command wrote a file"
echo "illumination tests passed"
