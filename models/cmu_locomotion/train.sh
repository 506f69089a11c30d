#!/usr/bin/env bash
# Train, continue and snapshot the bundled motion synthesizer (README.md beside this file).
#
#   models/cmu_locomotion/train.sh start      restore the live jobs if missing, train in the background
#   models/cmu_locomotion/train.sh run        the same in the foreground
#   models/cmu_locomotion/train.sh snapshot   copy what synthesis and resume need into this folder
#   models/cmu_locomotion/train.sh status     the live jobs' last progress lines
#   models/cmu_locomotion/train.sh restore    only restore the live jobs if missing
#
# The live job folders are $LIVE/{clips,kinematic,control} (default ../rfc_jobs/cmu_locomotion
# beside the repository: outside any repo, so logs and temporary files never get committed);
# $LIVE/clips is restored from $MOCAP (default ../shared/mocap/cmu_locomotion), never from here.
# When $LIVE has no kinematic model (a new machine), it is restored from this folder's
# snapshot, and the control policy resumes from the snapshot's checkpoint; with no snapshot
# at all both stages start from scratch. Budgets are totals over every resume:
# KINEMATIC_MINUTES (CVAE, default 10) and CONTROL_MINUTES (default 600). MODEL_DIR trains
# another folder of the same layout (a candidate) in $LIVE = ../rfc_jobs/<its name>; INIT_FROM
# starts its control job from another job's policy: its best (INIT_POLICY=best, the default)
# or its last checkpoint's (INIT_POLICY=last).
# Training runs with one sampling worker in a session of its own at autogroup nice 19 (and
# nice 10), so it takes only the CPU nothing else wants. Linux shares the CPU between sessions
# (autogroups) before it looks at a process's nice: at plain nice 10, or even SCHED_IDLE, in the
# shell's session it still took one of the 2 cores from a Blender-launched job (which has its
# own session), measured: its 2 workers ran at 49 % each, the background training at 84 %.
set -euo pipefail

SCRIPT_DIR="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
REPO="$(cd "$SCRIPT_DIR/../.." && pwd)"
# MODEL_DIR: another synthesizer folder trained the same way (a candidate, candidates/*/README.md)
HERE="$(cd "${MODEL_DIR:-$SCRIPT_DIR}" && pwd)"
LIVE="${LIVE:-$(dirname "$REPO")/rfc_jobs/$(basename "$HERE")}"
# INIT_FROM: a control job a new control job starts from (a warm start; INIT_POLICY: best or last)
INIT_FROM="${INIT_FROM:-}"
INIT_POLICY="${INIT_POLICY:-best}"
PY="${PY:-$REPO/.venv/bin/python}"
MOCAP="${MOCAP:-$(dirname "$REPO")/shared/mocap/cmu_locomotion}"
KINEMATIC_MINUTES="${KINEMATIC_MINUTES:-10}"
CONTROL_MINUTES="${CONTROL_MINUTES:-600}"
core() { (cd "$REPO" && nice -n 10 "$PY" -m core "$@"); }

restore() {
  mkdir -p "$LIVE"
  # the live jobs train on the mocap files themselves (their configs name ../clips/*.bvh);
  # the repository never holds them (it ships clips.npz, packed from them): from ../shared
  if [ ! -d "$LIVE/clips" ]; then
    if [ ! -d "$MOCAP" ] || ! ls "$MOCAP"/*.bvh >/dev/null 2>&1; then
      echo "error: $MOCAP: no BVH clips to restore $LIVE/clips from (the CMU locomotion takes," \
           "README.md beside this script; set MOCAP=DIR to take them from elsewhere)" >&2
      exit 1
    fi
    echo "restoring $LIVE/clips from $MOCAP"
    rm -rf "$LIVE/clips.tmp" && mkdir "$LIVE/clips.tmp" && cp "$MOCAP"/*.bvh "$LIVE/clips.tmp/" && mv "$LIVE/clips.tmp" "$LIVE/clips"
  fi
  for stage in kinematic control; do
    if [ ! -e "$LIVE/$stage/config.json" ] && [ -e "$HERE/$stage/config.json" ]; then
      echo "restoring $LIVE/$stage from $HERE/$stage"
      cp -r "$HERE/$stage" "$LIVE/$stage"
    fi
  done
}

train() {
  restore
  if [ ! -e "$LIVE/kinematic/model.pt" ]; then
    if [ -e "$LIVE/kinematic/checkpoint.pt" ]; then
      core train-kinematic --resume --job-dir "$LIVE/kinematic" --minutes "$KINEMATIC_MINUTES" --threads 1
    else
      core train-kinematic --config "$HERE/kinematic_config.json" --job-dir "$LIVE/kinematic" \
        --minutes "$KINEMATIC_MINUTES" --threads 1
    fi
  fi
  if [ -e "$LIVE/control/checkpoint.pt" ]; then
    core train-dual --resume --job-dir "$LIVE/control" --minutes "$CONTROL_MINUTES"
  else
    # a relative "kinematic" in the config is from the job folder: ../kinematic
    core train-dual "$HERE/control_config.json" --job-dir "$LIVE/control" --minutes "$CONTROL_MINUTES" \
      ${INIT_FROM:+--init-from "$INIT_FROM" --init-policy "$INIT_POLICY"}
  fi
}

snapshot() {
  local ckpt=()
  # a finished CVAE is not resumed: its 7 MB optimizer checkpoint stays behind
  if grep -q '"state": "done"' "$LIVE/kinematic/status.json" 2>/dev/null; then ckpt=(--no-checkpoint); fi
  core snapshot "$LIVE/kinematic" "$HERE/kinematic" "${ckpt[@]}"
  core snapshot "$LIVE/control" "$HERE/control"
  # the clips the snapshot's model learned from, packed as it saw them (what synthesis reads)
  core pack-clips "$HERE" --source "$LIVE/clips"
  du -sh "$HERE"
}

case "${1:-}" in
  run)
    # lowest CPU share for this session (see above); a kernel without autogroups has no file
    { echo 19 >/proc/self/autogroup; } 2>/dev/null || true
    train ;;
  restore) restore ;;
  start)
    restore  # in the foreground, so that missing clips are an error here, not in the log
    setsid nohup env MODEL_DIR="$HERE" LIVE="$LIVE" INIT_FROM="$INIT_FROM" INIT_POLICY="$INIT_POLICY" "$0" run >>"$LIVE/train.log" 2>&1 </dev/null &
    echo $! >"$LIVE/train.pid"
    echo "training in the background: pid $(cat "$LIVE/train.pid"), log $LIVE/train.log" ;;
  snapshot) snapshot ;;
  status)
    for stage in kinematic control; do
      echo "== $stage"; tail -n 1 "$LIVE/$stage/progress.jsonl" 2>/dev/null | cut -c1-300 || true
    done ;;
  *) sed -n 2,24p "$0"; exit 2 ;;
esac
