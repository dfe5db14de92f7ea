# SPDX-License-Identifier: MIT
# Shared by the command-line test scripts (sourced after `set -euo pipefail`, in the scratch dir).
fail() { echo "FAIL: $*" >&2; exit 1; }
# metric <a> <b> <name>: lightslab compare's value `name` of image a against b ($tool: the executable)
metric() { "$tool" compare "$1" "$2" | awk -v m="$3" '$1 == m { print $2 }'; }
# at_least <a> <b>: whether the number a >= b
at_least() { awk -v a="$1" -v b="$2" 'BEGIN { exit !(a >= b) }'; }
# expect_error <expected exit> <pattern> <command...>: the command exits so, printing one line on
# standard error that contains the pattern.
expect_error() {
  local want=$1 pattern=$2; shift 2
  set +e; "$@" > /dev/null 2> err.txt; local rc=$?; set -e
  [[ $rc == "$want" ]] || { cat err.txt >&2; fail "'$*' exited $rc, want $want"; }
  [[ $(wc -l < err.txt) == 1 ]] || { cat err.txt >&2; fail "'$*' printed more than one error line"; }
  grep -q -- "$pattern" err.txt || { cat err.txt >&2; fail "'$*': message lacks '$pattern'"; }
}
