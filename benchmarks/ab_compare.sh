#!/usr/bin/env bash
# Before/after in one run: a baseline checkout (its own .venv, e.g. `git worktree add ../base REV`
# then `python3 -m venv ../base/.venv && ../base/.venv/bin/pip install -e "../base[dev]"`) runs
# each benchmark before and after this checkout's `make bench` command for it, so both are
# measured on the same machine under the same load.
# Usage: benchmarks/ab_compare.sh BASE_DIR [OUT_DIR]   (writes OUT_DIR/{base,new}_*.txt, default /tmp/ab)
set -u
B=$(cd "${1:?usage: ab_compare.sh BASE_DIR [OUT_DIR]}" && pwd)
N=$(cd "$(dirname "$0")/.." && pwd)
O=${2:-/tmp/ab}
J=$N/benchmarks/results/latest.json
mkdir -p "$O" "$N/benchmarks/results"
rm -f "$J"
stamp() { echo "== $1 $(date +%T) load $(cut -d' ' -f1 /proc/loadavg)"; }
for b in simulator realtime batch planner physics; do
  args=""
  [ "$b" = batch ] && args="--variants 10000 --loop 100"
  have_base=0
  [ -f "$B/benchmarks/bench_$b.py" ] && have_base=1
  if [ $have_base = 1 ]; then stamp "base $b"; (cd "$B" && .venv/bin/python benchmarks/bench_$b.py $args) > "$O/base_${b}_1.txt" 2>&1; fi
  stamp "new $b"; (cd "$N" && .venv/bin/python benchmarks/bench_$b.py $args --repeats 3 --json "$J") > "$O/new_${b}.txt" 2>&1
  if [ $have_base = 1 ]; then stamp "base $b again"; (cd "$B" && .venv/bin/python benchmarks/bench_$b.py $args) > "$O/base_${b}_2.txt" 2>&1; fi
done
stamp "startup, new and base alternated"; (cd "$N" && .venv/bin/python benchmarks/bench_startup.py --repeats 3 --json "$J" --against "$B/.venv/bin/python") > "$O/new_startup.txt" 2>&1
(cd "$N" && .venv/bin/python benchmarks/report.py "$J" README.md)
stamp done
