#!/usr/bin/env bash
# BENCHMARKS.md's "on the robot" table: for the default (std) and the no_std
# build of twmr-core, each controller's state size (core::mem::size_of), the
# stack high-water of its ticks (painted stack, crates/twmr-nostd-check), the
# instructions per tick (callgrind: the inclusive cost of the tick function
# over the whole 21 s paper run, divided by its 21,000 calls, so ticks that
# recompute gains are averaged in), and the heap use of each whole program
# (memcheck).
#
# Both builds are the same binary, crates/twmr-nostd-check in the `nostd`
# profile (release + LTO + panic=abort, #![no_std] #![no_main]); they differ
# only in twmr-core's `std` feature (the std-only command variant; both take
# sin/cos/exp from the `libm` crate, so their results are the same bits). Each
# controller follows the paper's trapezoid (rows `pfc`, ...) and the same
# motion as 22 samples with a yaw turn, knots in a static (rows `pfc/samples`).
#
# Usage: scripts/robot_figures.sh [--doc BENCHMARKS.md]   (needs valgrind;
# about a minute). With --doc, the output replaces the text between the
# markers `<!--gen:benchmarks.robot-->` and `<!--/gen-->` of that file.
set -euo pipefail
cd "$(dirname "$0")/.."
command -v valgrind >/dev/null || { echo "valgrind is not installed" >&2; exit 1; }
target=${CARGO_TARGET_DIR:-target}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cargo build -q -p twmr-nostd-check --profile nostd
cp "$target/nostd/twmr-nostd-check" "$tmp/no_std"
cargo build -q -p twmr-nostd-check --profile nostd --features std
cp "$target/nostd/twmr-nostd-check" "$tmp/std"
# Leave the no_std binary in place for CI's symbol check.
cargo build -q -p twmr-nostd-check --profile nostd

doc=""
if [ "${1:-}" = "--doc" ]; then doc=${2:?--doc needs a file}; fi
if [ -n "$doc" ]; then exec 3>&1 >"$tmp/out"; fi

ticks=21000
echo "x86_64, $(rustc --version | cut -d' ' -f1-2); \`scripts/robot_figures.sh --doc BENCHMARKS.md\`."
echo
echo "| controller | build | state (bytes) | stack, most of any tick (bytes) | stack, an ordinary tick (bytes) | instructions per tick (mean over the run) | RMS error (m) |"
echo "| --- | --- | ---: | ---: | ---: | ---: | ---: |"
runs="pfc cascade lqr mpc pfc/samples cascade/samples lqr/samples mpc/samples"
for kind in $runs; do
  for build in std no_std; do
    bin="$tmp/$build"
    row=$("$bin" | awk -v k="$kind" '$1 == k')
    read -r _ state smax slast rms _ <<<"$row"
    valgrind --tool=callgrind --callgrind-out-file="$tmp/cg" "$bin" tick "$kind" "$ticks" >/dev/null 2>&1
    ir=$(callgrind_annotate --inclusive=yes "$tmp/cg" 2>/dev/null |
      awk '/PaperRun::tick/ { gsub(",", "", $1); print $1; exit }')
    label=$([ "$build" = std ] && echo "default (std)" || echo "no_std")
    echo "| $kind | $label | $state | $smax | $slast | $((ir / ticks)) | $rms |"
  done
done
echo
for build in std no_std; do
  for kind in pfc cascade lqr mpc pfc/samples; do
    heap=$(valgrind --tool=memcheck "$tmp/$build" tick "$kind" "$ticks" 2>&1 >/dev/null |
      sed -n 's/.*total heap usage: \(.*\)$/\1/p')
    echo "- $build, $kind, the whole program (set-up and $ticks ticks with the plant), memcheck: ${heap:-no heap summary}"
  done
done

# The C library without std (twmr-ffi --no-default-features: #![no_std], no
# alloc, the libm crate's math, a halting panic handler), linked into the C
# example; its torques against the std library's.
cargo build -q -p twmr-ffi --no-default-features --profile nostd
cargo build -q --release -p twmr-ffi
inc=crates/twmr-ffi/include
gcc -std=c99 -O2 -I "$inc" examples/c/paper.c "$target/release/libtwmr.a" -lm -lpthread -ldl -o "$tmp/paper_std"
gcc -std=c99 -O2 -I "$inc" examples/c/paper.c "$target/nostd/libtwmr.a" -lm -Wl,--gc-sections -o "$tmp/paper_no_std"
gcc -std=c99 -O2 -I "$inc" examples/c/samples.c "$target/release/libtwmr.a" -lm -lpthread -ldl -o "$tmp/samples_std"
gcc -std=c99 -O2 -I "$inc" examples/c/samples.c "$target/nostd/libtwmr.a" -lm -Wl,--gc-sections -o "$tmp/samples_no_std"
leaks=$(cat <(nm -C "$tmp/paper_no_std") <(nm -C "$tmp/samples_no_std") | grep -cE '\bstd::|\balloc::|__rust_alloc|__rdl_alloc' || true)
echo
echo "The C examples (\`paper.c\`; \`samples.c\`, rows \`/samples\`) linked with the no_std \`libtwmr.a\` ($leaks std or alloc symbols in them):"
echo
for run in pfc cascade lqr pfc/samples cascade/samples lqr/samples; do
  kind=${run%/samples}
  example=$([ "$kind" = "$run" ] && echo paper || echo samples)
  "$tmp/${example}_std" "$kind" "$tmp/std.bin" >"$tmp/std.txt"
  "$tmp/${example}_no_std" "$kind" "$tmp/no_std.bin" >"$tmp/no_std.txt"
  python3 - "$run" "$tmp" <<'PY'
import struct
import sys
from pathlib import Path

kind, tmp = sys.argv[1], Path(sys.argv[2])


def doubles(name: str) -> list[float]:
    b = (tmp / name).read_bytes()
    return list(struct.unpack(f"{len(b) // 8}d", b))


def rms(name: str) -> str:
    for line in (tmp / name).read_text().splitlines():
        if line.startswith("rms_position_error"):
            return line.split()[1]
    return "?"


a, b = doubles("std.bin"), doubles("no_std.bin")
diff = max(abs(x - y) for x, y in zip(a, b, strict=True))
same = sum(x == y for x, y in zip(a, b, strict=True)) / len(a)
print(
    f"- {kind}: RMS error {rms('no_std.txt')} m (std library: {rms('std.txt')} m); torques "
    f"differ from the std library's by at most {diff:.1e} N m ({100 * same:.1f} % bit-identical)"
)
PY
done

if [ -n "$doc" ]; then
  exec 1>&3
  python3 - "$doc" "$tmp/out" <<'PY'
import sys
from pathlib import Path

doc, body = Path(sys.argv[1]), Path(sys.argv[2]).read_text()
text = doc.read_text()
begin, end = "<!--gen:benchmarks.robot-->", "<!--/gen-->"
i = text.index(begin) + len(begin)
j = text.index(end, i)
doc.write_text(text[:i] + "\n" + body + text[j:])
PY
  cat "$tmp/out"
fi
