#!/bin/bash
# Run studies of issue 13 the way they were run for docs/results/ (third round), one
# sweep per campaign, nothing else running beside them but at nice 19:
#   bash scripts/run_studies.sh COMMIT WORK CAMPAIGN [CAMPAIGN ...]
# - from a frozen worktree of COMMIT in WORK/src-COMMIT (others edit the main tree
#   meanwhile), at nice 0, on 2 workers; WORK/COMMIT records the commit per campaign;
# - /proc/loadavg every 10 s into WORK/load.log (publish_study.py --loadlog), start and end
#   of each sweep with the load into WORK/passes.log;
# - while a sweep runs, every other python process on the machine is held at nice 19 (its
#   threads reniced), so that the wall time measured is that of a quiet 2-core machine.
# Publishing is separate: python scripts/publish_study.py NAME WORK/NAME
#   --loadlog WORK/load.log (see each results README's first line).
set -u
COMMIT=${1:?commit to run}
WORK=${2:?work directory}
shift 2
MAIN=$(cd "$(dirname "$0")/.." && pwd)
PY=${PYTHON:-$MAIN/.venv/bin/python}
mkdir -p "$WORK"
WORK=$(cd "$WORK" && pwd)
WT=$WORK/src-$COMMIT
[ -d "$WT" ] || git -C "$MAIN" worktree add --detach "$WT" "$COMMIT"

(while true; do echo "$(date +%s) $(cat /proc/loadavg)" >> "$WORK/load.log"; sleep 10; done) &
LOADLOG=$!
desc() { echo "$1"; for c in $(cat /proc/"$1"/task/*/children 2>/dev/null); do desc "$c"; done; }
(while true; do
   mine=" $(desc $$ | tr '\n' ' ') "
   for p in $(pgrep -f "python|mutmut|pytest"); do
     case "$mine" in *" $p "*) want=0;; *) want=19;; esac
     for t in /proc/"$p"/task/*; do
       n=$(sed 's/.*) //' "$t/stat" 2>/dev/null | cut -d' ' -f17)
       [ -n "$n" ] && [ "$n" != "$want" ] && renice -n $want -p "${t##*/}" >/dev/null 2>&1
     done
   done
   sleep 5
 done) &
QUIET=$!
trap 'kill $LOADLOG $QUIET 2>/dev/null' EXIT

for c in "$@"; do
  echo "$c $COMMIT" >> "$WORK/COMMIT"
  echo "$(date -u +%FT%TZ) start $c load $(cat /proc/loadavg)" >> "$WORK/passes.log"
  PYTHONPATH="$WT" "$PY" -m vibroseg sweep --campaign "$c" --workers 2 \
    --out "$WORK/$c" --no-progress >> "$WORK/$c.log" 2>&1
  echo "$(date -u +%FT%TZ) end $c rc $? load $(cat /proc/loadavg)" >> "$WORK/passes.log"
done
