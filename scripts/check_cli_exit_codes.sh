#!/usr/bin/env bash
# ctest cli_exit_codes: the skelformer binary's exit codes and messages for usage errors and bad input.
#   0 help; 2 a usage error (unknown flag, missing or malformed value); 1 bad input (the message names it).
# Usage: scripts/check_cli_exit_codes.sh SKELFORMER_BINARY
set -uo pipefail
bin="$1"
tmp="$(mktemp -d "${TMPDIR:-/tmp}/skelformer_cli.XXXXXX")"
trap 'rm -rf "$tmp"' EXIT
fail=0
expect() {  # expect CODE TEXT -- ARGS...: exit code CODE and TEXT somewhere in stdout/stderr
  local code="$1" text="$2"
  shift 3
  local out rc
  out="$("$bin" "$@" 2>&1)"
  rc=$?
  if [ "$rc" != "$code" ] || ! grep -qF -- "$text" <<<"$out"; then
    echo "FAIL: skelformer $* -> exit $rc (expected $code), output lacks '$text':"
    echo "$out" | tail -5
    fail=1
  else
    echo "ok: skelformer $* -> $rc"
  fi
}
expect 0 "--solver" -- solve --help
expect 2 "--no-such-flag" -- solve --keypoints x.npz --out y.npz --no-such-flag
expect 2 "--out" -- solve --keypoints x.npz
expect 2 "--optim-iterations" -- solve --keypoints x.npz --out y.npz --optim-iterations many
expect 2 "--data" -- bench accuracy --out "$tmp/b"
expect 1 "$tmp/missing.npz" -- solve --keypoints "$tmp/missing.npz" --out "$tmp/o.npz"
printf 'not an npz' >"$tmp/junk.npz"
expect 1 "$tmp/junk.npz" -- solve --keypoints "$tmp/junk.npz" --out "$tmp/o.npz"
expect 1 "unknown solver 'vposer'" -- solve --keypoints "$tmp/junk.npz" --out "$tmp/o.npz" --solver vposer
expect 1 "$tmp/none.npz" -- solve --keypoints "$tmp/junk.npz" --out "$tmp/o.npz" --solver optim --prior "$tmp/none.npz"
[ ! -e "$tmp/o.npz" ] || { echo "FAIL: a failed solve left $tmp/o.npz"; fail=1; }
exit $fail
