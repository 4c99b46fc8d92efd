#!/usr/bin/env bash
# ctest cli_interruption: `capture` and `train` killed at a random moment leave nothing corrupt, and a rerun
# resumes or restarts cleanly (docs/reliability.md).
#
# capture (3 frames of data/demo's four videos, --overlay 2): one uninterrupted reference run, then four runs into
# one folder, killed at random points: in start-up or detection (SIGKILL), in triangulation to export (SIGKILL,
# a delay after keypoints2d.npz appears), in the overlay (SIGTERM, after its n-th image), anywhere (SIGINT). After each kill every output under its final name must be byte-identical to the reference's
# (outputs are written to a temporary name and renamed, so one that exists is complete) and anything else must be
# a named leftover (`<output>.tmp.<pid>`, `openpose.partial/`, `overlay.partial/`, motion's staging file).
# Then a rerun: after the second and third kill it resumes (`--from` the latest stage whose input is there),
# after the first and fourth it restarts; the folder must then hold exactly the reference's files, byte for byte
# (summary.json without its wall times, and without `input` / `ran` after a --from rerun).
# The first killed run starts over leftovers of the kind an interrupted run leaves, which the rerun must remove.
#
# train (the tiny preset on two AIST++ clips, a checkpoint every iteration): a reference run, then two runs killed
# just after a random checkpoint in the first and in the second half of the training (SIGKILL, SIGINT), each
# followed by `--resume`; what a kill leaves must be a whole checkpoint or none,
# and the resumed run's last.npz, best.npz and state.json must equal the reference's byte for byte (last.optim.pt is
# only checked to exist: LibTorch keys the optimiser state by parameter addresses, so its bytes differ per run).
#
# The delays come from a seed (printed; SKELFORMER_INTERRUPT_SEED=N repeats a run's kill times, the stages they hit
# vary with the machine's speed). Exit 77 (skip) without the detector models or data/demo (capture) and without
# ../shared/data/aist-smpl (train) when neither part can run.
# Usage: scripts/check_interruption.sh SKELFORMER_BINARY SHARED_DATA_DIR MODELS_DIR
set -euo pipefail
# Job control: without it a script's background jobs ignore SIGINT, and the SIGINT kill would do nothing.
set -m
bin="$1"
shared="$2"
models="$3"
root="$(cd "$(dirname "$0")/.." && pwd)"
demo="$root/data/demo"
aist="$shared/aist-smpl"
tmp="$(mktemp -d "${TMPDIR:-/tmp}/skelformer_interruption.XXXXXX")"
bg_pid=""   # the run in the background, ended with the script (a timeout must not leave it running)
trap '[ -z "$bg_pid" ] || kill -KILL "$bg_pid" 2>/dev/null || true; rm -rf "$tmp"' EXIT
export SKELFORMER_THREADS=1
seed="${SKELFORMER_INTERRUPT_SEED:-$(( $(date +%s) % 100000 ))}"
RANDOM=$seed
echo "seed $seed (SKELFORMER_INTERRUPT_SEED=$seed repeats these kill times)"
fail() { echo "FAIL: $*"; exit 1; }
now_ms() { date +%s%3N; }
ran_parts=0

# run_killed SIGNAL DELAY_MS CONDITION LOG COMMAND...: runs COMMAND, sends SIGNAL DELAY_MS after the start, or
# with CONDITION (a shell test, polled every 20 ms) DELAY_MS after it first holds, so that the kill follows the
# run's own progress whatever the machine's speed; sets `killed` (1 when the signal ended it, 0 when it had
# finished first) and `rc`.
run_killed() {
  local sig="$1" delay="$2" cond="$3" log="$4"
  shift 4
  "$@" >"$log" 2>&1 &
  local pid=$!
  bg_pid=$pid
  if [ -n "$cond" ]; then
    while ! eval "$cond" && kill -0 "$pid" 2>/dev/null; do sleep 0.02; done
  fi
  sleep "$(printf '%d.%03d' $((delay / 1000)) $((delay % 1000)))"
  kill -"$sig" "$pid" 2>/dev/null || true
  rc=0
  wait "$pid" 2>/dev/null || rc=$?
  killed=0
  if [ "$rc" -gt 128 ]; then killed=1
  elif [ "$rc" -ne 0 ]; then cat "$log"; fail "$* exited with $rc (not by the signal)"; fi
}

# watch_run DIR LOG PATH... -- COMMAND...: runs COMMAND, polling every 20 ms for each PATH (relative to DIR);
# sets seen[PATH] to the ms after the start at which it first existed (T when never) and T to the wall time.
declare -A seen
watch_run() {
  local dir="$1" log="$2"
  shift 2
  local paths=()
  while [ "$1" != -- ]; do paths+=("$1"); shift; done
  shift
  seen=()
  local t0
  t0=$(now_ms)
  "$@" >"$log" 2>&1 &
  local pid=$! p
  bg_pid=$pid
  while kill -0 "$pid" 2>/dev/null; do
    for p in "${paths[@]}"; do
      [ -z "${seen[$p]:-}" ] && [ -e "$dir/$p" ] && seen[$p]=$(( $(now_ms) - t0 ))
    done
    sleep 0.02
  done
  wait "$pid" || { cat "$log"; fail "the reference run failed: $*"; }
  T=$(( $(now_ms) - t0 ))
  for p in "${paths[@]}"; do [ -n "${seen[$p]:-}" ] || seen[$p]=$T; done
}

# A delay in ms, uniform in [FROM, TO).
random_delay() { echo $(( $1 + ($2 - $1) * RANDOM / 32768 )); }

# summary.json without the fields that legitimately differ: wall times, and with a --from rerun `input` and `ran`.
summary_filtered() {
  if [ "$2" = "full" ]; then grep -vE '"(seconds|ms_per_frame|ms_per_4_camera_frame)":' "$1"
  else grep -vE '"(seconds|ms_per_frame|ms_per_4_camera_frame|ran|input)":' "$1"; fi
}

have_numpy=0
/usr/bin/env python3 -c 'import numpy' 2>/dev/null && have_numpy=1

# ---------------------------------------------------------------- capture
if [ -f "$models/blazepose-detector.json" ] && [ -f "$demo/Calib_qualisys.toml" ] && [ -f "$demo/cam04.mp4" ]; then
  ran_parts=$((ran_parts + 1))
  run="$tmp/run"   # every run writes here (summary.json names the folder), the reference is moved aside
  cap=("$bin" capture --videos "$demo/cam01.mp4" "$demo/cam02.mp4" "$demo/cam03.mp4" "$demo/cam04.mp4"
       --calib "$demo/Calib_qualisys.toml" --models "$models" --frames 3 --overlay 2 --out "$run")
  # The reference, timed: when detection ends (keypoints2d.npz appears), when the export ends (motion.glb) and
  # the overlay starts, and the end; the kill windows follow from them.
  watch_run "$run" "$tmp/ref.log" keypoints2d.npz motion.glb -- "${cap[@]}"
  t_detect=${seen[keypoints2d.npz]} t_export=${seen[motion.glb]}
  mv "$run" "$tmp/ref"
  (cd "$tmp/ref" && find . -mindepth 1 | sort) >"$tmp/ref.list"
  echo "capture reference: $T ms (detection done at $t_detect ms, export at $t_export ms)," \
       "$(grep -c . "$tmp/ref.list") files and folders"

  # Leftovers of an interrupted run (the kinds remove_interrupted_leftovers knows) for the first run to meet.
  mkdir -p "$run/openpose.partial/cam01_json" "$run/overlay.partial"
  head -c 1000 "$tmp/ref/motion.npz" >"$run/motion.npz.tmp.99999"
  head -c 100 "$tmp/ref/keypoints3d.npz" >"$run/keypoints3d.npz.tmp.99998"
  cp "$tmp/ref/motion.npz" "$run/motion.npz.staged.npz"
  echo '{' >"$run/openpose.partial/cam01_json/cam01_000000000000_keypoints.json"

  # Kill points: start-up or detection (a delay from the start); triangulation, solve or export (a delay after
  # keypoints2d.npz appears); the overlay (a few ms after its n-th image of 8 appears); anywhere. The second and
  # third start from an empty folder, so that what they wait for is this run's file.
  n_png=$(random_delay 0 8)
  signals=(KILL KILL TERM INT)
  windows=("0 $t_detect" "0 $((t_export - t_detect))" "0 50" "0 $T")
  conds=("" "[ -e '$run/keypoints2d.npz' ]"
         "[ -d '$run/overlay.partial' ] && [ \$(ls '$run/overlay.partial' | grep -c 'png\$') -ge $n_png ]" "")
  where=("from the start" "after keypoints2d.npz" "after overlay image $n_png" "from the start")
  for q in 0 1 2 3; do
    sig=${signals[$q]}
    delay=$(random_delay ${windows[$q]})
    [ -z "${conds[$q]}" ] || rm -rf "$run"
    # The summary a previous (complete, perhaps --from) run left: a run killed before it removes it keeps it.
    rm -f "$tmp/prev_summary.json"
    [ ! -f "$run/summary.json" ] || cp "$run/summary.json" "$tmp/prev_summary.json"
    run_killed "$sig" "$delay" "${conds[$q]}" "$tmp/kill$q.log" "${cap[@]}"
    # What the killed run left: complete outputs (equal to the reference's) and named leftovers, nothing else.
    left="" complete=""
    while IFS= read -r e; do
      p="${e#./}"
      case "$p" in
        *.tmp.[0-9]*|openpose.partial|openpose.partial/*|overlay.partial|overlay.partial/*|motion.npz.staged.npz)
          left="$left $p"; continue ;;
      esac
      if [ -d "$run/$p" ]; then
        [ -d "$tmp/ref/$p" ] || fail "SIG$sig at $delay ms left a folder the reference lacks: $p"
        continue
      fi
      [ -f "$tmp/ref/$p" ] || fail "SIG$sig at $delay ms left a file the reference lacks: $p"
      if [ "$p" = summary.json ]; then
        cmp -s <(summary_filtered "$run/$p" full) <(summary_filtered "$tmp/ref/$p" full) ||
          { [ -f "$tmp/prev_summary.json" ] && cmp -s "$run/$p" "$tmp/prev_summary.json"; } ||
          fail "SIG$sig at $delay ms: summary.json differs from the reference's (and from the one there before)"
      else
        cmp -s "$run/$p" "$tmp/ref/$p" || fail "SIG$sig at $delay ms left $p differing from the reference's (half-written?)"
      fi
      if [ "$have_numpy" = 1 ] && [ "${p%.npz}" != "$p" ]; then
        python3 -c 'import sys, numpy; z = numpy.load(sys.argv[1]); [z[k] for k in z.files]' "$run/$p" ||
          fail "SIG$sig at $delay ms left $p, which numpy cannot load"
      fi
      complete="$complete $p"
    done < <(cd "$run" && find . -mindepth 1 | sort)
    # A folder output (openpose/, overlay/) is there whole or not at all.
    for d in openpose overlay; do
      if [ -d "$run/$d" ]; then diff -r "$run/$d" "$tmp/ref/$d" >/dev/null || fail "SIG$sig at $delay ms left $d/ incomplete"; fi
    done
    if [ -f "$run/summary.json" ]; then
      cmp -s <(cd "$run" && find . -mindepth 1 | sort) "$tmp/ref.list" || fail "summary.json written before the outputs"
    fi
    # The rerun: resume from the latest complete stage (after the second and third kill), or restart.
    from=full
    if [ "$q" = 1 ] || [ "$q" = 2 ]; then
      if [ -f "$run/motion.npz" ] && [ -f "$run/keypoints3d.npz" ]; then from=export
      elif [ -f "$run/keypoints3d.npz" ]; then from=solve
      elif [ -f "$run/keypoints2d.npz" ]; then from=triangulate; fi
    fi
    stage_list=$(for p in $complete; do case "$p" in openpose/*|overlay/*) ;; *) printf '%s ' "$p" ;; esac; done)
    left=$(for p in $left; do case "$p" in */*) ;; *) printf ' %s' "$p" ;; esac; done)
    echo "SIG$sig $delay ms ${where[$q]}: $([ $killed = 1 ] && echo killed || echo 'had finished'); complete: ${stage_list:-none}," \
         "leftovers:${left:- none}; rerun: $([ $from = full ] && echo restart || echo "--from $from")"
    if [ "$from" = full ]; then "${cap[@]}" >"$tmp/rerun$q.log" 2>&1 || { cat "$tmp/rerun$q.log"; fail "the rerun failed"; }
    else "${cap[@]}" --from "$from" >"$tmp/rerun$q.log" 2>&1 || { cat "$tmp/rerun$q.log"; fail "the --from $from rerun failed"; }
    fi
    cmp -s <(cd "$run" && find . -mindepth 1 | sort) "$tmp/ref.list" ||
      { diff <(cd "$run" && find . -mindepth 1 | sort) "$tmp/ref.list" || true; fail "after the rerun the folder's files differ from the reference's"; }
    while IFS= read -r e; do
      p="${e#./}"
      [ -f "$run/$p" ] || continue
      if [ "$p" = summary.json ]; then
        cmp -s <(summary_filtered "$run/$p" "$from") <(summary_filtered "$tmp/ref/$p" "$from") ||
          { diff <(summary_filtered "$run/$p" "$from") <(summary_filtered "$tmp/ref/$p" "$from") || true;
            fail "after the rerun summary.json differs from the reference's"; }
      else
        cmp -s "$run/$p" "$tmp/ref/$p" || fail "after the rerun $p differs from the reference's"
      fi
    done <"$tmp/ref.list"
  done
  echo "ok: capture, 4 interrupted runs, each rerun byte-identical to the reference"
else
  echo "skip capture: the detector models ($models) or data/demo ($demo) are absent"
fi

# ---------------------------------------------------------------- train
clip1="$aist/gBR_sBM_cAll_d04_mBR0_ch01.npz"
clip2="$aist/gBR_sBM_cAll_d04_mBR0_ch02.npz"
if [ -f "$clip1" ] && [ -f "$clip2" ]; then
  ran_parts=$((ran_parts + 1))
  train=("$bin" train --data "$clip1" --data "$clip2" --validation-clips '*_ch02' --config tiny --iterations 30
         --batch 16 --checkpoint-every 1 --validate-every 10 --validation-frames 64)
  t0=$(now_ms)
  "${train[@]}" --out "$tmp/tref" >"$tmp/tref.log" 2>&1 || { cat "$tmp/tref.log"; fail "the reference training failed"; }
  echo "train reference: $(( $(now_ms) - t0 )) ms"
  tsignals=(KILL INT)
  # Kill points: within the iteration after a random checkpoint of the first and of the second half (0 to 80 ms
  # after state.json says that iteration; an iteration takes about 80 ms, so some kills land in a checkpoint's
  # writing).
  iteration_of() { grep -o '"iteration": [0-9]*' "$1" 2>/dev/null | grep -o '[0-9]*$' || echo 0; }
  marks=("$(random_delay 1 15)" "$(random_delay 15 30)")
  for q in 0 1; do
    sig=${tsignals[$q]}
    out="$tmp/trun$q"
    delay=$(random_delay 0 80)
    run_killed "$sig" "$delay" "[ \$(iteration_of '$out/state.json') -ge ${marks[$q]} ]" "$tmp/tkill$q.log" \
      "${train[@]}" --out "$out"
    # A checkpoint is whole or absent: last.npz, last.optim.pt and state.json together, or a committed set still
    # in checkpoint.commit/ (the next start finishes moving it), never one file without the others.
    state=none
    if [ -f "$out/state.json" ] || [ -f "$out/last.npz" ] || [ -f "$out/last.optim.pt" ]; then
      for f in last.npz last.optim.pt state.json; do
        [ -f "$out/$f" ] || [ -f "$out/checkpoint.commit/$f" ] || fail "SIG$sig at $delay ms left a checkpoint without $f"
      done
      state="iteration $(grep -o '"iteration": [0-9]*' "$out/state.json" | grep -o '[0-9]*$')"
    fi
    for e in $(cd "$out" 2>/dev/null && ls -A); do
      case "$e" in
        last.npz|last.optim.pt|state.json|best.npz|checkpoint.next|checkpoint.commit|*.tmp.[0-9]*) ;;
        *) fail "SIG$sig at $delay ms left an unexpected $e" ;;
      esac
    done
    "${train[@]}" --out "$out" --resume >"$tmp/tresume$q.log" 2>&1 || { cat "$tmp/tresume$q.log"; fail "train --resume failed"; }
    resumed=$(grep -o 'resuming .* at iteration [0-9]*' "$tmp/tresume$q.log" | grep -o '[0-9]*$' || echo "- (started afresh)")
    echo "SIG$sig $delay ms after checkpoint ${marks[$q]}: $([ $killed = 1 ] && echo killed || echo 'had finished'); checkpoint left: $state;" \
         "--resume from iteration $resumed"
    for f in last.npz best.npz state.json; do
      cmp -s "$out/$f" "$tmp/tref/$f" || fail "after --resume $f differs from the uninterrupted run's"
    done
    [ -s "$out/last.optim.pt" ] || fail "after --resume last.optim.pt is missing"
    [ "$(cd "$out" && ls -A | sort | tr '\n' ' ')" = "best.npz last.npz last.optim.pt state.json " ] ||
      fail "after --resume $out holds $(cd "$out" && ls -A | tr '\n' ' ')"
  done
  echo "ok: train, 2 interrupted runs, each resumed to the uninterrupted run's checkpoint"
else
  echo "skip train: $aist is absent"
fi

if [ "$ran_parts" = 0 ]; then echo "skip: neither part could run"; exit 77; fi
