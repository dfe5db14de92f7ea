#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Faults, end to end: the disk filling up while `lightslab` writes (RLIMIT_FSIZE through
# `ulimit -f`, with SIGXFSZ ignored, so write() fails with EFBIG as on a full disk), Ctrl-C in the
# middle of a bake, and the inputs the fuzzers found. Each must give one line on standard error
# naming the file, exit 1 (130 when interrupted), keep an existing output as it was and leave no
# temporary file behind.
# Usage: faults_test.sh <lightslab executable> <data dir> <scratch dir> <fuzz regressions dir>
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
tool=$1 data=$2 work=$3 regressions=$4
rm -rf "$work" && mkdir -p "$work" && cd "$work"
source "$here/common.sh"
# Runs a command with files limited to $1 KiB (a disk that is full past that).
disk_full() { local kib=$1; shift; (trap '' XFSZ; ulimit -f "$kib"; exec "$@"); }
only_files() {  # <expected names...>: the folder holds exactly these
  local have want
  have=$(ls -A | grep -v '^err.txt$' | sort | tr '\n' ' ')
  want=$(printf '%s\n' "$@" | sort | tr '\n' ' ')
  [[ "$have" == "$want" ]] || fail "files: have '$have', want '$want' (a temporary left behind?)"
}

# A small field to keep, and a bigger bake that cannot fit in 16 KiB.
"$tool" bake --sphere 0,0,0,1 --st-res 2 --uv-res 4 --quiet -o f.exr
cp f.exr f.orig
expect_error 1 "f.exr" disk_full 16 "$tool" bake --sphere 0,0,0,1 --st-res 16 --uv-res 32 --precision f32 --quiet -o f.exr
cmp -s f.exr f.orig || fail "bake on a full disk: the old field changed"
only_files f.exr f.orig

# The same for an image (render) and a VQ file (compress).
"$tool" render f.exr --env "$data/studio.exr" --size 8x8 -o img.exr
cp img.exr img.orig
expect_error 1 "img.exr" disk_full 16 "$tool" render f.exr --env "$data/studio.exr" --size 256x256 -o img.exr
cmp -s img.exr img.orig || fail "render on a full disk: the old image changed"
expect_error 1 "f.vq.exr" disk_full 2 "$tool" compress f.exr --codebook 8 --quiet -o f.vq.exr
only_files f.exr f.orig img.exr img.orig

# Ctrl-C in the middle of a bake (no checkpoint): exit 130, the old field as it was, nothing new.
"$tool" bake --sphere 0,0,0,1 --st-res 48 --uv-res 96 --threads 1 --quiet -o f.exr &
pid=$!
# A background job starts with SIGINT ignored, until the tool installs its handler: wait for it
# (SigCgt in /proc, bit 1 is SIGINT), then let the bake run a little.
for _ in $(seq 1 600); do
  caught=$(awk '/^SigCgt:/ { print $2 }' "/proc/$pid/status" 2> /dev/null || echo 0)
  (( (16#${caught:-0} & 2) != 0 )) && break
  sleep 0.05
done
sleep 0.3
kill -INT "$pid" 2> /dev/null || true
set +e; wait "$pid"; rc=$?; set -e
[[ $rc == 130 ]] || fail "an interrupted bake exited $rc, want 130"
cmp -s f.exr f.orig || fail "an interrupted bake changed the old field"
only_files f.exr f.orig img.exr img.orig

# Every input a fuzzer ever found is refused with one line naming the file.
for f in "$regressions"/field_file/* "$regressions"/vq_file/*; do
  [[ -f "$f" ]] || continue
  cp "$f" found.exr
  expect_error 1 "found.exr" "$tool" info found.exr
  expect_error 1 "found.exr" "$tool" query found.exr
  rm found.exr
done
echo "fault tests passed"
