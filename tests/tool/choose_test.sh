#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# End-to-end tests of `lightslab bake --target-psnr / --max-mib / --max-frame-ms` (issue 8): the
# field configuration chosen from measured curves in bench/report's CSV layout. The curves here
# are synthetic, in the report's one-axis-at-a-time shape around the centre (f16, 16^2 x 128^2):
# errors that add in MSE, MSE = 0.04/st^2 + 4/uv^2 + q(precision) + k(code), so the predictions
# of the unmeasured combinations are exact and every expected choice below can be worked out.
# Then `lightslab capture --target-psnr ...`: the illumination (the environment map, or a light
# field's resolutions) chosen from the curves' illumination rows (scenes room_near and room_far).
# Usage: choose_test.sh <lightslab executable> <data dir> <scratch dir>
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
tool=$1 data=$2 work=$3
rm -rf "$work" && mkdir -p "$work" && cd "$work"
source "$here/common.sh"

# curves <st scale> <uv scale>: the report's rows (two views each) of scene sphere, and of scene
# bunny 3 dB worse; resolutions divided by the scales (the PSNRs stay those of the full sizes),
# plus a VQ row that must be ignored (tiny and perfect), and rows of the axes that are not the
# geometry curves: a material and a view slab claiming 99 dB (at the centre, and at the smallest
# field), and the illumination rows of room_near and room_far (the map; light fields of
# 6 x st^2 x uv^2 RGB half samples, their resolutions divided by the scales too).
curves() {
  awk -v ss="$1" -v us="$2" 'BEGIN {
    OFS = ","
    print "scene,hdri,camera,axis,config,code,precision,st,uv,vq_k,mib,bake_s,frame_ms,ref_ms,speedup,psnr_8bit,ssim,max_error," \
          "backend,material,slab,illumination,illum_st,illum_uv"
    q["f32"] = 0; q["f16"] = 1e-7; q["unorm16"] = 2e-7; q["unorm8"] = 2e-3
    b["f32"] = 4; b["f16"] = 2; b["unorm16"] = 2; b["unorm8"] = 1
    t["f32"] = 12; t["f16"] = 10; t["unorm16"] = 11; t["unorm8"] = 10.5
    k["direction3"] = 0; k["latlong"] = 2e-5; k["octahedral"] = 5e-5
    n = 0
    add("st", 8, 128, "f16", "direction3"); add("st", 16, 128, "f16", "direction3"); add("st", 24, 128, "f16", "direction3")
    add("uv", 16, 64, "f16", "direction3"); add("uv", 16, 128, "f16", "direction3"); add("uv", 16, 256, "f16", "direction3")
    add("precision", 16, 128, "f32", "direction3"); add("precision", 16, 128, "f16", "direction3")
    add("precision", 16, 128, "unorm16", "direction3"); add("precision", 16, 128, "unorm8", "direction3")
    add("code", 16, 128, "f16", "latlong"); add("code", 16, 128, "f16", "octahedral")
    for (s = 0; s < 2; ++s)
      for (cam = 0; cam < 2; ++cam)
        print (s ? "bunny" : "sphere"), "city", cam, "vq", "VQ K 256", "direction3", "f16", 16 / ss, 128 / us, 256, 0.01, 1, 1, 5, 5, 99, 1, 0,
              "cpu", "refract", "auto", "map", 0, 0
    for (cam = 0; cam < 2; ++cam) {
      print "sphere", "city", cam, "material", "mirror", "direction3", "f16", 16 / ss, 128 / us, 0, 72, 1, 1, 5, 5, 99, 1, 0,
            "cpu", "mirror", "auto", "map", 0, 0
      print "sphere", "city", cam, "slab", "view slab", "direction3", "unorm8", 8 / ss, 64 / us, 0, 0.01, 1, 1, 5, 5, 99, 1, 0,
            "cpu", "refract", "view", "map", 0, 0
    }
    illum("room_far", 0, 0, 38); illum("room_far", 8, 16, 33); illum("room_far", 16, 24, 35); illum("room_far", 24, 32, 36)
    illum("room_near", 0, 0, 17); illum("room_near", 8, 16, 22); illum("room_near", 16, 24, 26); illum("room_near", 24, 32, 29)
  }
  function illum(scene, ist, iuv, psnr,    lf, sst, suv, cam) {  # MiB: the 32 MiB field plus the light field
    lf = ist > 0; sst = ist / ss; suv = iuv / us
    for (cam = 0; cam < 2; ++cam)
      printf "%s,sky,%d,illumination,%s,%s,f16,16,128,0,%.6f,1.0,%.3f,12.0,1.0,%.6f,0.5,0.5,cpu,refract,auto,%s,%d,%d\n",
             scene, cam, lf ? "light field" : "map", lf ? "ray4" : "direction3", 32 + 36 * sst * sst * suv * suv / 1048576,
             lf ? 4.5 + ist / 16 : 2.5, psnr + (cam ? 0.5 : -0.5), lf ? "light_field" : "map", sst, suv
  }
  function add(axis, st, uv, p, c,    mse, psnr, bytes, ms, s, cam, sst, suv) {
    mse = 0.04 / (st * st) + 4 / (uv * uv) + q[p] + k[c]
    psnr = -10 * log(mse) / log(10)
    sst = st / ss; suv = uv / us
    bytes = (c == "direction3" ? 4 : 3) * b[p]
    ms = t[p] + (c == "direction3" ? 0 : c == "latlong" ? -3 : -2.5) + st / 8 + uv / 64
    for (s = 0; s < 2; ++s)
      for (cam = 0; cam < 2; ++cam)  # two views, 0.5 dB either side of the mean
        printf "%s,city,%d,%s,cfg,%s,%s,%d,%d,0,%.6f,1.0,%.3f,5.0,1.0,%.6f,0.9,0.1,cpu,refract,auto,map,0,0\n", (s ? "bunny" : "sphere"), cam,
               axis, c, p, sst, suv, sst * sst * suv * suv * bytes / 1048576, ms, psnr - 3 * s + (cam ? 0.5 : -0.5)
  }'
}
curves 1 1 > report.csv
curves 4 8 > tiny.csv
sphere=(--sphere 0,0,0,0.5 --ior 1.5)
choose_in() { local c=$1; shift; "$tool" bake "${sphere[@]}" --curves "$c" --dry-run "$@"; }  # choose_in <curves> <options...>
choose() { choose_in report.csv "$@"; }
want() {  # want <pattern> <file>
  grep -qE -- "$1" "$2" || { cat "$2" >&2; fail "$(basename "$2" .txt): want '$1'"; }
}

# An older CSV, without the material, slab and illumination columns and rows, reads the same; and
# other backends' rows (bench/report's backend column) are not the curves: a GL row claiming a
# perfect tiny field changes nothing.
{ grep -vE '^([^,]*,){3}(material|slab|illumination),' report.csv | cut -d, -f1-19
  echo "sphere,city,0,backend,GL,direction3,unorm8,8,64,0,0.01,1,1,5,5,99,1,0,gl"; } > old_gl.csv
choose_in old_gl.csv --target-psnr 20 > gl.txt
want '^chose --code dir3 --precision unorm8 --st-res 8 --uv-res 64: 24\.4[0-9] dB predicted' gl.txt

# A loose target: 8 bits and the smallest field (8^2 x 64^2 at unorm8: 1 MiB, 24.4 dB predicted).
choose --target-psnr 20 > loose.txt
[[ $(wc -l < loose.txt) == 1 ]] || { cat loose.txt >&2; fail "loose: one line"; }
want '^chose --code dir3 --precision unorm8 --st-res 8 --uv-res 64: 24\.4[0-9] dB predicted, 1\.000 MiB, ' loose.txt
want 'curves of scene sphere in report\.csv$' loose.txt
# A tight one: a bigger field at f16 (24^2 x 128^2, measured: 72 MiB, 35.04 dB; 16^2 x 256^2 would be 128 MiB).
choose --target-psnr 35 > tight.txt
want '^chose --code dir3 --precision f16 --st-res 24 --uv-res 128: 35\.04 dB measured \(worst view 34\.54 dB\), 72\.000 MiB' tight.txt
# A measured point: its mean over the views, and its worst view (the centre: 33.97 dB).
choose --target-psnr 33.9 --max-mib 40 > centre.txt
want '^chose --code dir3 --precision f16 --st-res 16 --uv-res 128: 33\.97 dB measured \(worst view 33\.47 dB\), 32\.000 MiB' centre.txt
# Cheapest in time: a coordinate code (lat-long: 3 ms faster than dir3), in its texcoord map.
choose --target-psnr 30 --cheapest time > fast.txt
want '^chose --code texcoord:lat_long --precision f16 --st-res 8 --uv-res 128: 30\.5[0-9] dB predicted, 6\.000 MiB, 10\.000 ms' fast.txt
# Out of reach: exit 1, naming the best PSNR the curves reach (f32, 24^2 x 256^2: 38.84 dB) ...
expect_error 1 'no configuration reaches --target-psnr 60 dB: the best .* reach is 38\.84 dB (direction3 f32 24^2 x 256^2' choose --target-psnr 60
# ... and within a memory limit, the best within it (f16 8^2 x 128^2, 8 MiB: 30.61 dB).
expect_error 1 'reaches --target-psnr 35 dB within --max-mib 10: .* reach there is 30\.61 dB' \
  choose --target-psnr 35 --max-mib 10
expect_error 1 'no configuration fits within --max-mib 0.5: the least memory .* is 1\.000 MiB' choose --max-mib 0.5
# A limit alone: the best PSNR within it.
choose --max-mib 10 > mib.txt
want '^chose --code dir3 --precision f16 --st-res 8 --uv-res 128: 30\.61 dB measured \(worst view 30\.11 dB\), 8\.000 MiB' mib.txt
choose --max-frame-ms 10.5 > ms.txt  # only coordinate codes are that fast here (dir3: 12 ms and up)
want '^chose --code texcoord:lat_long --precision f16 --st-res 8 --uv-res 128: ' ms.txt
# The curves' scene: the object's (sphere, above), another given, or the worst of all (suzanne is
# not in the curves: bunny's are 3 dB worse everywhere).
choose --target-psnr 20 --curves-scene bunny > bunny.txt
want '^chose --code dir3 --precision unorm8 --st-res 8 --uv-res 64: 21\.4[0-9] dB predicted.*scene bunny in ' bunny.txt
"$tool" bake --mesh "$data/suzanne.obj" --ior 1.5 --curves report.csv --target-psnr 30 --dry-run > all.txt
want 'curves of the worst of scenes bunny, sphere \(the curves hold no suzanne\)' all.txt
choose --target-psnr 30 --curves-scene bunny > bunny30.txt
[[ $(sed 's/; curves of.*//' all.txt) == $(sed 's/; curves of.*//' bunny30.txt) ]] || { cat all.txt bunny30.txt >&2; fail "worst of scenes: bunny's"; }
expect_error 1 "holds no scene 'teapot' (it holds bunny, sphere)" choose --target-psnr 20 --curves-scene teapot

# Bad arguments: exit 2, naming both options.
expect_error 2 '--target-psnr chooses .*: do not give --st-res with it' choose --target-psnr 20 --st-res 8
expect_error 2 '--max-mib chooses .*: do not give --precision with it' choose --max-mib 8 --precision f16
expect_error 2 'do not give --code with it' choose --max-frame-ms 8 --code dir3
expect_error 2 '--cheapest: .fast. is not memory or time' choose --target-psnr 20 --cheapest fast
expect_error 2 '--target-psnr: -3 must be a positive number' choose --target-psnr -3
expect_error 2 'give --target-psnr DB, --max-mib M or --max-frame-ms T' "$tool" bake "${sphere[@]}" --curves report.csv -o x.exr
expect_error 2 'bake: -o F.exr is required' "$tool" bake "${sphere[@]}" --curves report.csv --target-psnr 20
# Bad curves: exit 1.
expect_error 1 'missing.csv: cannot read the curves' choose_in missing.csv --target-psnr 20
head -c 40 report.csv > cut.csv
expect_error 1 "cut.csv: has no column" choose_in cut.csv --target-psnr 20
{ head -3 report.csv; echo "sphere,city,0,st,cfg,direction3,f16,8,xx,0,1,1,1,1,1,20,1,0,cpu,refract,auto,map,0,0"; } > bad.csv
expect_error 1 "bad.csv, line 4: uv 'xx' is not a number" choose_in bad.csv --target-psnr 20

# A real bake of the choice (the tiny curves: resolutions / 4 and / 8): 6^2 x 16^2 at f16.
"$tool" bake "${sphere[@]}" --curves tiny.csv --target-psnr 35 -o chosen.exr > bake.txt
want '^chose --code dir3 --precision f16 --st-res 6 --uv-res 16: 35\.04 dB measured' bake.txt
want '^  wrote chosen\.exr$' bake.txt
"$tool" info chosen.exr > info.txt
want 'code covered_direction3, precision f16' info.txt
want '\(s,t\) plane .* 6 x 6 samples' info.txt
want '\(u,v\) plane .* 16 x 16 samples' info.txt
want 'choice\.target_psnr = 35$' info.txt
want 'choice\.predicted_psnr = 35\.035$' info.txt
want 'choice\.curves = tiny\.csv$' info.txt
want 'choice\.scene = sphere$' info.txt
# A coordinate code, baked in its map.
"$tool" bake "${sphere[@]}" --curves tiny.csv --target-psnr 25 --cheapest time -o coords.exr > coords.txt
want '^chose --code texcoord:lat_long --precision f16 --st-res 2 --uv-res 8: 27\.90 dB predicted' coords.txt
"$tool" info coords.exr > info2.txt
want 'code covered_texcoord2, precision f16' info2.txt
want 'code = texcoord:lat_long$' info2.txt
# --quiet: no choice line either (--dry-run prints it all the same).
"$tool" bake "${sphere[@]}" --curves tiny.csv --max-mib 0.01 -o quiet.exr --quiet > quiet.txt
[[ ! -s quiet.txt ]] || { cat quiet.txt >&2; fail "bake --quiet printed"; }
"$tool" info quiet.exr | grep -q 'choice\.target_psnr = none$' || fail "--max-mib alone: choice.target_psnr none"

# capture --target-psnr: the illumination from the curves' illumination rows (the map, or a light
# field's --st-res and --uv-res), measured points only, per configuration the mean over the views.
room=(--bound 0,0,0,0.55 --room -1.5,-0.6,-1.2,1.5,2,3.2)
capture() { "$tool" capture "${room[@]}" --curves report.csv "$@"; }
# Distant surroundings: the map meets the target, so nothing is captured (exit 0, -o not written).
capture --curves-scene room_far --target-psnr 35 -o map.exr > map.txt
[[ $(wc -l < map.txt) == 1 ]] || { cat map.txt >&2; fail "map: one line"; }
want '^chose the environment map: 38\.00 dB measured \(worst view 37\.50 dB\), 32\.000 MiB, 2\.500 ms per frame; illumination curves of scene room_far in report\.csv; no illumination light field needed: bake --code dir3 and render with --env; nothing captured \(map\.exr not written\)$' map.txt
[[ ! -e map.exr ]] || fail "capture wrote map.exr though the map was chosen"
# Near surroundings: the smallest light field that reaches 21 dB (the map: 17 dB).
capture --curves-scene room_near --target-psnr 21 --dry-run > near.txt
want '^chose --st-res 8 --uv-res 16: 22\.00 dB measured \(worst view 21\.50 dB\), 32\.56[0-9] MiB, 5\.000 ms per frame; illumination curves of scene room_near in report\.csv$' near.txt
# By default the worst of the room scenes; a light field chosen without -o (nor --dry-run): exit 2.
set +e; capture --target-psnr 25 > worst.txt 2> err.txt; rc=$?; set -e
[[ $rc == 2 ]] && grep -q 'capture: -o I.exr is required: the curves chose a light field' err.txt || { cat err.txt >&2; fail "worst: exit $rc"; }
want '^chose --st-res 16 --uv-res 24: 26\.00 dB measured \(worst view 25\.50 dB\), 37\.06[0-9] MiB, 5\.500 ms per frame; illumination curves of the worst of scenes room_far, room_near \(the most demanding surroundings\) in report\.csv$' worst.txt
# Out of reach within the limit: the best PSNR there (16^2 x 24^2: 26 dB).
expect_error 1 'capture: no illumination reaches --target-psnr 30 dB within --max-mib 40: the best the illumination curves of the worst of scenes .* reach there is 26\.00 dB (light field 16^2 x 24^2, 37\.06[0-9] MiB)' \
  capture --target-psnr 30 --max-mib 40
expect_error 1 "report.csv holds no illumination rows of scene 'sphere' (the scenes with them: room_far, room_near)" \
  capture --target-psnr 20 --curves-scene sphere
expect_error 2 '--target-psnr chooses --st-res and --uv-res from the illumination curves: do not give --st-res with it' \
  capture --target-psnr 20 --st-res 8 -o x.exr
expect_error 2 'capture: --cheapest, --curves, --curves-scene and --dry-run choose a configuration: give --target-psnr' \
  capture -o x.exr
# A real capture of the choice (the tiny curves: light fields 4^2 x 3^2 and up), recorded.
"$tool" capture "${room[@]}" --curves tiny.csv --curves-scene room_near --target-psnr 25 -o illum.exr > capture.txt
want '^chose --st-res 4 --uv-res 3: 26\.00 dB measured' capture.txt
want '^captured 6 slab\(s\), 864 samples, .*; wrote illum\.exr$' capture.txt
"$tool" info illum.exr > info3.txt
want '\(s,t\) plane .* 4 x 4 samples' info3.txt
want '\(u,v\) plane .* 3 x 3 samples' info3.txt
want 'choice\.target_psnr = 25$' info3.txt
want 'choice\.measured_psnr = 26\.000$' info3.txt
want 'choice\.curves = tiny\.csv$' info3.txt
want 'choice\.scene = room_near$' info3.txt
echo "choose: all passed"
