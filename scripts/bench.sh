#!/usr/bin/env bash
# Regenerate BENCHMARKS.md: the criterion benches (cargo bench), the Python
# timings with the NumPy reference side by side, the callgrind instruction
# counts, then the report. Needs the package installed (pip install -e .)
# and valgrind. About 5 minutes on the 2-core development machine.
#
# Usage: scripts/bench.sh        (extra arguments go to criterion)
set -euo pipefail
cd "$(dirname "$0")/.."
# The Python timings must measure this checkout, not some other install.
here=$(pwd -P)
where=$(python -c "import twmr, os; print(os.path.realpath(twmr.__file__))")
case $where in
  "$here"/*) ;;
  *) echo "python imports twmr from $where, not from $here: pip install -e . first" >&2; exit 1 ;;
esac
cargo bench -- "$@"
python scripts/bench_python.py --out target/bench/python.json
scripts/callgrind.sh 2000 target/bench/callgrind.json
python scripts/bench_report.py --doc BENCHMARKS.md
python scripts/bench_batch.py --doc BENCHMARKS.md
