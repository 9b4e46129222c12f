#!/usr/bin/env bash
# The whole test suite: formatting, lints, docs, host tests (release, so the
# closed-loop simulations are quick) and the Cortex-M4F build and emulator run.
# This is the README's test command; .ci/run calls it. Installs what it needs.
set -euo pipefail
cd "$(dirname "$0")/.."
if [ -n "${GEARBOT_DOC_COMMANDS:-}" ]; then
    echo "test-all.sh: refusing to run from a Markdown command block (mark that block skip)" >&2
    exit 1
fi

# Each step's header says how long the run has taken so far (bash's
# SECONDS), so a CI log shows where the minutes went.
step() { printf '\n==> [%d:%02d] %s\n' $((SECONDS / 60)) $((SECONDS % 60)) "$*"; }

# A test run must leave the tree as it found it (expected outputs are
# compared, never rewritten; everything else goes under target/).
tree_before=$(git status --porcelain 2>/dev/null || true)

step "cargo fmt --check"
cargo fmt --all -- --check

step "cargo clippy (all targets, -D warnings)"
cargo clippy --workspace --all-targets -- -D warnings
cargo clippy -p gearbot-core -p gearbot-fw --features gearbot-fw/defmt,gearbot-core/micromath -- -D warnings
cargo clippy -p gearbot-fw --all-targets --features embedded-hal-async -- -D warnings

step "cargo doc (-D warnings)"
RUSTDOCFLAGS="-D warnings" cargo doc --workspace --no-deps

step "gearbot-core builds as no_std with no default features"
cargo build -p gearbot-core --no-default-features

step "host tests (release)"
cargo test --workspace --release
# The async AS5047P driver and its test are behind a feature.
cargo test --release -p gearbot-fw --features embedded-hal-async --test as5047p_async

step "every benchmark once (cargo bench -- --test): fixtures and set-ups still valid"
# Not timed: a benchmark whose fixture the firmware now refuses (a missing
# limit, a set-point beyond one) must fail here, not when BENCHMARKS.md is
# next regenerated. The bench profile reuses the release build above.
cargo bench -p gearbot-bench -- --test

step "URDF imports against Pinocchio"
py=$(bash scripts/pyenv.sh)
cargo build --release -p host-sim
"$py" tests/python/urdf_pinocchio.py target/release/host-sim

# The extension crate is outside the workspace (its own lockfile): its fmt,
# clippy and docs run here, with the wheel build, the install, pytest and
# the worked example (python/test.sh says each). It builds into the
# workspace's target folder, so it reuses the host-sim dependency tree the
# steps above built: about 1.7 min here after them (measured), instead of
# a second build of the whole tree in a folder of its own.
step "Python package: python/test.sh (wheel, install, pytest, example; about 2 min)"
bash python/test.sh

step "every sh block of the Markdown files (scripts/doc-commands.sh)"
scripts/doc-commands.sh --self-test
scripts/doc-commands.sh

step "f32 through micromath: its accuracy and f32 against f64 with the feature on"
cargo test --release -p gearbot-tests --features micromath --test micromath_accuracy --test f32_vs_f64

if [ -x scripts/target.sh ]; then
    step "Cortex-M4F: toolchain, library builds, no-panic/no-f64 checks, QEMU run (first run: QEMU images ~2 min, boards ~1 min + ~4 CPU-min for embassy)"
    scripts/target.sh all

    step "Bring your own arm (README): a URDF that is not a preset, file to passing emulator run"
    cargo run --release -q -p host-sim -- import-urdf examples/byo-arm/arm.urdf \
        --actuators examples/byo-arm/arm.side.toml --out out/byo-arm/arm.toml
    scripts/target.sh qemu --robot out/byo-arm/arm.toml

    # Arms with the traits issue 27 met (each an import, an image build and
    # a QEMU run): joint frames rotated by rpy, position limits at 0, a
    # gripper finger (locked, as the import's warning says), gearbox axes
    # left to the import; and a 7-joint arm.
    step "URDF to the emulated MCU: examples/rotated-arm (rpy frames, limits at 0, gripper), examples/seven-arm (7 joints)"
    cargo run --release -q -p host-sim -- import-urdf examples/rotated-arm/arm.urdf \
        --actuators examples/rotated-arm/arm.side.toml --lock finger=0 --out out/rotated-arm/arm.toml
    cargo run --release -q -p host-sim -- check out/rotated-arm/arm.toml
    scripts/target.sh qemu --robot out/rotated-arm/arm.toml
    cargo run --release -q -p host-sim -- import-urdf examples/seven-arm/arm.urdf \
        --actuators examples/seven-arm/arm.side.toml --out out/seven-arm/arm.toml
    scripts/target.sh qemu --robot out/seven-arm/arm.toml

    # Robot files unlike it (each ~15-25 s: an image build and a QEMU run):
    # the image's default 3-joint arm (geared, Coulomb friction on a light
    # elbow) and the PUMA 560 preset (6 joints, heavy links), written by
    # host-sim as a user would.
    step "qemu-robot on more robot files: firmware/qemu-demo/robot.toml, the PUMA 560 preset"
    scripts/target.sh qemu --robot firmware/qemu-demo/robot.toml
    cargo run --release -q -p host-sim -- presets --write out/presets
    scripts/target.sh qemu --robot out/presets/puma560.toml

    step "processor-in-the-loop: the Cortex-M4F image on QEMU against the plant, vs in process"
    cargo test --release -p host-sim --test pil -- --ignored
fi

# Last, so that no later step rebuilds what the in-place mutants touched:
# this commit's slice of the whole mutant set (scripts/mutants.sh --which
# prints it; every mutant is tried over the slice count of commits). It
# installs the pinned cargo-mutants into ~/.cargo/bin when it is missing.
step "mutation testing: this commit's slice (scripts/mutants.sh --ci)"
scripts/mutants.sh --ci

if [ "$(git status --porcelain 2>/dev/null || true)" != "$tree_before" ]; then
    echo "test-all.sh: the run changed the work tree:" >&2
    git status --short >&2
    exit 1
fi

printf '\nall checks passed in %d:%02d\n' $((SECONDS / 60)) $((SECONDS % 60))
