#!/usr/bin/env bash
# Regenerate BENCHMARKS.md: the criterion benches (cargo bench), the Python
# timings with the NumPy reference side by side, the callgrind instruction
# counts, then the report. Needs the package installed (pip install -e .)
# and valgrind. About 5 minutes on the 2-core development machine.
#
# Usage: scripts/bench.sh        (extra arguments go to criterion)
set -euo pipefail
cd "$(dirname "$0")/.."
cargo bench -- "$@"
python scripts/bench_python.py --out target/bench/python.json
scripts/callgrind.sh 2000 target/bench/callgrind.json
python scripts/bench_report.py --doc BENCHMARKS.md
