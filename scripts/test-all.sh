#!/usr/bin/env bash
# The whole test suite: formatting, lints, docs, host tests (release, so the
# closed-loop simulations are quick), the Cortex-M4F builds and emulator
# runs, the docs' commands and a slice of the mutation set. This is the
# README's test command; .ci/run calls it. Installs what it needs.
#
#   bash scripts/test-all.sh              everything (the two halves side by side)
#   bash scripts/test-all.sh --half host  only the host half
#   bash scripts/test-all.sh --half mcu   only the Cortex-M half
#
# The host half: clippy, docs, the host tests, the benchmarks as tests,
# Pinocchio, the Python package, micromath and the docs' commands. The
# Cortex-M half: scripts/target.sh all, processor-in-the-loop and the
# robot files on the emulated MCU. They run at the same time, one beside
# the other on two cores: much of the Cortex-M half is one thread (fat-LTO
# links with one codegen unit, QEMU) and builds in target-thumb/, apart
# from the host half's target/, so each fills the other's idle core and
# neither waits for the other's cargo lock for long. One block of the
# docs' commands builds the QEMU demo image that `target.sh qemu` builds
# too (the same cargo output), so the host half starts them once that
# step is past. The mutation slice runs last, alone: it edits sources in
# place.
set -euo pipefail
cd "$(dirname "$0")/.."
if [ -n "${GEARBOT_DOC_COMMANDS:-}" ]; then
    echo "test-all.sh: refusing to run from a Markdown command block (mark that block skip)" >&2
    exit 1
fi
half=all
case "${1:-}" in
    "") ;;
    --half) half=${2:-}; case $half in host | mcu) ;; *) echo "test-all.sh: --half takes host or mcu" >&2; exit 2 ;; esac ;;
    *) echo "usage: bash scripts/test-all.sh [--half host|mcu]" >&2; exit 2 ;;
esac

# Each step's header says how long the run has taken so far (bash's
# SECONDS; the background half starts from the parent's count), so a CI
# log shows where the minutes went.
SECONDS=${GEARBOT_TEST_ALL_SECONDS:-0}
elapsed() { printf '%d:%02d' $((SECONDS / 60)) $((SECONDS % 60)); }

# Beside the Cortex-M half, a step does not start once that half has
# failed: its log is shown and the run ends there.
step() {
    if [ -n "${mcu_rc:-}" ] && [ -s "$mcu_rc" ] && [ "$(cat "$mcu_rc")" != 0 ]; then
        mcu_half_failed
    fi
    printf '\n==> [%s] %s\n' "$(elapsed)" "$*"
}

# Run beside the Cortex-M half, wait until its QEMU images are built (or
# it has ended: a failed half is reported when it is joined).
wait_for_mcu_images() {
    [ -n "${mcu_pid:-}" ] || return 0
    while [ ! -e "$images_done" ] && kill -0 "$mcu_pid" 2>/dev/null; do sleep 2; done
}

host_half() {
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

    step "every benchmark once (cargo test --benches): fixtures and set-ups still valid"
    # Not timed: a benchmark whose fixture the firmware now refuses (a missing
    # limit, a set-point beyond one) must fail here, not when BENCHMARKS.md is
    # next regenerated. Run as tests, criterion runs each benchmark once;
    # in the release profile they reuse the build above (`cargo bench` would
    # build the whole tree again in the bench profile's fat LTO).
    cargo test --release -p gearbot-bench --benches

    step "URDF imports against Pinocchio"
    local py
    py=$(bash scripts/pyenv.sh)
    cargo build --release -p host-sim
    "$py" tests/python/urdf_pinocchio.py target/release/host-sim

    # The extension crate is outside the workspace (its own lockfile): its fmt,
    # clippy and docs run here, with the wheel build, the install, pytest and
    # the worked example (python/test.sh says each). It builds into the
    # workspace's target folder, so it reuses the host-sim dependency tree the
    # steps above built.
    step "Python package: python/test.sh (wheel, install, pytest, example)"
    bash python/test.sh

    step "f32 through micromath: its accuracy and f32 against f64 with the feature on"
    cargo test --release -p gearbot-tests --features micromath --test micromath_accuracy --test f32_vs_f64

    step "every sh block of the Markdown files (scripts/doc-commands.sh)"
    scripts/doc-commands.sh --self-test
    wait_for_mcu_images
    scripts/doc-commands.sh

}

mcu_half() {
    step "Cortex-M4F: toolchain, library checks, QEMU images and their run, no-panic/no-f64 checks, boards (scripts/target.sh all)"
    scripts/target.sh all
    # From here on nothing in this half builds the QEMU demo image, which a
    # block of the docs' commands builds too (see wait_for_mcu_images).
    [ -z "${GEARBOT_TEST_ALL_IMAGES_DONE:-}" ] || touch "$GEARBOT_TEST_ALL_IMAGES_DONE"

    # The host test binary is the host half's (cargo waits for its build).
    step "processor-in-the-loop: the Cortex-M4F image on QEMU against the plant, vs in process"
    cargo test --release -p host-sim --test pil -- --ignored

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
}

if [ "$half" = host ]; then host_half; step "the host half passed"; exit 0; fi
if [ "$half" = mcu ]; then mcu_half; step "the Cortex-M half passed"; exit 0; fi

# A test run must leave the tree as it found it (expected outputs are
# compared, never rewritten; everything else goes under target/).
tree_before=$(git status --porcelain 2>/dev/null || true)

step "cargo fmt --check"
cargo fmt --all -- --check

# The Cortex-M half, in the background, in a process group of its
# own (so a failure of either half stops the other), its output in a log
# that is printed whole when it ends; its step headers also show here as
# they start.
log_dir=target/test-all
mkdir -p "$log_dir"
mcu_log=$log_dir/mcu.log
mcu_rc=$log_dir/mcu.rc
rm -f "$mcu_rc"
# Emptied before the half starts, so the header echo below never shows an
# earlier run's lines.
: >"$mcu_log"
step "the Cortex-M half starts beside the host half (its log: $mcu_log, printed when it ends)"
images_done=$log_dir/mcu.images-done
rm -f "$images_done"
GEARBOT_TEST_ALL_IMAGES_DONE=$images_done GEARBOT_TEST_ALL_SECONDS=$SECONDS setsid bash -c \
    'bash scripts/test-all.sh --half mcu >"$1" 2>&1; echo $? >"$2"' _ "$mcu_log" "$mcu_rc" </dev/null &
mcu_pid=$!
trap 'kill -- -"$mcu_pid" 2>/dev/null || true' EXIT

# Its headers, as they come, prefixed, while the host half runs (tail ends
# when the half does).
tail -n +1 -F --pid="$mcu_pid" "$mcu_log" 2>/dev/null | grep --line-buffered '^==> ' | sed -u 's/^==> /==> (mcu half) /' &
tail_pid=$!

show_mcu_log() {
    wait "$tail_pid" 2>/dev/null || true
    printf '\n==> [%s] the Cortex-M half, its whole log (%s):\n' "$(elapsed)" "$mcu_log"
    cat "$mcu_log"
}
mcu_half_failed() {
    show_mcu_log
    echo "test-all.sh: the Cortex-M half failed (its log is above)" >&2
    exit 1
}

host_half
step "the host half passed; waiting for the Cortex-M half"
wait "$mcu_pid" || true
# No status file: the half was killed before it could write one.
[ "$(cat "$mcu_rc" 2>/dev/null || echo 1)" = 0 ] || mcu_half_failed
show_mcu_log
trap - EXIT

# Last, so that no other step builds while the in-place mutants are in the
# sources: this commit's slice of the whole mutant set
# (scripts/mutants.sh --which prints it; every mutant is tried over the
# slice count of commits). It installs the pinned cargo-mutants into
# ~/.cargo/bin when it is missing.
step "mutation testing: this commit's slice (scripts/mutants.sh --ci)"
scripts/mutants.sh --ci

if [ "$(git status --porcelain 2>/dev/null || true)" != "$tree_before" ]; then
    echo "test-all.sh: the run changed the work tree:" >&2
    git status --short >&2
    exit 1
fi

printf '\nall checks passed in %s\n' "$(elapsed)"
