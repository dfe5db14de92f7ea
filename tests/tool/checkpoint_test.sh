#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# End-to-end tests of `lightslab bake --checkpoint SECONDS` and `--resume`: a checkpointed bake
# gives the samples of a plain one and leaves no checkpoint; Ctrl-C saves a checkpoint that
# --resume finishes into the plain bake's field; --resume refuses a checkpoint of other options
# (leaving it as it was), a changed mesh file, and a missing checkpoint; --part bakes checkpoint
# too. (Each run of the tool costs about half a second to start in a Debug build: few runs.)
# Usage: checkpoint_test.sh <lightslab executable> <data dir> <scratch dir>
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
tool=$1 data=$2 work=$3
rm -rf "$work" && mkdir -p "$work" && cd "$work"
source "$here/common.sh"
# A field's samples (query of rays.txt) and header (info --json), once per file.
inspect() {
  [[ -e "$1.q" ]] && return 0
  "$tool" query "$1" < rays.txt > "$1.q"
  "$tool" info "$1" --json > "$1.json"
}
# The same samples, and the same header but for the statistics (whose seconds differ between
# runs) and the file name. The counts among the statistics are compared by same_stats.
same_field() {  # <a.exr> <b.exr> <what>
  inspect "$1"
  inspect "$2"
  cmp -s "$1.q" "$2.q" || fail "$3: the samples differ"
  grep -q ' hit$' "$1.q" || fail "$3: no ray hit the object"
  grep -q 'checkpoint' "$1.json" && fail "$3: the output holds checkpoint keys"
  grep -v -e '"stats\.' -e '"file":' "$1.json" | sed 's/,$//' > ha.txt
  grep -v -e '"stats\.' -e '"file":' "$2.json" | sed 's/,$//' > hb.txt
  cmp -s ha.txt hb.txt || { diff ha.txt hb.txt >&2 || true; fail "$3: the headers differ"; }
}
same_stats() {  # <a.exr> <b.exr> <what>: the counts agree
  for k in lines segments hits misses leaks bounce_limit; do
    local a b
    a=$(grep "\"stats.$k\"" "$1.json") b=$(grep "\"stats.$k\"" "$2.json")
    [[ -n "$a" && "$a" == "$b" ]] || fail "$3: stats.$k: '$a' vs '$b'"
  done
}
# Waits (up to 8 s) for the checkpoint file <f> while process <pid> runs, then sends it SIGINT
# (as Ctrl-C does) and returns its exit status in $rc.
interrupt_after_checkpoint() {  # <pid> <f>
  for _ in $(seq 1 400); do
    [[ -e "$2" ]] && break
    kill -0 "$1" 2> /dev/null || break
    sleep 0.02
  done
  [[ -e "$2" ]] || fail "no checkpoint $2 appeared"
  kill -INT "$1" 2> /dev/null || true
  set +e; wait "$1"; rc=$?; set -e
}
awk 'BEGIN { for (i = 0; i < 15; i++) for (j = 0; j < 15; j++) {
  x = -0.7 + 0.1 * i; y = -0.7 + 0.1 * j; printf "%g %g 5 %g %g -5\n", 0.2 * x, 0.2 * y, x - 0.2 * x, y - 0.2 * y } }' > rays.txt
small=(--sphere 0,0,0,1 --ior 1.5 --st-res 8 --uv-res 16)

# (a) A checkpoint after every chunk: the same field as a plain bake, no checkpoint left behind.
"$tool" bake "${small[@]}" -o plain.exr --quiet
"$tool" bake "${small[@]}" --checkpoint 0.0001 -o ckpt.exr > ckpt.txt
same_field ckpt.exr plain.exr "--checkpoint 0.0001"
same_stats ckpt.exr plain.exr "--checkpoint 0.0001"
[[ ! -e ckpt.exr.checkpoint.exr ]] || fail "the checkpoint was left behind"
ls -a | grep -q 'tmp' && fail "a temporary file was left behind"
grep -q "16384 lines" ckpt.txt || { cat ckpt.txt >&2; fail "the summary"; }
grep -q "resumed" ckpt.txt && fail "a fresh bake says it resumed"
# --part with --checkpoint bakes chunks within the part. A part file records no statistics, so
# the checkpointed part is byte for byte the plain one.
"$tool" bake "${small[@]}" --part 1/3 --checkpoint 0.0001 -o p1.exr --quiet
"$tool" bake "${small[@]}" --part 1/3 -o p1_plain.exr --quiet
cmp -s p1.exr p1_plain.exr || fail "--part with --checkpoint: the file differs from the plain part's"
[[ ! -e p1.exr.checkpoint.exr ]] || fail "the part's checkpoint was left behind"

# (b) Ctrl-C after the first checkpoint: exit 130 with the checkpoint; --resume finishes the bake.
# One thread for the interrupted runs: slower, so that the SIGINT lands while they bake (--threads
# does not change the samples, and the resumed bake uses all cores).
big=(--sphere 0,0,0,1 --ior 1.5 --st-res 32 --uv-res 24)
"$tool" bake "${big[@]}" -o big_plain.exr --quiet
"$tool" bake "${big[@]}" --checkpoint 0.0001 --threads 1 -o big.exr > /dev/null 2> int_err.txt &
interrupt_after_checkpoint $! big.exr.checkpoint.exr
[[ $rc == 130 ]] || { cat int_err.txt >&2; fail "the interrupted bake exited $rc, want 130"; }
grep -qE '^lightslab: interrupted; checkpoint saved to big\.exr\.checkpoint\.exr \([0-9]+ of 32 chunks\); rerun with --resume$' int_err.txt ||
  { cat int_err.txt >&2; fail "the interrupted bake's message"; }
[[ -e big.exr.checkpoint.exr && ! -e big.exr ]] || fail "after Ctrl-C: want the checkpoint and no output"
grep -aq "checkpoint.chunks" big.exr.checkpoint.exr || fail "the checkpoint records no chunks"
cp big.exr.checkpoint.exr saved_checkpoint.exr

# (c) --resume with other options is refused and leaves the checkpoint as it was.
expect_error 1 "\-\-ior differs" "$tool" bake "${big[@]/1.5/1.4}" --resume -o big.exr
grep -q "big.exr.checkpoint.exr" err.txt || fail "the refusal does not name the checkpoint"
expect_error 1 "\-\-uv-res differs" "$tool" bake --sphere 0,0,0,1 --ior 1.5 --st-res 32 --uv-res 16 --resume -o big.exr
cmp -s big.exr.checkpoint.exr saved_checkpoint.exr || fail "a refused --resume changed the checkpoint"
[[ ! -e big.exr ]] || fail "a refused --resume wrote the output"

# (b, continued) --resume finishes: the plain bake's field and statistics, the checkpoint removed.
"$tool" bake "${big[@]}" --resume -o big.exr > resume.txt
grep -qE "resumed from chunk [0-9]+ of 32" resume.txt || { cat resume.txt >&2; fail "the resumed bake's summary"; }
same_field big.exr big_plain.exr "a resumed bake"
same_stats big.exr big_plain.exr "a resumed bake"
[[ ! -e big.exr.checkpoint.exr ]] || fail "the checkpoint was left after --resume"

# (c, mesh) A checkpoint of a mesh bake is refused once the mesh file changes.
cp "$data/bunny.obj" bunny.obj
mesh=(--mesh bunny.obj --ior 1.5 --st-res 32 --uv-res 16)
"$tool" bake "${mesh[@]}" --checkpoint 0.0001 --threads 1 -o bunny.exr > /dev/null 2> int_err.txt &
interrupt_after_checkpoint $! bunny.exr.checkpoint.exr
[[ $rc == 130 && -e bunny.exr.checkpoint.exr ]] || { cat int_err.txt >&2; fail "mesh bake: exit $rc, want 130 and a checkpoint"; }
echo "# changed" >> bunny.obj
expect_error 1 "mesh file changed" "$tool" bake "${mesh[@]}" --resume -o bunny.exr
[[ -e bunny.exr.checkpoint.exr && ! -e bunny.exr ]] || fail "mesh bake: a refused --resume touched the files"

# (d) --resume without a checkpoint, and a bad interval.
expect_error 1 "no checkpoint" "$tool" bake "${small[@]}" --resume -o none.exr
expect_error 2 "checkpoint" "$tool" bake "${small[@]}" --checkpoint -1 -o none.exr
[[ ! -e none.exr ]] || fail "a refused bake wrote a file"
ls -a | grep -q 'tmp' && fail "a temporary file was left behind"
echo "checkpoint tests passed"
