#!/bin/bash
# The README's resume measurement: a quick protocol run killed with SIGKILL after 3 of its
# 4 learners, another killed while a learner trains (it keeps its state after every
# iteration), each continued with --resume and compared byte for byte with an
# uninterrupted run.
#   bash docs/results/resume_check.sh [folder]      (default out/resume_check; ~25 min on 2 cores)
set -u
cd "$(dirname "$0")/../.."
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST ROS_DOMAIN_ID=${ROS_DOMAIN_ID:-75} MUJOCO_GL=egl \
    OMP_NUM_THREADS=1
python=${PYTHON:-.venv/bin/python}
root=${1:-out/resume_check}
rm -rf "$root" && mkdir -p "$root"
run=("$python" -m mixadv_ros.experiment.protocol --profile quick --objects bar --seeds 0 1
     --learners mixed baseline --workers 1)
finished() {  # learners in the progress file
    "$python" -c "import json, sys; print(len(json.load(open(sys.argv[1]))['branches']))" \
        "$root/cut/progress.json" 2>/dev/null || echo 0
}
kept_learner() {  # the iteration of a learner's kept state in cut2, 0 if none
    "$python" -c "import json, pathlib, sys
kept = pathlib.Path(sys.argv[1])
its = [json.loads(p.read_text())['iteration']
       for p in [*kept.glob('*_mixed.json'), *kept.glob('*_baseline.json')]]
print(max(its, default=0))" "$root/cut2/stages" 2>/dev/null || echo 0
}
t0=$(date +%s.%N)
"${run[@]}" --out "$root/cut" > "$root/cut.log" 2>&1 &
pid=$!
until [ "$(finished)" -ge 3 ]; do sleep 1; done
kill -9 $pid; wait $pid 2>/dev/null
t1=$(date +%s.%N)
echo "kept at the kill: $(ls "$root/cut/stages" | tr '\n' ' ')"
"${run[@]}" --out "$root/cut" --resume > "$root/resume.log" 2>&1 || exit 1
t2=$(date +%s.%N)
"${run[@]}" --out "$root/whole" > "$root/whole.log" 2>&1 || exit 1
t3=$(date +%s.%N)
"$python" -c "import sys; a, b, c, d = map(float, sys.argv[1:]); print(f'cut after 3 learners: \
{b - a:.0f} s; resume: {c - b:.0f} s; uninterrupted: {d - c:.0f} s')" "$t0" "$t1" "$t2" "$t3"
# Killed while a learner trains, 3 of its 6 iterations past the fork (iteration 5).
"${run[@]}" --out "$root/cut2" --keep-minutes 0 > "$root/cut2.log" 2>&1 &
pid=$!
until [ "$(kept_learner)" -ge 5 ]; do sleep 0.2; done
kill -9 $pid; wait $pid 2>/dev/null
echo "kept at the second kill: $(ls "$root/cut2/stages" | tr '\n' ' ')"
"${run[@]}" --out "$root/cut2" --keep-minutes 0 --resume > "$root/resume2.log" 2>&1 || exit 1
grep -o "goes on from its state kept at iteration [0-9]*" "$root/resume2.log"
for file in results.csv classification.csv; do
    for cut in cut cut2; do
        cmp -s "$root/$cut/$file" "$root/whole/$file" && echo "$cut/$file: the same" || {
            echo "$cut/$file: DIFFERENT"; exit 1; }
    done
done
