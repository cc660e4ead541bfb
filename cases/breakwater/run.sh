#!/usr/bin/env bash
# The breakwater's default job (scripts/run, or scripts/run breakwater with no -var): stage 1
# (fixed mound, ~3 min) and stage 3 (movable mound and caisson with piping: held 0.35 s,
# consolidated 0.15 s, then released for 0.5 s), side by side on one core each, each in its own
# output folder of the working directory, then their plots. The deck's own default runs 1 s
# after the release.
#   cases/breakwater/run.sh ISPHDEM          (cwd: the run folder, e.g. runs/breakwater)
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
isphdem=$1
echo "run.sh: stage 1 in the background (log.stage1), stage 3 here (log.stage3)"
"$isphdem" -in "$here/in.breakwater" -log log.stage1 -screen none -var stage 1 -var out out_stage1 &
stage1=$!
trap 'kill $stage1 2>/dev/null || true' EXIT
"$isphdem" -in "$here/in.breakwater" -log log.stage3 -var stage 3 -var out out_stage3 \
    -var inputs "$here/../../liggghts_inputs" -var mound_file "$here/mound_seated.dump" \
    -var dt 1e-3 -var every 40 -var t_run 0.5
wait "$stage1" || { echo "run.sh: stage 1 failed (log.stage1)"; exit 1; }
python3 "$here/plot.py" out_stage1
python3 "$here/plot.py" out_stage3 --log log.stage3 --dt-dem 2.5e-5
