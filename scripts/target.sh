#!/usr/bin/env bash
# Everything that builds and runs for the Cortex-M4F (thumbv7em-none-eabihf).
#
#   scripts/target.sh install   toolchain, QEMU and LLVM tools (apt, idempotent, needs root)
#   scripts/target.sh build     gearbot-core / gearbot-fw as thumbv7em libraries
#                               (default, defmt, micromath; gearbot-fw also
#                               with embedded-hal-async), type-checked
#                               (`cargo check`: the images and boards below
#                               build default, micromath and
#                               embedded-hal-async through to machine code)
#   scripts/target.sh check     no panic path (panic-never link), no soft-float double
#                               routine (__aeabi_d*, __*df*) and no indirect call reachable
#                               from the control path (the step and the command handlers
#                               push_move, stream_setpoint, reset, set_payload), no
#                               allocator symbol; the same walk on every board binary
#                               from every vector-table handler and the tasks
#                               boards/NAME/callgraph.txt names, with its per-site allow
#                               list; self-tests (a planted panic, bl<cc>, blx, a stale
#                               or too-wide allow entry)
#   scripts/target.sh check --elf FILE --roots SYM[,SYM...]
#                               the same walk on any Cortex-M image (your own firmware):
#                               panic entry points and f64 soft-float routines reachable
#                               from the roots (your control ISR or task), and indirect
#                               calls it cannot follow; prints each call chain with its
#                               source lines, fails if there is one. SYM: a C symbol
#                               (TIM2, an #[no_mangle] fn) matched whole, or a Rust path
#                               (my_board::control, a prefix of the item's path)
#   scripts/target.sh qemu      build and run the QEMU images (libm, micromath, scaling),
#                               compare their output with ci/expected/qemu-demo*.run, their
#                               sizes with ci/expected/*.size and their instruction counts,
#                               stack, RAM and flash figures with ci/expected/qemu-icount.txt
#                               (this run's files: target/qemu-run/); report the cost targets
#   scripts/target.sh board     build every board example (each boards/*/ with a
#                               [[bin]]: stm32f4, stm32f4-rtic, stm32g4-embassy) and
#                               print its size and build time; check docs/PORTING.md's
#                               line counts against scripts/count-lines.sh and its
#                               safety checklist's lines against the sources; run the
#                               fail-safe's QEMU image (firmware/failsafe-test) against
#                               ci/expected/failsafe-test.run; GEARBOT_BOARD_CLIPPY=1:
#                               also clippy on each example for the target
#   scripts/target.sh all       all of the above, in that order
#   scripts/target.sh pil-image the processor-in-the-loop image for the robot file
#                               GEARBOT_ROBOT names (default firmware/pil/robot.toml);
#                               prints "image: PATH" (host-sim run --pil calls it)
#
# Options (after the subcommand): --bless  write this run's outputs, sizes and
# figures to ci/expected/ instead of comparing (the only way they change).
# Without it nothing under ci/expected/ is written, and a missing expected
# file or figure fails.
#   scripts/target.sh qemu --robot FILE.toml
#       build the `qemu-robot` image for that robot file (gearbot-robot's
#       codegen in the build script), run its closed-loop move in QEMU, print
#       its summary and instruction counts, and compare its inverse dynamics
#       at fixed states with `host-sim inverse-dynamics --precision f32` for
#       the same file (|tau_mcu - tau_host|_inf <= 1e-5 S). Fails if the
#       move misses its limits or the two sides differ. The image starts at
#       the file's home pose (each joint's `home`, else a default inside its
#       position limits: ROBOT_FORMAT.md) and moves a little from there;
#   scripts/target.sh qemu --robot FILE.toml --scenario S.toml
#       the same, starting at the scenario's `initial` pose and playing its
#       first move (resolved by `host-sim resolve`: IK done).
#       A refusal names the fault kind, the joint (from 1) and the value; the
#       last line says what failed.
#
# Toolchain route: with the rustup target installed
# (`rustup target add thumbv7em-none-eabihf`), plain `cargo build --target ...`;
# otherwise Debian's rustc-web 1.96 with its rust-src and `-Zbuild-std=core`
# (RUSTC_BOOTSTRAP=1), in a target directory of its own. Force one with
# GEARBOT_TARGET_ROUTE=rustup|debian.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"

TARGET=thumbv7em-none-eabihf
QEMU_TIMEOUT=${QEMU_TIMEOUT:-120}
# Size margins (ci/expected/*.size): fail if an image grows by more than this.
TEXT_MARGIN_PCT=10
RAM_MARGIN_PCT=10
RAM_MARGIN_BYTES=256
# Figures of ci/expected/qemu-icount.txt (instructions, stack/RAM/flash bytes):
# fail if one grows by more than this many percent and this many units
# (counts under -icount shift=0 are repeatable; the margin absorbs a layout
# change). Shrinking as much only notes that a re-bless is due.
FIGURE_MARGIN_PCT=5
FIGURE_MARGIN_ABS=16
# This run's outputs and figures (never tracked).
RUN_DIR=target/qemu-run

bless=0
robot=
scenario=
elf=
roots=
next=
cmd=${1:-all}
shift || true
for a in "$@"; do
    if [ -n "$next" ]; then printf -v "$next" '%s' "$a"; next=; continue; fi
    case $a in
        --bless) bless=1 ;;
        --robot) next=robot ;;
        --robot=*) robot=${a#--robot=} ;;
        --scenario) next=scenario ;;
        --scenario=*) scenario=${a#--scenario=} ;;
        --elf) next=elf ;;
        --elf=*) elf=${a#--elf=} ;;
        --roots) next=roots ;;
        --roots=*) roots=${a#--roots=} ;;
        *) echo "target.sh: unknown option $a" >&2; exit 2 ;;
    esac
done

say() { printf '\n--> %s\n' "$*"; }
die() { printf 'target.sh: FAIL: %s\n' "$*" >&2; exit 1; }
have() { command -v "$1" >/dev/null 2>&1; }

rustup_has_target() {
    have rustup && rustup target list --installed 2>/dev/null | grep -qx "$TARGET"
}

route() {
    case ${GEARBOT_TARGET_ROUTE:-auto} in
        rustup | debian) echo "$GEARBOT_TARGET_ROUTE" ;;
        auto) if rustup_has_target; then echo rustup; else echo debian; fi ;;
        *) echo invalid ;;
    esac
}
ROUTE=$(route)
[ "$ROUTE" != invalid ] || die "GEARBOT_TARGET_ROUTE must be rustup or debian"

apt_install() {
    if [ "$(id -u)" -ne 0 ]; then
        die "missing packages: $*; install them with: sudo apt-get install -y $*"
    fi
    say "apt-get install $*"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq || die "apt-get update failed"
    apt-get install -y -qq --no-install-recommends "$@" >/dev/null || die "apt-get install $* failed"
}

cmd_install() {
    local pkgs=()
    have qemu-system-arm || pkgs+=(qemu-system-arm)
    have llvm-objdump-22 && have llvm-nm-22 && have llvm-size-22 && have llvm-cxxfilt-22 || pkgs+=(llvm-22)
    have timeout || pkgs+=(coreutils)
    if [ "$ROUTE" = debian ]; then
        [ -x /usr/bin/rustc ] && /usr/bin/rustc --print target-list | grep -qx "$TARGET" || pkgs+=(rustc-web)
        [ -x /usr/bin/cargo ] || pkgs+=(cargo-web)
        [ -d /usr/lib/rustlib/src/rust/library/core ] || pkgs+=(rust-web-src)
        have rust-lld || pkgs+=(rust-web-llvm lld-22)
    fi
    if [ "$ROUTE" = rustup ] && ! rustup_has_target; then
        die "rustup route without the target: run rustup target add $TARGET (or use GEARBOT_TARGET_ROUTE=debian)"
    fi
    if [ ${#pkgs[@]} -gt 0 ]; then apt_install "${pkgs[@]}"; fi
    say "toolchain route: $ROUTE"
    if [ "$ROUTE" = debian ]; then /usr/bin/rustc -V; else rustc -V; fi
    qemu-system-arm --version | head -1
}

# cargo for the target, in the chosen route. Usage: tcargo DIR ARGS...
tcargo() {
    local dir=$1
    shift
    if [ "$ROUTE" = rustup ]; then
        (cd "$dir" && CARGO_TARGET_DIR="$root/target-thumb-rustup" cargo "$@" --target $TARGET)
    else
        (cd "$dir" && CARGO_TARGET_DIR="$root/target-thumb" RUSTC_BOOTSTRAP=1 RUSTC=/usr/bin/rustc \
            /usr/bin/cargo "$@" -Zbuild-std=core --target $TARGET)
    fi
}

tdir() {
    if [ "$ROUTE" = rustup ]; then echo "$root/target-thumb-rustup"; else echo "$root/target-thumb"; fi
}

cmd_build() {
    say "gearbot-core and gearbot-fw as $TARGET libraries, every feature combination checked ($ROUTE route)"
    # `check`, not `build`: code generation of each library on its own
    # proves nothing the linked images of `qemu` and `board` do not (they
    # compile default, micromath and embedded-hal-async to machine code),
    # and seven optimised builds cost about two CPU-minutes (measured).
    local combos=(
        "gearbot-core|"
        "gearbot-core|defmt"
        "gearbot-core|micromath"
        "gearbot-fw|"
        "gearbot-fw|defmt"
        "gearbot-fw|micromath"
        "gearbot-fw|embedded-hal-async"
    )
    for c in "${combos[@]}"; do
        local pkg=${c%%|*} feat=${c#*|}
        echo "    $pkg ${feat:-(no features)}"
        if [ -n "$feat" ]; then
            tcargo "$root" check --release -q -p "$pkg" --lib --features "$feat" || die "$pkg --features $feat does not compile for $TARGET"
        else
            tcargo "$root" check --release -q -p "$pkg" --lib || die "$pkg does not compile for $TARGET"
        fi
    done
}

# Builds the QEMU images; leaves them in $(tdir)/images/qemu-demo-{libm,micromath}.elf
build_images() {
    local out
    out="$(tdir)/images"
    mkdir -p "$out"
    for trig in libm micromath; do
        local feat=()
        [ $trig = micromath ] && feat=(--features micromath)
        tcargo "$root/firmware" build --release -q --locked --bin qemu-demo "${feat[@]}" ||
            die "firmware/qemu-demo ($trig) does not build"
        cp "$(tdir)/$TARGET/release/qemu-demo" "$out/qemu-demo-$trig.elf"
    done
    tcargo "$root/firmware" build --release -q --locked --bin qemu-demo --features scaling ||
        die "firmware/qemu-demo (scaling) does not build"
    cp "$(tdir)/$TARGET/release/qemu-demo" "$out/qemu-demo-scaling.elf"
}

run_qemu() { # ELF -> stdout of the run; exit status of the image
    timeout "$QEMU_TIMEOUT" qemu-system-arm -machine mps2-an386 -cpu cortex-m4 -nographic \
        -monitor none -serial none -icount shift=0 \
        -semihosting-config enable=on,target=native -kernel "$1" </dev/null
}

# size_line ELF -> "text data bss"
size_line() { llvm-size-22 "$1" | awk 'NR == 2 { print $1, $2, $3 }'; }

check_size() { # NAME ELF
    local name=$1 elf=$2 file="ci/expected/$1.size"
    local text data bss
    read -r text data bss <<<"$(size_line "$elf")"
    echo "    $name: text $text  data $data  bss $bss (bytes)"
    printf 'text %s\ndata %s\nbss %s\n' "$text" "$data" "$bss" >"$RUN_DIR/$name.size"
    if [ $bless = 1 ]; then
        cp "$RUN_DIR/$name.size" "$file"
        echo "    blessed $file"
        return 0
    fi
    if [ ! -f "$file" ]; then
        echo "    $name: no expected size $file; bless with: scripts/target.sh qemu --bless" >&2
        return 1
    fi
    local et ed eb
    et=$(awk '$1 == "text" { print $2 }' "$file")
    ed=$(awk '$1 == "data" { print $2 }' "$file")
    eb=$(awk '$1 == "bss" { print $2 }' "$file")
    local tmax=$((et + et * TEXT_MARGIN_PCT / 100))
    local ram=$((data + bss)) eram=$((ed + eb))
    local rmax=$((eram + eram * RAM_MARGIN_PCT / 100 + RAM_MARGIN_BYTES))
    local fail=0
    if [ "$text" -gt "$tmax" ]; then
        echo "    $name: text grew from $et to $text bytes (more than $TEXT_MARGIN_PCT %)" >&2
        fail=1
    fi
    if [ "$ram" -gt "$rmax" ]; then
        echo "    $name: static RAM (data+bss) grew from $eram to $ram bytes (limit $rmax)" >&2
        fail=1
    fi
    if [ "$text" -lt $((et - et * TEXT_MARGIN_PCT / 100)) ]; then
        echo "    note: $name text shrank from $et to $text bytes; update with: scripts/target.sh qemu --bless"
    fi
    return $fail
}

# Soft-float double routines: the ARM EABI names and the GNU libgcc /
# compiler-builtins ones (__adddf3, __floatsidf, __fixdfsi, __eqdf2, ...).
SOFT_DOUBLE='^__aeabi_(d[a-z0-9]+|[a-z0-9]+2d)$|^__[a-z]+df[23]$|^__(extendsfdf2|truncdfsf2)$|^__float(un)?(si|di|ti)df$|^__fix(uns)?df(si|di|ti)$|^__(eq|ne|lt|le|gt|ge|unord|cmp)df2$|^__negdf2$|^__powidf2$'
PANICS='core9panicking|panic_bounds_check|slice_index_fail|slice_(start|end)_index_len_fail|panic_fmt|rust_begin_unwind'
# The boards' walk also stops at core's panicking helpers, so that each
# site is the caller's line (an Option::unwrap in the HAL), not core's.
BOARD_PANICS="$PANICS|4core6option13(unwrap|expect)_failed|4core6result13unwrap_failed|4core4cell(22|30)panic_already_(mutably_)?borrowed"
ALLOC='__rust_alloc|__rust_alloc_zeroed|__rust_realloc|__rust_dealloc|__rg_alloc|__rdl_alloc|__rust_no_alloc_shim'

# expect_run NAME FRESH: compare FRESH with ci/expected/NAME.run (or bless it).
expect_run() {
    local name=$1 fresh=$2 file="ci/expected/$1.run"
    if [ $bless = 1 ]; then
        cp "$fresh" "$file"
        echo "    blessed $file"
    elif [ ! -f "$file" ]; then
        echo "    $name: no expected output $file; bless with: scripts/target.sh qemu --bless" >&2
        return 1
    elif ! diff -u "$file" "$fresh" >&2; then
        echo "    $name: output differs from $file (diff above)" >&2
        return 1
    fi
}

# run_image NAME ELF: runs it, prints and keeps its output ($RUN_DIR/NAME.run,
# the `@` lines in $RUN_DIR/NAME.figures); fails if it fails or times out.
run_image() {
    local name=$1 elf=$2 log status=0
    log=$(run_qemu "$elf") || status=$?
    printf '%s\n' "$log" | grep -v '^@' | sed 's/^/    | /'
    printf '%s\n' "$log" | grep -v '^@' >"$RUN_DIR/$name.run" || true
    printf '%s\n' "$log" | grep '^@' | sed 's/^@//' >"$RUN_DIR/$name.figures" || true
    if [ $status = 124 ]; then
        echo "    $name: QEMU timed out after $QEMU_TIMEOUT s" >&2
        return 1
    elif [ $status != 0 ]; then
        echo "    $name: the image exited with failure (status $status)" >&2
        return 1
    fi
}

# compare_figures EXPECTED FRESH: every figure of FRESH must have an
# expected value, every expected one must be measured, none may grow beyond
# the margin.
compare_figures() {
    awk -v pct="$FIGURE_MARGIN_PCT" -v abs="$FIGURE_MARGIN_ABS" '
        /^#/ || NF < 5 { next }
        FNR == NR { old[$1 " " $2 " " $3 " " $4] = $5; next }
        { k = $1 " " $2 " " $3 " " $4; seen[k] = 1
          if (!(k in old)) { printf "    no expected value for \"%s\" (%d)\n", k, $5 > "/dev/stderr"; bad = 1; next }
          lim = old[k] * (1 + pct / 100); if (lim < old[k] + abs) lim = old[k] + abs
          low = old[k] * (1 - pct / 100); if (low > old[k] - abs) low = old[k] - abs
          if ($5 > lim) { printf "    REGRESSION %s: %d -> %d (+%.1f %%, margin %d %% and %d)\n", k, old[k], $5, 100 * ($5 / old[k] - 1), pct, abs > "/dev/stderr"; bad = 1 }
          else if ($5 < low) { printf "    note: %s improved %d -> %d; re-bless to keep it: scripts/target.sh qemu --bless\n", k, old[k], $5 } }
        END { for (k in old) if (!(k in seen)) { printf "    expected figure \"%s\" was not measured\n", k > "/dev/stderr"; bad = 1 }
              exit bad }
    ' "$1" "$2"
}

# report_targets FIGURES: issue 13's firmware-cost targets, reported (they
# are not met yet, so they do not fail the run; a regression does, above).
report_targets() {
    awk '
        BEGIN { t["puma560 inverse_dynamics"] = 3000; t["puma560 control_step_mean"] = 4000
                t["planar_2r control_step_mean"] = 800
                t["puma560 controller_bytes"] = 4096; t["planar_2r controller_bytes"] = 1536 }
        ($1 == "icount" || $1 == "ram") && (($3 " " $4) in t) {
            lim = t[$3 " " $4]
            printf "    target %-9s %-28s %6d <= %4d: %s\n", $2, $3 " " $4, $5, lim, ($5 <= lim ? "met" : sprintf("missed (%.1fx)", $5 / lim))
        }' "$1"
}

cmd_qemu() {
    say "QEMU images (mps2-an386, Cortex-M4F, -icount shift=0)"
    build_images
    mkdir -p ci/expected "$RUN_DIR"
    local out fail=0 figures="$RUN_DIR/qemu-icount.txt"
    out="$(tdir)/images"
    {
        echo "# Cortex-M4F figures of the QEMU image (mps2-an386), measured by"
        echo "# scripts/target.sh qemu and blessed with --bless (toolchain: $ROUTE route):"
        echo "#   icount  executed instructions per call (-icount shift=0: SysTick ticks x 40,"
        echo "#           median of 5 windows of 32 calls, empty window subtracted); control"
        echo "#           steps: mean / max over the 1101 steps of the closed-loop run"
        echo "#   stack   peak stack bytes of one control step (stack painting)"
        echo "#   ram     size_of of what a board keeps in static RAM per preset, bytes"
        echo "#   flash   code bytes reachable from the preset's control step (call graph)"
        echo "# A run fails if a figure grows by more than $FIGURE_MARGIN_PCT % and $FIGURE_MARGIN_ABS units."
        echo "# kind trig preset what value"
    } >"$figures"
    for trig in libm micromath; do
        local elf="$out/qemu-demo-$trig.elf" name=qemu-demo
        [ $trig = micromath ] && name=qemu-demo-micromath
        run_image "$name" "$elf" || fail=1
        cat "$RUN_DIR/$name.figures" >>"$figures"
        expect_run "$name" "$RUN_DIR/$name.run" || fail=1
        check_size "$name" "$elf" || fail=1
        # Flash taken by each preset's control step: code reachable from it
        # (panic entry points are leaves: their formatting is not counted).
        for preset in 2r:planar_2r 6r:puma560; do
            local bytes
            bytes=$(scripts/target-callgraph.sh "$elf" "^gb_cp_step_${preset%%:*}\$" "$PANICS" panic |
                sed -n 's/.* functions, \([0-9]*\) code bytes.*/\1/p')
            echo "flash $trig ${preset#*:} control_step_code_bytes $bytes" >>"$figures"
        done
    done
    # Cost against chain length (7-joint arm, 2-12-joint chains): a third
    # image; its output is compared, its counts recorded (size not tracked).
    run_image qemu-demo-scaling "$out/qemu-demo-scaling.elf" || fail=1
    expect_run qemu-demo-scaling "$RUN_DIR/qemu-demo-scaling.run" || fail=1
    grep -E '^icount [a-z]+ (arm7|chain[0-9]+) ' "$RUN_DIR/qemu-demo-scaling.figures" >>"$figures" || true
    echo "    figures of this run: $figures"
    grep -v '^#' "$figures" | sed 's/^/    /'
    if [ $bless = 1 ]; then
        cp "$figures" ci/expected/qemu-icount.txt
        echo "    blessed ci/expected/qemu-icount.txt"
    elif [ ! -f ci/expected/qemu-icount.txt ]; then
        echo "    no ci/expected/qemu-icount.txt; bless with: scripts/target.sh qemu --bless" >&2
        fail=1
    elif ! compare_figures ci/expected/qemu-icount.txt "$figures"; then
        echo "    figures differ from ci/expected/qemu-icount.txt beyond the margin (above)" >&2
        fail=1
    else
        echo "    every figure within $FIGURE_MARGIN_PCT % (and $FIGURE_MARGIN_ABS) of ci/expected/qemu-icount.txt"
    fi
    report_targets "$figures"
    [ $fail = 0 ] || die "QEMU run (see above)"
}

# The QEMU image of one robot file (see --robot above).
cmd_qemu_robot() {
    local file=$1
    [ -f "$file" ] || die "--robot $file: no such file"
    local abs work start=
    abs="$(cd "$(dirname "$file")" && pwd)/$(basename "$file")"
    work="$root/target/qemu-robot"
    mkdir -p "$work"
    if [ -n "$scenario" ]; then
        [ -f "$scenario" ] || die "--scenario $scenario: no such file"
        start="$work/start.txt"
        robot_start_of_scenario "$scenario" "$start"
    fi
    say "QEMU image for the robot file $file${scenario:+ and the scenario $scenario}"
    # Cargo's own lines are the progress (the first build also compiles
    # core for the target: minutes on a loaded machine).
    echo "    building the qemu-robot image (cargo's progress below)"
    GEARBOT_ROBOT="$abs" GEARBOT_START="$start" tcargo "$root/firmware" build --release --locked --bin qemu-robot 2>&1 |
        grep --line-buffered -E '^ *(Compiling|Finished|error|warning)|^error: |^  [|=-]|^[0-9]* *[|]' | sed -u 's/^ */    /' ||
        die "the qemu-robot image for $file does not build (the error is above: a robot-file error names its file, line and field)"
    local elf log status=0 why
    elf="$(tdir)/$TARGET/release/qemu-robot"
    # The model is built at build time (the codegen's static MODEL, in
    # flash): the image holds no Model::new (a symbol of its own, never
    # inlined) and nothing in it may reach f64 soft-float (the build-time
    # f64 stays on the host). The run's reporting formats through core::fmt,
    # whose indirect calls the walk lists rather than forbids here (the
    # control path's own check, `check`, forbids them).
    if llvm-nm-22 -C "$elf" | grep -E ' <gearbot_core::model::Model<f(32|64), [0-9]+>>::new$'; then
        die "qemu-robot: the image builds a model at boot (Model::new above); use the build-time robot::MODEL"
    fi
    echo "    no Model::new in the image (the model is the build-time robot::MODEL)"
    INDIRECT=list scripts/target-callgraph.sh "$elf" '10qemu_robot3run$|qemu_robot18___cortex_m_rt_main$' "$SOFT_DOUBLE" soft-double >/dev/null ||
        die "qemu-robot: f64 soft-float reachable from its main (see: scripts/target-callgraph.sh $elf qemu_robot3run '$SOFT_DOUBLE')"
    echo "    no f64 soft-float routine reachable from the image's main"
    echo "    running it on QEMU (mps2-an386; 10-30 s)"
    log=$(run_qemu "$elf") || status=$?
    printf '%s\n' "$log" | grep -v '^@' | sed 's/^/    | /'
    printf '%s\n' "$log" | grep -E '^@(icount|stack) ' | sed 's/^@/    /' || true
    [ $status = 124 ] && die "qemu-robot ($file): QEMU timed out after $QEMU_TIMEOUT s"
    if [ $status != 0 ]; then
        why=$(printf '%s\n' "$log" | sed -n 's/^FAIL: //p' | tail -1)
        die "qemu-robot ($file): ${why:-the image failed (status $status) without saying why}"
    fi
    robot_same_model "$abs" "$log" "$work"
    echo "    qemu-robot ($file): PASS"
}

# robot_start_of_scenario SCENARIO OUT: the scenario's start pose and first
# move, resolved by host-sim (IK done, every default filled), as the lines
# `initial = [..]`, `target = [..]`, `duration = ..` the image's build
# script reads.
robot_start_of_scenario() {
    local hs="$root/target/release/host-sim" resolved="$work/scenario.resolved.toml"
    (cd "$root" && cargo build --release -q -p host-sim) || die "host-sim does not build"
    "$hs" resolve "$1" --out "$resolved" --force >/dev/null || die "--scenario $1: host-sim resolve failed (above)"
    echo "scenario = $1" >"$2"
    awk '
        /^\[/ { sec = $0 }
        sec == "[trajectory]" && $1 == "initial" { print }
        sec == "[[trajectory.moves]]" && !done && ($1 == "target" || $1 == "duration") { print; if (++n == 2) done = 1 }
    ' "$resolved" >>"$2"
    grep -q '^initial' "$2" || die "--scenario $1: its resolved [trajectory] has no initial pose"
    grep -q '^target' "$2" || die "--scenario $1: the image plays a joint move ([[trajectory.moves]] with a target); the scenario has none"
    echo "    start and move from $1: $(grep -v '^scenario' "$2" | tr '\n' ' ')"
}

# Same model on both sides: the image's inverse dynamics at its fixed states
# against host-sim's f32 for the same file, within 1e-5 S (S as in
# tests/tests/f32_vs_f64.rs: max of |tau|, |g|, |M qdd|, |C qd|, from f64).
robot_same_model() {
    local file=$1 log=$2 work=$3
    local hs="$root/target/release/host-sim"
    (cd "$root" && cargo build --release -q -p host-sim) || die "host-sim does not build"
    # "@id [q..] [qd..] [qdd..] | [tau..]" -> CSVs of states and taus.
    printf '%s\n' "$log" | awk -v dir="$work" '
        /^@id / { gsub(/[][,|]/, " "); n = (NF - 1) / 4
            if (!hdr) { h = ""; for (p = 1; p <= 3; p++) for (j = 1; j <= n; j++)
                    h = h (h == "" ? "" : ",") (p == 1 ? "q" : p == 2 ? "qd" : "qdd") j
                print h > (dir "/states.csv"); print h > (dir "/g.csv")
                print h > (dir "/mqdd.csv"); print h > (dir "/cqd.csv"); hdr = 1 }
            s = g = m = c = t = ""
            for (i = 2; i <= 1 + 3 * n; i++) { v = $i; k = int((i - 2) / n)
                s = s (i > 2 ? "," : "") v
                g = g (i > 2 ? "," : "") (k == 0 ? v : 0)
                m = m (i > 2 ? "," : "") (k == 1 ? 0 : v)
                c = c (i > 2 ? "," : "") (k == 2 ? 0 : v) }
            for (i = 2 + 3 * n; i <= NF; i++) t = t (t == "" ? "" : " ") $i
            print s > (dir "/states.csv"); print g > (dir "/g.csv")
            print m > (dir "/mqdd.csv"); print c > (dir "/cqd.csv"); print t > (dir "/mcu.txt") }'
    [ -s "$work/mcu.txt" ] || die "qemu-robot printed no @id lines"
    local f
    "$hs" inverse-dynamics --robot "$file" --states "$work/states.csv" --out "$work/host32.csv" \
        --precision f32 --friction exact >/dev/null || die "host-sim inverse-dynamics failed"
    "$hs" inverse-dynamics --robot "$file" --states "$work/states.csv" --out "$work/host64.csv" \
        --friction exact >/dev/null || die "host-sim inverse-dynamics failed"
    for f in g mqdd cqd; do
        "$hs" inverse-dynamics --robot "$file" --states "$work/$f.csv" --out "$work/$f.out.csv" \
            --friction off >/dev/null || die "host-sim inverse-dynamics failed"
    done
    awk -F'[, ]+' -v dir="$work" '
        function amax(a, n,   i, m) { m = 0; for (i = 1; i <= n; i++) if ((a[i] < 0 ? -a[i] : a[i]) > m) m = (a[i] < 0 ? -a[i] : a[i]); return m }
        FNR == 1 { file++ }
        file == 1 { n = split($0, x, " "); for (i = 1; i <= n; i++) mcu[FNR, i] = x[i]; rows = FNR; next }
        FNR == 1 { next }
        { r = FNR - 1; for (i = 1; i <= NF; i++) v[file, r, i] = $i; nj = NF }
        END { worst = 0; bad = 0
            for (r = 1; r <= rows; r++) {
                for (i = 1; i <= nj; i++) { t64[i] = v[3, r, i]; g[i] = v[4, r, i]
                    mq[i] = v[5, r, i] - g[i]; cq[i] = v[6, r, i] - g[i] }
                S = amax(t64, nj); if (amax(g, nj) > S) S = amax(g, nj)
                if (amax(mq, nj) > S) S = amax(mq, nj); if (amax(cq, nj) > S) S = amax(cq, nj)
                e = 0; for (i = 1; i <= nj; i++) { d = mcu[r, i] - v[2, r, i]; if (d < 0) d = -d; if (d > e) e = d }
                if (e / S > worst) worst = e / S
                if (e > 1e-5 * S) { bad = 1; printf "    state %d: |tau_mcu - tau_host| = %g > 1e-5 S (S = %g)\n", r, e, S }
            }
            printf "    same model: %d states, worst |tau_mcu - tau_host32|_inf / S = %.2e (bound 1e-5)\n", rows, worst
            exit bad }
    ' "$work/mcu.txt" "$work/host32.csv" "$work/host64.csv" "$work/g.out.csv" "$work/mqdd.out.csv" "$work/cqd.out.csv" ||
        die "the image's inverse dynamics differ from host-sim --precision f32 for $file"
}

demangle() { llvm-cxxfilt-22 | sed -E 's/::h?[0-9a-f]{16}//g'; }

cmd_check() {
    say "no panic path, no soft-float double, no allocator on the control path"
    local fail=0 out
    build_images
    out="$(tdir)/images"
    for trig in libm micromath; do
        local elf="$out/qemu-demo-$trig.elf"
        echo "    [$trig] soft-float double routines reachable from gb_cp_* (the control path):"
        scripts/target-callgraph.sh "$elf" '^gb_cp_' "$SOFT_DOUBLE" soft-double-call | demangle | sed 's/^/    /' ||
            { echo "    [$trig] FAIL: __aeabi_d* on the control path" >&2; fail=1; }
        echo "    [$trig] panic entry points reachable from gb_cp_*:"
        scripts/target-callgraph.sh "$elf" '^gb_cp_' "$PANICS" panic-path | demangle | sed 's/^/    /' ||
            { echo "    [$trig] FAIL: panicking branch on the control path" >&2; fail=1; }
        if llvm-nm-22 "$elf" | awk '{ print $NF }' | grep -Eq "^($ALLOC)$"; then
            echo "    [$trig] FAIL: allocator symbol linked:" >&2
            llvm-nm-22 "$elf" | grep -E "$ALLOC" >&2
            fail=1
        else
            echo "    [$trig] no allocator symbol linked"
        fi
        local feat=panic-never
        [ $trig = micromath ] && feat=panic-never,micromath
        echo "    [$trig] panic-never link of the control path (nopanic-check):"
        local log
        if log=$(tcargo "$root/firmware" build --release -q --locked --bin nopanic-check --features $feat 2>&1); then
            echo "    [$trig] links with panic-never: no reachable panic"
        else
            printf '%s\n' "$log" | grep -E 'panic-never|error' | head -5 | sed 's/^/    /' >&2
            echo "    [$trig] FAIL: the control path has a panicking branch (panic-never link failed)" >&2
            fail=1
        fi
    done
    check_boards || fail=1
    # Self-tests: each check must catch a known offender, or it proves nothing.
    echo "    self-test: a known panic must fail the panic-never link"
    local selftest
    selftest=$(tcargo "$root/firmware" build --release -q --locked --bin nopanic-check \
        --features panic-never,nopanic-selftest 2>&1) || true
    if ! printf '%s\n' "$selftest" | grep -q 'error(panic-never)'; then
        echo "    FAIL: nopanic-check with a deliberate panic did not fail on panic-never: the check is vacuous" >&2
        printf '%s\n' "$selftest" | tail -5 >&2
        fail=1
    fi
    echo "    self-test: the call-graph walk must find f64 soft-float in model building"
    local rc=0
    # `measurements` builds both presets at run time (their specs are f64,
    # cast to f32; inlined there since the demo's controllers borrow the
    # models from flash), so its walk must reach __aeabi_d*.
    scripts/target-callgraph.sh "$out/qemu-demo-libm.elf" '9qemu_demo6counts12measurements' "$SOFT_DOUBLE" x >/dev/null || rc=$?
    if [ $rc != 1 ]; then
        echo "    FAIL: the walk from qemu_demo::counts::measurements (presets built in f64) did not find __aeabi_d* (status $rc): the call-graph check is broken" >&2
        fail=1
    fi
    [ $fail = 0 ] || die "check (see above)"
}

# --roots SYM[,SYM...] as one regex over mangled names: a Rust path
# `a::b::c` becomes the run `1a1b1c` of length-prefixed identifiers that
# both manglings (legacy _ZN..., v0 _R...) spell it with (so it also
# matches the items below it: closures, async bodies); a C symbol (an
# interrupt handler, a #[no_mangle] fn) is matched whole.
roots_regex() {
    local sym part re out=() syms
    IFS=, read -ra syms <<<"$1"
    for sym in "${syms[@]}"; do
        if [[ $sym == *::* ]]; then
            re='(^|[^0-9])'
            # (v0 puts a `_` between the length and an identifier that
            # starts with `_` or a digit)
            for part in ${sym//::/ }; do re+="${#part}_?$part"; done
        else
            re="^$sym\$"
        fi
        out+=("$re")
    done
    local IFS='|'
    echo "${out[*]}"
}

# The user tool: the control path's panic and f64 walks on any image.
# Status 0: nothing reachable; 1: something is (each chain printed);
# 2: a root or the image is missing.
cmd_check_elf() {
    [ -f "$elf" ] || { echo "target.sh: --elf $elf: no such file" >&2; return 2; }
    [ -n "$roots" ] || { echo "target.sh: check --elf FILE needs --roots SYM[,SYM...]" >&2; return 2; }
    have "${OBJDUMP:-llvm-objdump-22}" || die "llvm-objdump-22 is missing (apt-get install llvm-22, or set OBJDUMP)"
    local re rc fail=0 walk
    re=$(roots_regex "$roots")
    say "call-graph check of $elf from $roots (INDIRECT=${INDIRECT:-forbid})"
    local stale=${ALLOW_STALE:-fail}
    for walk in "panic-path|$BOARD_PANICS|panic entry points" "soft-double-call|$SOFT_DOUBLE|f64 soft-float routines"; do
        local label=${walk%%|*} rest=${walk#*|}
        local forbid=${rest%|*} what=${rest##*|}
        echo "    $what reachable from the roots:"
        rc=0
        ALLOW_STALE=$stale scripts/target-callgraph.sh "$elf" "$re" "$forbid" "$label" | demangle | sed 's/^/    /' || rc=$?
        stale=ignore # the f64 walk: the panic entries are not its
        [ $rc = 2 ] && { echo "    no function in $elf matches --roots $roots (regex $re)" >&2; return 2; }
        [ $rc = 0 ] || fail=1
    done
    [ $fail = 0 ] && echo "    $elf: no panic, no f64 and no unfollowed indirect call reachable from $roots"
    return $fail
}

# The handlers of an image's vector table (every exception and interrupt
# entry but the stack pointer and Reset), as a regex of their symbols
# (every name at each address, so that objdump's label for it matches).
vector_roots() { # ELF
    local elf=$1 addrs
    addrs=$(llvm-objdump-22 -s -j .vector_table "$elf" | awk '
        /^ [0-9a-f]+ / { for (i = 2; i <= 5; i++) if (length($i) == 8) {
            w = $i; print substr(w, 7, 2) substr(w, 5, 2) substr(w, 3, 2) substr(w, 1, 2) } }' |
        awk 'NR > 2 && $1 != "00000000"' | sort -u | tr '\n' ' ')
    llvm-nm-22 "$elf" | awk -v addrs="$addrs" '
        BEGIN { n = split(addrs, a, " "); for (i = 1; i <= n; i++) {
            h = a[i]; d = index("0123456789abcdef", substr(h, 8, 1)) - 1
            d = d - d % 2; want[substr(h, 1, 7) substr("0123456789abcdef", d + 1, 1)] = 1 } }
        ($2 == "T" || $2 == "t") && ($1 in want) { names = names (names == "" ? "" : "|") $3 }
        END { print "^(" names ")$" }'
}

# The board binaries, what is flashed (real peripherals, whose error
# branches the QEMU mocks compile out): from every handler of the vector
# table (control interrupts, RTIC tasks, DMA and time-driver interrupts,
# HardFault, DefaultHandler) and the roots boards/NAME/callgraph.txt names
# (`root SYM`: tasks an executor polls from main), no panic entry point and
# no f64 routine may be reachable, and every indirect call is resolved by
# that file (`indirect` lines) or fails; a panic site the HAL or executor
# keeps is accepted only with its reason there (`panic` lines), and an
# entry that matches nothing fails (see scripts/target-callgraph.sh).
check_boards() {
    local b elf rc=0 extra re allow
    for b in $(board_dirs); do
        elf=$(build_board "$b") || { echo "    [$b] FAIL: boards/$b does not build" >&2; rc=1; continue; }
        allow="$root/boards/$b/callgraph.txt"
        extra=
        [ -f "$allow" ] && extra=$(awk '$1 == "root" { printf ",%s", $2 }' "$allow")
        re=$(vector_roots "$elf")
        [ -n "$extra" ] && re="$re|$(roots_regex "${extra#,}")"
        [ -f "$allow" ] || allow=
        echo "    [$b] panic entry points reachable from the vector table${extra:+ and ${extra#,}}:"
        ALLOW=$allow scripts/target-callgraph.sh "$elf" "$re" "$BOARD_PANICS" panic-path | demangle | sed 's/^/    /' ||
            { echo "    [$b] FAIL: a panic or an unresolved indirect call is reachable from a handler or task" >&2; rc=1; }
        echo "    [$b] soft-float double routines reachable from the same roots:"
        ALLOW=$allow ALLOW_STALE=ignore scripts/target-callgraph.sh "$elf" "$re" "$SOFT_DOUBLE" soft-double-call |
            demangle | grep -v '^  allowed: ' | sed 's/^/    /' ||
            { echo "    [$b] FAIL: f64 routine reachable from a handler or task" >&2; rc=1; }
    done
    # Self-tests: the walk must catch a planted panic (a root that only
    # panics), a conditional call (bl<cc>), an unresolved indirect call and
    # a stale allow entry, or it proves nothing.
    check_selftests "$elf" || rc=1
    return $rc
}

check_selftests() { # ELF (any board image)
    local elf=$1 rc tmp
    rc=0
    (elf=$elf roots=core::option::expect_failed cmd_check_elf) >/dev/null || rc=$?
    [ $rc = 1 ] || { echo "    FAIL: check --elf missed the planted panic (status $rc): the tool is vacuous" >&2; return 1; }
    echo "    self-test: check --elf reports a planted panic (root core::option::expect_failed)"
    rc=0
    (elf=$elf roots=no_such::function cmd_check_elf) >/dev/null 2>&1 || rc=$?
    [ $rc = 2 ] || { echo "    FAIL: check --elf with a root in no function did not fail with status 2 (got $rc)" >&2; return 1; }
    echo "    self-test: check --elf refuses a root that matches no function"
    tmp=$(mktemp)
    printf 'panic no_such::caller core::panicking::panic reason\n' >"$tmp"
    rc=0
    ALLOW=$tmp scripts/target-callgraph.sh "$elf" "$(vector_roots "$elf")" '^no_such_symbol$' x >/dev/null || rc=$?
    rm -f "$tmp"
    [ $rc = 1 ] || { echo "    FAIL: a stale allow entry did not fail the walk (status $rc)" >&2; return 1; }
    echo "    self-test: an allow entry that matches no site fails the walk"
    selftest_walker || return 1
}

# The walker on a hand-made listing: a conditional call (blne in an IT
# block) to a panic and an indirect call (blx r3) must both be found.
selftest_walker() {
    local rc=0 out tmp a2l
    # (awk runs addr2line through sh: a script, not a bash function)
    a2l=$(mktemp)
    printf '#!/bin/sh\necho src/hal.rs:7\n' >"$a2l"
    chmod +x "$a2l"
    out=$(OBJDUMP=selftest_objdump ADDR2LINE=$a2l scripts/target-callgraph.sh /dev/null '^root$' 'core9panicking' panic) || rc=$?
    if [ $rc != 1 ] || ! grep -q 'root -> _ZN4core9panicking5panic' <<<"$out" || ! grep -q 'indirect call' <<<"$out"; then
        printf '%s\n' "$out" >&2
        echo "    FAIL: the walker missed a blne to a panic or a blx rN (status $rc)" >&2
        return 1
    fi
    echo "    self-test: the walker follows bl<cc> and reports blx rN"
    # An allow entry for the panic's line must excuse it, and only it: the
    # indirect call stays an offender.
    tmp=$(mktemp)
    echo 'panic hal.rs:7 the self-test site' >"$tmp"
    rc=0
    out=$(ALLOW=$tmp OBJDUMP=selftest_objdump ADDR2LINE=$a2l scripts/target-callgraph.sh /dev/null '^root$' 'core9panicking' panic) || rc=$?
    rm -f "$tmp" "$a2l"
    if [ $rc != 1 ] || ! grep -q '^  allowed: root' <<<"$out" || grep -q 'root -> _ZN4core9panicking5panic.*call at' <<<"$out"; then
        printf '%s\n' "$out" >&2
        echo "    FAIL: an allow entry by source line did not excuse exactly its site (status $rc)" >&2
        return 1
    fi
    echo "    self-test: an allow entry excuses its source line only"
}

selftest_objdump() {
    cat <<'EOF'
00000100 <root>:
     100:      	it	ne
     102:      	blne	0x200 <_ZN4core9panicking5panic17h0000000000000000E>
     106:      	blx	r3
     108:      	bx	lr

00000200 <_ZN4core9panicking5panic17h0000000000000000E>:
     200:      	b	0x200 <_ZN4core9panicking5panic17h0000000000000000E>
EOF
}
export -f selftest_objdump

# Every board example: boards/NAME/ with a Cargo.toml is a cargo package
# of its own (Cargo.lock committed, built --locked) whose binary is NAME's
# package name. Prints each image's size and build time (a clean build
# the first time, then the incremental one).
# (boards/failsafe, a library without a [[bin]], is not an example.)
board_dirs() {
    local d
    for d in "$root"/boards/*/; do
        if [ -f "$d/Cargo.toml" ] && grep -q '^\[\[bin\]\]' "$d/Cargo.toml"; then basename "$d"; fi
    done
}

board_bin() { sed -n 's/^name = "\(.*\)"/\1/p' "$root/boards/$1/Cargo.toml" | head -1; }

build_board() { # NAME -> the image's path
    local t0=$SECONDS
    tcargo "$root/boards/$1" build --release -q --locked >&2 || return 1
    echo "    [$1] built in $((SECONDS - t0)) s" >&2
    echo "$(tdir)/$TARGET/release/$(board_bin "$1")"
}

cmd_board() {
    say "board examples (boards/*)"
    local b elf n=0
    for b in $(board_dirs); do
        elf=$(build_board "$b") || die "boards/$b does not build"
        llvm-size-22 "$elf" | sed 's/^/    /'
        n=$((n + 1))
    done
    [ $n -ge 3 ] || die "expected the three board examples under boards/, found $n"
    if [ "${GEARBOT_BOARD_CLIPPY:-0}" = 1 ]; then board_clippy || die "clippy on the board examples"; fi
    check_checklist docs/PORTING.md || die "docs/PORTING.md's safety checklist names a line that is not in the example"
    failsafe_qemu || die "the fail-safe test image (firmware/failsafe-test)"
    scripts/count-lines.sh --check docs/PORTING.md | sed 's/^/    /' || die "docs/PORTING.md's line counts are stale"
}

# The safety checklist of docs/PORTING.md: each row's cells for the three
# examples (columns 3-5: stm32f4, stm32f4-rtic, stm32g4-embassy) are code
# fragments that must be in boards/NAME/src/*.rs (`—`: not met, said in the
# row; `(...)`: met by a check, not a line). Prints where each one is.
check_checklist() { # FILE.md
    local doc=$1 bad=0 row n col name frag hit
    local names=(stm32f4 stm32f4-rtic stm32g4-embassy)
    while IFS= read -r row; do
        n=$(awk -F'|' '{ gsub(/ /, "", $2); print $2 }' <<<"$row")
        for col in 0 1 2; do
            name=${names[$col]}
            frag=$(sed 's/\\|/\x01/g' <<<"$row" | awk -F'|' -v c=$((col + 4)) '{ print $c }' |
                sed -e 's/^ *//' -e 's/ *$//' -e 's/\x01/|/g')
            case $frag in "—" | \(*) continue ;; esac
            frag=${frag#\`}
            frag=${frag%\`}
            hit=$(cd "$root/boards/$name/src" && grep -nF -- "$frag" *.rs | head -1 | cut -d: -f1,2)
            if [ -z "$hit" ]; then
                echo "    checklist row $n, $name: \`$frag\` is in no boards/$name/src/*.rs" >&2
                bad=1
            else
                echo "    checklist row $n, $name: boards/$name/src/$hit"
            fi
        done
    done < <(awk '/^## Safety checklist/ { on = 1; next } /^## / { on = 0 } on && /^\| [0-9]+ \|/' "$doc")
    return $bad
}

# Clippy on each board example for the target (GEARBOT_BOARD_CLIPPY=1:
# not in the test command by default, its first run checks every
# dependency again, about 2.5 min CPU for the three; Debian's
# rust-web-clippy, /usr/bin first on PATH so cargo-clippy runs /usr/bin/cargo).
board_clippy() {
    local b
    for b in $(board_dirs); do
        echo "    [$b] clippy -D warnings"
        (cd "$root/boards/$b" && PATH=/usr/bin:$PATH CARGO_TARGET_DIR="$(tdir)" RUSTC_BOOTSTRAP=1 RUSTC=/usr/bin/rustc \
            /usr/bin/cargo clippy --release -q --locked -Zbuild-std=core --target $TARGET -- -D warnings) || return 1
    done
}

# The boards' fail-safe (boards/failsafe) in QEMU: a forced panic,
# HardFault and unhandled interrupt, each run through the handlers the
# boards use, and the registers they leave (ci/expected/failsafe-test.run).
failsafe_qemu() {
    local elf
    mkdir -p "$RUN_DIR"
    tcargo "$root/firmware/failsafe-test" build --release -q --locked || return 1
    elf="$(tdir)/$TARGET/release/failsafe-test"
    echo "    [failsafe-test] QEMU mps2-an386: panic, HardFault, DefaultHandler"
    run_image failsafe-test "$elf" || return 1
    expect_run failsafe-test "$RUN_DIR/failsafe-test.run"
}

# The processor-in-the-loop image (firmware/pil) for one robot file.
cmd_pil_image() {
    local robot=${GEARBOT_ROBOT:-$root/firmware/pil/robot.toml} out name
    [ -f "$robot" ] || die "GEARBOT_ROBOT: no robot file at $robot"
    robot=$(cd "$(dirname "$robot")" && pwd)/$(basename "$robot")
    name=$(basename "$robot" .toml)
    out="$(tdir)/images"
    mkdir -p "$out"
    echo "target.sh: building the PIL image for $name (about a minute the first time)" >&2
    # One build at a time: every robot's image is the same cargo output
    # (`release/pil`), so a second build could replace it between another's
    # build and its copy (the PIL tests run in parallel).
    (
        flock 9
        GEARBOT_ROBOT=$robot tcargo "$root/firmware" build --release -q --locked --bin pil >&2 ||
            die "firmware/pil ($robot) does not build"
        cp "$(tdir)/$TARGET/release/pil" "$out/pil-$name.elf.part"
        mv "$out/pil-$name.elf.part" "$out/pil-$name.elf"
    ) 9>"$out/.pil-build.lock" || exit 1
    echo "image: $out/pil-$name.elf"
}

case $cmd in
    install) cmd_install ;;
    pil-image) cmd_install >/dev/null && cmd_pil_image ;;
    build) cmd_install >/dev/null && cmd_build ;;
    check) if [ -n "$elf$roots" ]; then
        st=0
        cmd_check_elf || st=$?
        [ $st = 0 ] || exit $st
    else cmd_install >/dev/null && cmd_check; fi ;;
    qemu) cmd_install >/dev/null && if [ -n "$robot" ]; then cmd_qemu_robot "$robot"; else cmd_qemu; fi ;;
    board) cmd_install >/dev/null && cmd_board ;;
    all)
        cmd_install
        cmd_build
        cmd_qemu
        cmd_check
        cmd_board
        ;;
    *)
        awk 'NR > 1 && /^#/ { sub(/^# ?/, ""); print; next } NR > 1 { exit }' "$0"
        exit 2
        ;;
esac
echo "target.sh $cmd: ok"
