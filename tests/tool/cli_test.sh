#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# End-to-end tests of the `lightslab` command line: bake, info, trace, query, parts + merge,
# render, compress (vector quantization) and the refusals.
# Usage: cli_test.sh <lightslab executable> <data dir> <scratch dir>
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
tool=$1 data=$2 work=$3
rm -rf "$work" && mkdir -p "$work" && cd "$work"
source "$here/common.sh"

# A sphere baked in the default auto slab.
"$tool" bake --sphere 0,0,0,1 --ior 1.5 --st-res 8 --uv-res 32 -o sphere.exr --quiet
[[ -s sphere.exr ]] || fail "bake wrote nothing"
ls -a | grep -q 'tmp' && fail "a temporary file was left behind"

# info: text and JSON name the code, the precision, the planes and the statistics.
"$tool" info sphere.exr > info.txt
grep -q "code covered_direction3, precision f16" info.txt || fail "info: code/precision missing"
grep -q "(s,t) plane z 1" info.txt || fail "info: st plane missing"
grep -q "8 x 8 samples" info.txt && grep -q "32 x 32 samples" info.txt || fail "info: resolutions missing"
grep -q "stats.segments" info.txt || fail "info: statistics missing"
"$tool" info sphere.exr --json > info.json
grep -q '"code": "covered_direction3"' info.json || fail "info --json: code"
grep -q '"resolution": \[32, 32\]' info.json || fail "info --json: uv resolution"
if command -v python3 >/dev/null; then python3 -m json.tool info.json > /dev/null || fail "info --json is not JSON"; fi

# Rays from a camera-like fan through the sphere, plus one that misses and one outside the slab.
awk 'BEGIN { for (i = 0; i < 15; i++) for (j = 0; j < 15; j++) {
  x = -0.7 + 0.1 * i; y = -0.7 + 0.1 * j; printf "%g %g 5 %g %g -5\n", 0.2 * x, 0.2 * y, x - 0.2 * x, y - 0.2 * y } }' > rays.txt
echo "1.1 0 5 0 0 -1" >> rays.txt   # misses the sphere, inside the slab
echo "0 0 5 1 0 -0.2" >> rays.txt   # far outside the slab's angle
"$tool" trace --sphere 0,0,0,1 --ior 1.5 < rays.txt > traced.txt
"$tool" query sphere.exr < rays.txt > queried.txt
[[ $(wc -l < traced.txt) == $(wc -l < rays.txt) ]] || fail "trace: one line per ray"
[[ $(wc -l < queried.txt) == $(wc -l < rays.txt) ]] || fail "query: one line per ray"
tail -n 2 traced.txt | head -n 1 | grep -q ' miss$' || fail "trace: miss"
tail -n 2 queried.txt | head -n 1 | grep -q ' miss$' || fail "query: miss"
tail -n 1 queried.txt | grep -q ' outside$' || fail "query: outside"
head -n 1 queried.txt | grep -q '^nan nan nan ' || fail "query: a direction code prints no origin"
# Where both hit, the looked-up direction is close to the traced one (mean angle, radians; this
# small field includes silhouette rays: the accuracy itself is tested in tests/embree).
paste -d ' ' traced.txt queried.txt | awk '
  $7 == "hit" && $14 == "hit" { d = $4*$11 + $5*$12 + $6*$13; if (d > 1) d = 1; a = atan2(sqrt(1 - d*d), d); s += a; n++ }
  END { if (n < 150) { print "too few hits: " n; exit 1 } m = s / n; print "query vs trace: mean " m " rad over " n " rays";
        if (m > 0.06) exit 1 }' || fail "query is far from trace"

# Parts merge into the single bake, byte for byte.
for i in 0 1 2; do
  "$tool" bake --sphere 0,0,0,1 --ior 1.5 --st-res 8 --uv-res 32 --part $i/3 -o part$i.exr --quiet
done
"$tool" info part1.exr | grep -q "part 1 of 3" || fail "info: part"
"$tool" query part1.exr < rays.txt 2> err.txt && fail "query accepted a part file"
"$tool" merge part0.exr part1.exr part2.exr -o merged.exr > /dev/null
"$tool" bake --sphere 0,0,0,1 --ior 1.5 --st-res 8 --uv-res 32 -o whole.exr --quiet
# The statistics' timing differs between runs; compare the samples through query instead of bytes.
"$tool" query merged.exr < rays.txt > q_merged.txt
"$tool" query whole.exr < rays.txt > q_whole.txt
cmp -s q_merged.txt q_whole.txt || fail "merged parts differ from the single bake"
"$tool" merge part0.exr part2.exr -o bad.exr 2> err.txt && fail "merge accepted a missing part"
[[ ! -e bad.exr ]] || fail "a failed merge left a file"

# The reflection code: first-surface mirror directions.
"$tool" bake --sphere 0,0,0,1 --ior 1.5 --code reflection --st-res 8 --uv-res 32 -o refl.exr --quiet
"$tool" info refl.exr | grep -q "code covered_reflection" || fail "reflection code"
"$tool" query refl.exr < rays.txt > q_refl.txt
# A ray along -z through the centre reflects straight back.
echo "0 0 5 0 0 -1" | "$tool" query refl.exr | awk '{ if ($7 != "hit" || $6 < 0.99) exit 1 }' || fail "reflection query"

# Dispersion: one field per channel, each with its own index.
"$tool" bake --sphere 0,0,0,1 --ior 1.45,1.5,1.55 --channel R --st-res 4 --uv-res 16 -o red.exr --quiet
"$tool" info red.exr | grep -q "channel = 0" || fail "--channel R not recorded"
"$tool" bake --sphere 0,0,0,1 --ior 1.45,1.5,1.55 --channel B --st-res 4 --uv-res 16 -o blue.exr --quiet
echo "0.5 0 5 0 0 -1" | "$tool" query red.exr > r.txt
echo "0.5 0 5 0 0 -1" | "$tool" query blue.exr > b.txt
# The blue channel (higher index) bends more: its outgoing x component is more negative.
paste -d ' ' r.txt b.txt | awk '{ if (!($4 > $11)) exit 1 }' || fail "dispersion: blue should bend more than red"

# render, reference and compare: the two-pass render of the baked sphere against the direct trace.
cam=(--size 64x64 --eye 0.1,0.05,4 --fov 35)
"$tool" render sphere.exr --reflect refl.exr --material fresnel --env "$data/studio.exr" "${cam[@]}" -o lf.exr --repeat 3 > render.txt
grep -qE '^frame_ms [0-9.]+$' render.txt || fail "render --repeat prints frame_ms"
"$tool" reference --sphere 0,0,0,1 --ior 1.5 --material fresnel --env "$data/studio.exr" "${cam[@]}" -o ref.exr --repeat 2 > reference.txt
grep -qE '^frame_ms [0-9.]+$' reference.txt || fail "reference --repeat prints frame_ms"
"$tool" reference --sphere 0,0,0,1 --ior 1.5 --env "$data/studio.exr" "${cam[@]}" --spp 4 -o ref4.exr
[[ -s ref4.exr ]] || fail "reference --spp 4 wrote nothing"
"$tool" render sphere.exr --env "$data/studio.exr" "${cam[@]}" -o lf.png
[[ -s lf.png ]] || fail "render wrote no PNG"
"$tool" compare lf.exr ref.exr > cmp.txt
[[ $(wc -l < cmp.txt) == 6 ]] || fail "compare prints six metrics"
awk '$1 == "psnr_8bit" { if ($2 < 10) exit 1 } $1 == "ssim" { if ($2 < 0.3 || $2 > 1) exit 1 }' cmp.txt || fail "compare: implausible metrics"
"$tool" compare ref.exr ref.exr | grep -q '^psnr_8bit inf$' || fail "compare of an image with itself"
"$tool" compare lf.exr lf.png > /dev/null || fail "compare EXR against PNG"

# Coordinate codes: a cube-map code, rendered after the lat-long environment is resampled into a
# cube map, agrees with the direction-coded render; three per-channel fields render a dispersive sphere.
"$tool" bake --sphere 0,0,0,1 --ior 1.5 --st-res 8 --uv-res 32 --code texcoord:cube_map -o cube.exr --quiet
"$tool" info cube.exr | grep -q "code = texcoord:cube_map" || fail "texcoord code not recorded"
"$tool" render cube.exr --env "$data/studio.exr" "${cam[@]}" -o cube_lf.exr
"$tool" render sphere.exr --env "$data/studio.exr" "${cam[@]}" -o dir_lf.exr
"$tool" compare cube_lf.exr dir_lf.exr | awk '$1 == "psnr_8bit" { if ($2 < 35) exit 1 }' || fail "cube-map codes differ from direction codes"
"$tool" bake --sphere 0,0,0,1 --ior 1.45,1.5,1.55 --channel G --st-res 4 --uv-res 16 -o green.exr --quiet
"$tool" render red.exr green.exr blue.exr --env "$data/studio.exr" "${cam[@]}" -o disp.exr
[[ -s disp.exr ]] || fail "dispersive render wrote nothing"

# A view slab: more accurate for a camera in its region than the all-round automatic slab.
"$tool" bake --sphere 0,0,0,1 --ior 1.5 --st-res 8 --uv-res 32 --slab view:0,0,4,0.2 -o view.exr --quiet
"$tool" render view.exr --env "$data/studio.exr" "${cam[@]}" -o view_lf.exr
"$tool" reference --sphere 0,0,0,1 --ior 1.5 --env "$data/studio.exr" "${cam[@]}" -o refr_ref.exr
"$tool" compare view_lf.exr refr_ref.exr | awk '$1 == "psnr_8bit" { print $2 }' > view_psnr.txt
"$tool" compare dir_lf.exr refr_ref.exr | awk '$1 == "psnr_8bit" { print $2 }' > auto_psnr.txt
awk -v a="$(cat auto_psnr.txt)" '{ if (!($1 > a)) exit 1 }' view_psnr.txt || fail "view slab not better than auto ($(cat view_psnr.txt) vs $(cat auto_psnr.txt))"

# Glossy reflection: the reflection part reads the environment prefiltered with a GGX lobe; the
# light field agrees with the reference given the same roughness, and differs from the sharp one.
"$tool" render sphere.exr --reflect refl.exr --material fresnel --roughness 0.5 --env "$data/studio.exr" "${cam[@]}" -o glossy.exr
"$tool" reference --sphere 0,0,0,1 --ior 1.5 --material fresnel --roughness 0.5 --env "$data/studio.exr" "${cam[@]}" -o glossy_ref.exr
"$tool" compare glossy.exr glossy_ref.exr | awk '$1 == "psnr_8bit" { if ($2 < 12) exit 1 }' || fail "glossy render vs glossy reference"
"$tool" compare glossy.exr lf.exr | awk '$1 == "rmse" { if ($2 < 0.01) exit 1 }' || fail "roughness changed nothing"

# A mesh, a box of six slabs, and 8-bit codes.
"$tool" bake --mesh "$data/bunny.obj" --ior 1.5 --slab box --st-res 4 --uv-res 16 --precision unorm8 -o bunny.exr > bake.txt
grep -q "6 slab(s)" bake.txt || fail "box slabs"
grep -q "leaks" bake.txt || fail "bake summary"
"$tool" info bunny.exr | grep -q "precision unorm8" || fail "unorm8"

# Vector quantization (the paper's section 5): compress, then info, query and render straight
# from the VQ file. A small codebook is lossy: 64 codewords for the 4096 blocks of this small
# field, whose directions change much from one sample to the next, are off by about 0.15 rad on
# average (random directions would be off by about 1.5; the compression's accuracy on real
# fields is measured in bench/vq_bench); the lossless case below is exact.
"$tool" compress sphere.exr --codebook 64 --seed 7 --iterations 4 -o sphere.vq.exr > compress.txt 2> compress_err.txt
grep -qE '^slab 0: codebook 64, 4096 blocks, [0-9]+ zero blocks, [0-9]+ training blocks, [1-4] iteration\(s\), distortion [0-9.e+-]+ seeded -> [0-9.e+-]+ last, encode distortion [0-9.e+-]+, exhaustive search, train [0-9.]+ s, encode [0-9.]+ s, memory 512.0 KiB dense -> [0-9.]+ KiB vq \(ratio [0-9.]+\)$' compress.txt || { cat compress.txt >&2; fail "compress: slab line"; }
# the blocks where every ray missed the sphere go to the zero codeword; every other block is trained on
zero_blocks=$(sed -nE 's/^slab 0: .*, ([0-9]+) zero blocks, ([0-9]+) training blocks.*/\1 \2/p' compress.txt)
read -r nz nt <<<"$zero_blocks"
((nz > 0 && nz + nt == 4096)) || fail "compress: $nz zero blocks and $nt training blocks, not 4096 together"
grep -qE '^file [0-9.]+ KiB -> [0-9.]+ KiB \(ratio [0-9.]+\); index coding slab 0 zstd(-planes)? \([0-9.]+ (B|KiB) of stream\)$' compress.txt || { cat compress.txt >&2; fail "compress: file sizes"; }
grep -q "converted" compress.txt && fail "compress converted an f16 field"
for stage in seeding training encoding; do grep -q "slab 0 \[1/1\] $stage" compress_err.txt || fail "compress: no '$stage' line on stderr"; done
"$tool" info sphere.vq.exr > vq_info.txt
grep -q "code covered_direction3, precision f16" vq_info.txt || fail "info (VQ): code/precision"
grep -qE "storage vq: blocks of 2 x 2 x 2 x 2 samples \(u, v, s, t\), 16-bit indices; index coding slab 0 zstd(-planes)? \(" vq_info.txt || fail "info (VQ): storage"
grep -q "codebook 64 codewords, 4096 blocks" vq_info.txt || fail "info (VQ): codebook"
grep -q "stats.segments" vq_info.txt || fail "compress did not keep the field's info"
grep -q "storage" info.txt && fail "info (dense) prints a VQ storage line"
"$tool" info sphere.vq.exr --json > vq_info.json
grep -q '"storage": "vq"' vq_info.json && grep -q '"codebook_sizes": \[64\]' vq_info.json || fail "info --json (VQ)"
if command -v python3 >/dev/null; then python3 -m json.tool vq_info.json > /dev/null || fail "info --json (VQ) is not JSON"; fi
"$tool" query sphere.vq.exr < rays.txt > q_vq.txt
# The index coding changes the file, not the field: every coding queries the same.
for coding in atlas zstd zstd-planes; do
  "$tool" compress sphere.exr --codebook 64 --seed 7 --iterations 4 --index-coding $coding --zstd-level 3 --quiet -o "sphere.$coding.exr"
  "$tool" info "sphere.$coding.exr" --json | grep -q "\"index_codings\": \[\"$coding\"\]" || fail "compress --index-coding $coding: info"
  "$tool" query "sphere.$coding.exr" < rays.txt > "q_$coding.txt"
  cmp -s q_vq.txt "q_$coding.txt" || fail "query of a VQ file with index coding $coding differs"
done
[[ $(stat -c %s sphere.zstd.exr) -lt $(stat -c %s sphere.atlas.exr) ]] || fail "zstd index coding is not smaller than the atlas"
expect_error 2 "is not auto, atlas, zstd or zstd-planes" "$tool" compress sphere.exr --codebook 4 --index-coding lz4 -o x.exr
expect_error 2 "--zstd-level: 23 is not in" "$tool" compress sphere.exr --codebook 4 --zstd-level 23 -o x.exr
[[ $(wc -l < q_vq.txt) == $(wc -l < rays.txt) ]] || fail "query (VQ): one line per ray"
tail -n 1 q_vq.txt | grep -q ' outside$' || fail "query (VQ): outside"
paste -d ' ' queried.txt q_vq.txt | awk '
  $7 == "hit" && $14 == "hit" { d = $4*$11 + $5*$12 + $6*$13; if (d > 1) d = 1; a = atan2(sqrt(1 - d*d), d); s += a; n++ }
  $7 != $14 { diff++ }
  END { if (n < 150) { print "too few hits: " n; exit 1 } m = s / n; print "query VQ vs dense: mean " m " rad over " n " rays, " diff + 0 " statuses differ";
        if (m > 0.25 || diff > 10) exit 1 }' || fail "VQ query is far from the dense one"
# A codebook as large as the field's block count ((s,t) 4x4, (u,v) 16x16: 256 blocks) holds every
# block: the VQ file is lossless, its lookups identical to the dense file's.
"$tool" compress red.exr --codebook 1000 -o red.vq.exr > compress_red.txt 2> /dev/null
grep -q "codebook 256 (--codebook 1000, but the slab has 256 blocks)" compress_red.txt || fail "compress: codebook not clamped to the blocks"
grep -oE 'encode distortion [0-9.e+-]+' compress_red.txt | awk '{ if ($3 > 1e-12) exit 1 }' || fail "compress: a full codebook is not lossless"
"$tool" query red.exr < rays.txt > q_red.txt
"$tool" query red.vq.exr < rays.txt > q_red_vq.txt
cmp -s q_red.txt q_red_vq.txt || fail "query of a lossless VQ file differs from the dense file's"
"$tool" render red.exr --env "$data/studio.exr" "${cam[@]}" -o red_lf.exr
"$tool" render red.vq.exr --env "$data/studio.exr" "${cam[@]}" -o red_vq_lf.exr
"$tool" compare red_vq_lf.exr red_lf.exr | grep -q '^psnr_8bit inf$' || fail "render of a lossless VQ file differs from the dense one"
# Rendering a lossy VQ geometry and reflection field pair, and a VQ cube-map code field: held to
# the bound the dense render of these small fields is held to against the direct trace (the
# dense renders reach about 15.5 dB, the VQ ones about 12).
"$tool" compress refl.exr --codebook 64 --search pruned --verify 100 -o refl.vq.exr > compress_refl.txt 2> /dev/null
grep -q "pruned search.*verify 100 blocks" compress_refl.txt || fail "compress --search pruned --verify"
"$tool" render sphere.vq.exr --reflect refl.vq.exr --material fresnel --env "$data/studio.exr" "${cam[@]}" -o vq_lf.exr
"$tool" compare vq_lf.exr ref.exr | awk '$1 == "psnr_8bit" { print "render VQ vs reference: " $2 " dB"; if ($2 < 10) exit 1 }' || fail "VQ render vs reference"
"$tool" compress cube.exr --codebook 32 --iterations 2 --quiet -o cube.vq.exr > quiet.txt 2>&1
[[ ! -s quiet.txt ]] || fail "compress --quiet printed something"
"$tool" render cube.vq.exr --env "$data/studio.exr" "${cam[@]}" -o cube_vq_lf.exr
"$tool" compare cube_vq_lf.exr refr_ref.exr | awk '$1 == "psnr_8bit" { if ($2 < 10) exit 1 }' || fail "VQ cube-map render vs reference"
# Other precisions are converted to f16 (and say so); every slab of a box is compressed.
"$tool" compress bunny.exr --codebook 16 -o bunny.vq.exr > compress_bunny.txt 2> /dev/null
grep -q "converted unorm8 samples to f16" compress_bunny.txt || fail "compress: conversion not reported"
[[ $(grep -c '^slab [0-5]: codebook 16,' compress_bunny.txt) == 6 ]] || fail "compress: one line per slab"
"$tool" info bunny.vq.exr | grep -q "vq.source_precision = unorm8" || fail "compress: source precision not recorded"

# Refusals: one line on standard error, non-zero exit.
expect_error 2 "exactly one of" "$tool" bake --ior 1.5 -o x.exr
expect_error 2 "excludes" "$tool" bake --sphere 0,0,0,1 --mesh "$data/bunny.obj" -o x.exr
expect_error 2 "not a finite number" "$tool" bake --sphere 0,0,zero,1 -o x.exr
expect_error 2 "precision" "$tool" bake --sphere 0,0,0,1 --precision f64 -o x.exr
expect_error 2 "part" "$tool" bake --sphere 0,0,0,1 --part 3/3 -o x.exr
expect_error 2 "st-res" "$tool" bake --sphere 0,0,0,1 --st-res 0 -o x.exr
expect_error 2 "slab" "$tool" bake --sphere 0,0,0,1 --slab sideways -o x.exr
expect_error 2 "channel" "$tool" bake --sphere 0,0,0,1 --channel UV -o x.exr
expect_error 1 "nothing.obj" "$tool" bake --mesh nothing.obj -o x.exr
expect_error 1 "line 2" sh -c "printf '0 0 5 0 0 -1\n1 2 three\n' | '$tool' trace --sphere 0,0,0,1"
head -c 2000 sphere.exr > truncated.exr
expect_error 1 "truncated.exr" "$tool" info truncated.exr
expect_error 1 "truncated.exr" "$tool" query truncated.exr
expect_error 1 "missing.exr" "$tool" info missing.exr
expect_error 2 "needs --reflect" "$tool" render sphere.exr --material fresnel --env "$data/studio.exr" -o x.png
expect_error 1 "covered_direction3 or covered_texcoord2" "$tool" render refl.exr --env "$data/studio.exr" -o x.png
expect_error 2 "three" "$tool" render sphere.exr sphere.exr --env "$data/studio.exr" -o x.png
expect_error 1 "must agree" "$tool" render sphere.exr cube.exr refl.exr --env "$data/studio.exr" -o x.png
expect_error 2 "texcoord:MAP" "$tool" bake --sphere 0,0,0,1 --code texcoord:mercator -o x.exr
expect_error 2 "spp" "$tool" reference --sphere 0,0,0,1 --env "$data/studio.exr" --spp 0 -o x.exr
expect_error 2 "roughness" "$tool" render sphere.exr --roughness 1.5 --env "$data/studio.exr" -o x.png
expect_error 2 "material" "$tool" render sphere.exr --material glossy --env "$data/studio.exr" -o x.png
expect_error 2 ".exr, .png" "$tool" render sphere.exr --env "$data/studio.exr" -o x.tiff
expect_error 1 "64x64" "$tool" compare lf.exr "$data/studio.exr"
expect_error 2 "codebook: 0 is not between 1 and 65536" "$tool" compress sphere.exr --codebook 0 -o x.exr
expect_error 2 "codebook: 65537 is not between 1 and 65536" "$tool" compress sphere.exr --codebook 65537 -o x.exr
expect_error 2 "codebook: 'many' is not a whole number" "$tool" compress sphere.exr --codebook many -o x.exr
expect_error 2 "block" "$tool" compress sphere.exr --codebook 4 --block 4 -o x.exr
expect_error 1 "VQ file already" "$tool" compress sphere.vq.exr --codebook 4 -o x.exr
expect_error 1 "missing.exr" "$tool" compress missing.exr --codebook 4 -o x.exr
expect_error 1 "merge the parts first" "$tool" compress part1.exr --codebook 4 -o x.exr
expect_error 1 "both dense or both VQ" "$tool" render sphere.vq.exr --reflect refl.exr --material fresnel --env "$data/studio.exr" -o x.png
expect_error 1 "dispersive render must be dense" "$tool" render red.vq.exr green.exr blue.exr --env "$data/studio.exr" -o x.png
[[ ! -e x.exr ]] || fail "a refused bake wrote a file"
echo "cli tests passed"
