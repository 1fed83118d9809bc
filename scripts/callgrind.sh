#!/usr/bin/env bash
# Instructions per operation, by valgrind --tool=callgrind on the small bench
# binary benches/src/bin/tick_count.rs: each workload runs N and 2N times
# after the same setup, and (Ir(2N) - Ir(N)) / N is the count per operation,
# independent of timing noise and of the setup. Repeatable to the
# instruction for a given build; compare it before and after a change.
#
# Usage: scripts/callgrind.sh [N] [JSON out]   (default 2000, target/bench/callgrind.json;
# WORKLOADS="tick rk4" for a subset)
set -euo pipefail
cd "$(dirname "$0")/.."
n=${1:-2000}
out=${2:-target/bench/callgrind.json}
command -v valgrind >/dev/null || { echo "valgrind is not installed" >&2; exit 1; }
cargo build --release -q -p twmr-benches --bin tick_count
# Where cargo put it (a shared CARGO_TARGET_DIR, or ./target).
bin=${CARGO_TARGET_DIR:-target}/release/tick_count
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
ir() { # workload count -> total instructions executed
  valgrind --tool=callgrind --callgrind-out-file="$tmp/cg" "$bin" "$1" "$2" >/dev/null 2>"$tmp/log"
  sed -n 's/.*Collected : \([0-9]*\).*/\1/p' "$tmp/log"
}
mkdir -p "$(dirname "$out")"
echo "{" >"$out"
sep=""
printf '%-10s %14s  %s\n' workload "instr/op" "what"
for w in ${WORKLOADS:-tick tick_robot tick_update rk4 sim_tick}; do
  case $w in
    tick) what="controller tick, default PFC, no model update" ;;
    tick_robot) what="controller tick, offset-free PFC, traction bound, slip detection, fused speed" ;;
    tick_update) what="controller tick with a1, b1 and the gains updated" ;;
    rk4) what="plant RK4 step" ;;
    sim_tick) what="simulator tick: controller + 4 RK4 substeps with pose + logging" ;;
  esac
  a=$(ir "$w" "$n")
  b=$(ir "$w" $((2 * n)))
  per=$(( (b - a) / n ))
  printf '%-10s %14d  %s\n' "$w" "$per" "$what"
  printf '%s "%s": {"instructions": %d, "n": %d, "what": "%s"}\n' "$sep" "$w" "$per" "$n" "$what" >>"$out"
  sep=","
done
echo "}" >>"$out"
