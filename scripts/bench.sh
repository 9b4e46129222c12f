#!/usr/bin/env bash
# Regenerates BENCHMARKS.md: host criterion benches side by side with
# Pinocchio (same run), and the Cortex-M4F instruction counts from QEMU.
# Installs what it needs: Pinocchio 4.x from PyPI (`pin`, with `cmeel-eigen`)
# into target/bench-venv, and builds our C++ harness header-only with -O3.
#
#   scripts/bench.sh            # everything, writes BENCHMARKS.md
#   scripts/bench.sh --host     # host only (no Cortex-M section refresh)
set -euo pipefail
cd "$(dirname "$0")/.."
host_only=0
[ "${1:-}" = "--host" ] && host_only=1

out=target/bench-report
mkdir -p "$out"

venv=target/bench-venv
if [ ! -x "$venv/bin/python" ]; then
    python3 -m venv "$venv"
fi
"$venv/bin/pip" install -q "pin>=4,<5" cmeel-eigen
prefix=$("$venv/bin/python" -c 'import cmeel, sys; print(cmeel.__path__[0] + ".prefix")' 2>/dev/null || true)
if [ ! -d "$prefix/include/pinocchio" ]; then
    prefix=$(find "$venv" -maxdepth 5 -type d -name cmeel.prefix | head -n 1)
fi
echo "==> building the Pinocchio harness (header-only, -O3; takes a minute or two)"
harness=$out/puma_bench
if [ ! -x "$harness" ] || [ bench/pinocchio/puma_bench.cpp -nt "$harness" ]; then
    g++ -O3 -DNDEBUG -march=native -std=c++17 -w \
        -DBOOST_MPL_LIMIT_LIST_SIZE=30 -DBOOST_MPL_LIMIT_VECTOR_SIZE=30 \
        -DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS -DBOOST_FUSION_INVOKE_MAX_ARITY=12 \
        -I"$prefix/include" -I"$prefix/include/eigen3" \
        bench/pinocchio/puma_bench.cpp -o "$harness"
fi

echo "==> checking that both sides model the same PUMA 560"
"$harness" 2>/dev/null > "$out/pinocchio-1.txt"
cargo run -q --release -p gearbot-bench --example armature_tau > "$out/gearbot-armature.txt"

echo "==> criterion (host), between two Pinocchio runs"
# Only this run's results go into the report.
rm -rf target/criterion
cargo bench -q -p gearbot-bench --benches -- --noplot > "$out/criterion.txt" 2>&1 ||
    { tail -n 20 "$out/criterion.txt"; echo "bench.sh: criterion failed" >&2; exit 1; }
grep -E "^[a-z_0-9/]+ *time:|^ +time:" "$out/criterion.txt" | head -n 60 || true
"$harness" 2>/dev/null > "$out/pinocchio-2.txt"

if [ "$host_only" = 0 ]; then
    echo "==> Cortex-M4F instruction counts, sizes, stack (QEMU -icount)"
    scripts/target.sh qemu
fi
cp ci/expected/qemu-icount.txt "$out/icount.txt"
cat ci/expected/qemu-demo.size > "$out/size-libm.txt"
cat ci/expected/qemu-demo-micromath.size > "$out/size-micromath.txt"

python3 bench/report.py "$out" > BENCHMARKS.md.new
mv BENCHMARKS.md.new BENCHMARKS.md
echo "==> wrote BENCHMARKS.md"
