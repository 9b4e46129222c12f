#!/usr/bin/env bash
# The Python package's checks, a step of scripts/test-all.sh (and runnable
# alone): the extension crate's fmt, clippy and docs (it is outside the
# workspace, so the workspace's steps do not see it), the abi3 wheel built
# with maturin and checked, the README's one-command install, pytest
# (agreement with host-sim bit for bit and with Pinocchio, batch against
# single calls, bad input, the GIL), the worked example, and a small run of
# the benchmark. Everything goes under target/.
#
#   bash python/test.sh
set -euo pipefail
cd "$(dirname "$0")/.."
step() { printf '\n--> python: %s\n' "$*"; }

py=$(bash scripts/pyenv.sh)
bin=$(dirname "$py")
if ! "$py" -c 'import maturin, pytest, matplotlib' 2>/dev/null; then
    echo "python/test.sh: installing maturin, pytest, matplotlib into the venv" >&2
    "$py" -m pip install -q --disable-pip-version-check "maturin>=1.9.4,<2" "pytest>=8,<10" "matplotlib>=3.8,<4" >&2
fi
manifest=python/Cargo.toml
# The workspace's target folder, not the crate's own python/target: the
# host-sim dependency tree the workspace steps built (release for the tests,
# dev-profile checks for clippy and docs) is reused wherever the features
# agree, so a fresh clone builds the tree once, not twice (measured: 31
# crates compiled here after the host tests, against 109 in a folder of its
# own). maturin, under pip as well, takes the folder from this variable.
export CARGO_TARGET_DIR=$PWD/target

step "cargo fmt --check, clippy -D warnings, doc -D warnings (gearbot-python)"
cargo fmt --manifest-path "$manifest" -- --check
cargo clippy --manifest-path "$manifest" --all-targets -- -D warnings
RUSTDOCFLAGS="-D warnings" cargo doc --manifest-path "$manifest" --no-deps -q

step "pip install ./python (the README's install command)"
"$py" -m pip install -q --disable-pip-version-check --force-reinstall --no-deps ./python

step "the wheel (maturin build --release), what is in it, installed"
wheels=target/wheels
rm -rf "$wheels"
"$bin/maturin" build --release --manifest-path "$manifest" --out "$wheels" -q
"$py" - "$wheels" <<'PY'
import glob, sys, zipfile
(wheel,) = glob.glob(sys.argv[1] + "/gearbot-*.whl")
name = wheel.rsplit("/", 1)[-1]
assert "-cp310-abi3-" in name, f"{name}: not an abi3 wheel for CPython >= 3.10"
files = zipfile.ZipFile(wheel).namelist()
for want in ("gearbot/__init__.py", "gearbot/_gearbot.pyi", "gearbot/py.typed"):
    assert want in files, f"{name} lacks {want}: {files}"
assert any(f.startswith("gearbot/_gearbot.") and f.endswith(".so") for f in files), files
print(f"{name}: {len(files)} files, abi3, stubs and py.typed included")
PY
"$py" -m pip install -q --disable-pip-version-check --force-reinstall --no-deps "$wheels"/gearbot-*.whl

step "pytest python/tests"
cargo build --release -q -p host-sim
GEARBOT_HOST_SIM=$PWD/target/release/host-sim "$py" -m pytest -q -p no:cacheprovider python/tests

step "the worked example (python/examples/urdf_gearboxes.py)"
"$py" python/examples/urdf_gearboxes.py target/python-example

step "the benchmark, small (python/bench/bench_id.py 2e4)"
"$py" python/bench/bench_id.py 2e4
