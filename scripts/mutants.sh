#!/usr/bin/env bash
# Mutation testing with cargo-mutants: plants one small bug at a time in the
# library crates (gearbot-core, gearbot-fw, gearbot-pil, gearbot-robot,
# host-sim with its identification) and runs the tests that should catch it
# (release builds). The whole set is cut into SHARDS slices; CI runs one
# slice per commit, so that every mutant is tried over SHARDS runs.
#
#   scripts/mutants.sh --ci          the slice of HEAD, in place, each
#                                    crate's own tests first (what
#                                    scripts/test-all.sh runs; minutes)
#   scripts/mutants.sh --which [REV] print the slice REV (default HEAD)
#                                    selects and its mutants, run nothing
#   scripts/mutants.sh --shard K     slice K (0 … SHARDS-1), in a copy
#   scripts/mutants.sh --list        list the whole set, run nothing
#   scripts/mutants.sh --sample GROUP R/M
#                                    a sample for the crate's score: slice
#                                    R/M of GROUP's mutants, in place, first
#                                    against the crate's own tests, then
#                                    each survivor against all the tests
#                                    group_args names (README "Testing")
#   scripts/mutants.sh [GROUP…]      every mutant of these groups, in a copy
#                                    (core fw pil robot host-sim; none: all;
#                                    days on 2 cores, see README "Testing")
#
# The slice of a commit is K = (first-parent commit count) mod SHARDS: each
# commit on main moves it on by one (each group's own slice is K plus the
# group's offset, mod SHARDS). --which lists the mutants of the work tree's
# sources (a commit other than HEAD: check it out first). Anything after `--` goes to cargo
# mutants (e.g. `-- --re beyond`). A mutant no test catches ("missed")
# fails the run unless mutants/accepted.txt lists it with the reason it may
# survive; a timeout counts as caught (cargo-mutants' own rule: the tests
# did not pass); an unviable mutant (it does not compile) is not counted.
# Results: target/mutants/<group>/mutants.out/ (caught.txt, missed.txt, …).
# Installs the pinned cargo-mutants if another or none is installed.
set -euo pipefail
cd "$(dirname "$0")/.."

# The slice count: the whole set (about 10 500 mutants) over SHARDS gives
# 0–5 mutants a slice, at most one a group, 1.75 on average (README
# "Testing" has the measured cost per mutant: a host-sim mutant, in 65 %
# of the slices, costs about 2 min of the CI run).
SHARDS=6000
MUTANTS_VERSION=25.3.1

mode=groups
rev=HEAD
shard=
groups=()
extra=()
while [ $# -gt 0 ]; do
    case $1 in
        --ci) mode=ci ;;
        --which)
            mode=which
            if [ $# -gt 1 ] && [ "${2#-}" = "$2" ]; then rev=$2; shift; fi
            ;;
        --shard) mode=shard; shard=${2:?--shard needs a slice number}; shift ;;
        --list) mode=list ;;
        --sample)
            mode=sample
            groups=("${2:?--sample needs a group}")
            shard=${3:?--sample needs a slice R/M}
            shift 2
            ;;
        core | fw | pil | robot | host-sim) groups+=("$1") ;;
        --) shift; extra=("$@"); break ;;
        *) echo "mutants.sh: unknown argument $1 (see the header of $0)" >&2; exit 2 ;;
    esac
    shift
done
[ ${#groups[@]} -gt 0 ] || groups=(core fw pil robot host-sim)

# group_args GROUP: the mutated package and the packages whose tests must
# catch its mutants.
group_args() {
    case $1 in
        # gearbot-core is tested mostly by the cross-checks of gearbot-tests.
        core) echo "-p gearbot-core --test-package gearbot-core --test-package gearbot-tests" ;;
        fw) echo "-p gearbot-fw --test-package gearbot-fw" ;;
        # The firmware builder (firmware.rs) runs in every host-sim scenario.
        pil) echo "-p gearbot-pil --test-package gearbot-pil --test-package host-sim" ;;
        # host-sim reads every robot file and URDF through gearbot-robot.
        robot) echo "-p gearbot-robot --test-package gearbot-robot --test-package host-sim" ;;
        host-sim) echo "-p host-sim --test-package host-sim" ;;
    esac
}

# own_args GROUP: the mutated package tested by its own tests only (a
# sample's cheap first pass: what they catch, the whole set catches too).
own_args() {
    local p
    p=$(group_args "$1" | awk '{ print $2 }')
    echo "-p $p --test-package $p"
}

# group_offset GROUP: where in the cycle the group's slices start, so that
# the two smaller groups tested by host-sim's slow suite (pil: 259
# mutants, commit slices 0…258; robot: 1 066, commit slices 3 300…4 365)
# fall on different commits.
group_offset() {
    case $1 in
        robot) echo 2700 ;;
        *) echo 0 ;;
    esac
}

# group_shard GROUP K: the group's slice number in commit slice K.
group_shard() { echo $((($2 + $(group_offset "$1")) % SHARDS)); }

# The slice of a commit.
shard_of() {
    local count
    count=$(git rev-list --count --first-parent "$1")
    echo $((count % SHARDS))
}

install() {
    if [ "$(cargo mutants --version 2>/dev/null)" != "cargo-mutants $MUTANTS_VERSION" ]; then
        # --debug: the tool only plants mutants and runs cargo, so its
        # optimised build buys nothing; unoptimised it builds in half the
        # time (measured: 56 s against 1 min 54 s on an idle 2-core machine;
        # listing one crate's mutants then takes 1.1 s instead of 0.2 s).
        echo "==> installing cargo-mutants $MUTANTS_VERSION (cargo install --locked --debug; about a minute, once per machine)"
        nice -n 10 cargo install --locked --debug cargo-mutants --version "$MUTANTS_VERSION"
    fi
}

# Per-mutant test timeout, s: a mutant that loops forever counts as caught
# once it runs out. The unmutated host-sim tests take about 2 min of CPU.
TIMEOUT=${MUTANTS_TIMEOUT:-600}
common=(--timeout "$TIMEOUT" --no-shuffle --profile release)
# After `--`: cargo test's own arguments (no doctests: they are slow to
# build and test examples, not logic).
test_args=(-- --lib --tests)

# run GROUP ARGS...: one cargo mutants run of GROUP into target/mutants/GROUP.
run() {
    local group=$1
    shift
    local out="target/mutants/$group"
    mkdir -p "$out"
    # shellcheck disable=SC2046
    set -- $(group_args "$group") "$@"
    echo "==> cargo mutants: $group $* (results in $out/mutants.out)"
    local status=0
    nice -n 10 cargo mutants "${common[@]}" --output "$out" "$@" "${extra[@]}" "${test_args[@]}" ||
        status=$?
    # 0: all caught; 2: some missed; 3: some timed out (caught); 4: the
    # unmutated tree fails its tests; anything else is an error.
    case $status in
        0 | 2 | 3) ;;
        *) echo "mutants.sh: cargo mutants failed (status $status) on $group" >&2; return 1 ;;
    esac
    check_survivors "$out/mutants.out"
}

# A mutant's name without its line:column (they move with edits).
strip_position() { sed -E 's/^([^:]+):[0-9]+:[0-9]+: /\1: /'; }

# check_survivors DIR: every missed mutant must be accepted, with a reason.
check_survivors() {
    local dir=$1 accepted=mutants/accepted.txt
    local caught missed timeout unviable
    caught=$(wc -l 2>/dev/null <"$dir/caught.txt" || echo 0)
    missed=$(wc -l 2>/dev/null <"$dir/missed.txt" || echo 0)
    timeout=$(wc -l 2>/dev/null <"$dir/timeout.txt" || echo 0)
    unviable=$(wc -l 2>/dev/null <"$dir/unviable.txt" || echo 0)
    echo "    caught $caught, missed $missed, timeout $timeout (caught), unviable $unviable"
    [ "$missed" -gt 0 ] || return 0
    local bad=0 m name
    while IFS= read -r m; do
        name=$(strip_position <<<"$m")
        if awk -F ' [|] ' -v m="$name" '
            /^#/ || NF == 0 { next }
            $1 == m && length($2) > 0 { found = 1 }
            END { exit !found }' "$accepted"; then
            echo "    accepted: $name"
        else
            echo "    MISSED: $m" >&2
            echo "        no test fails with this change (the diff: $dir/diff/)." >&2
            echo "        Add a test that catches it; if no test can (the mutant does what" >&2
            echo "        the code does), add this line with the reason to $accepted:" >&2
            echo "        $name | WHY NO TEST CAN TELL" >&2
            bad=1
        fi
    done <"$dir/missed.txt"
    if [ $bad = 1 ]; then
        echo "mutants.sh: mutants survived that no test catches (rerun: scripts/mutants.sh --shard ${shard:-K})" >&2
        return 1
    fi
}

# run_slice K [EXTRA...]: slice K of every group.
run_slice() {
    local k=$1 g bad=0
    shift
    shard=$k
    echo "==> mutation slice $k/$SHARDS"
    for g in "${groups[@]}"; do
        run "$g" --shard "$(group_shard "$g" "$k")/$SHARDS" "$@" || bad=1
    done
    return $bad
}

# sample GROUP R/M: slice R/M of GROUP, in place. The mutants the crate's
# own tests leave alive are run again, by name, against every package
# group_args names (what the crate's own tests catch, the full set catches
# too), so the result is that of the group's full test set at a fraction
# of the cost. Results: target/mutants/sample-GROUP-R-of-M/{own,full}/mutants.out.
sample() {
    local group=$1 slice=$2 out="target/mutants/sample-$1-${2%/*}-of-${2#*/}"
    rm -rf "$out"
    mkdir -p "$out"
    local t0 t1
    t0=$(date +%s)
    # shellcheck disable=SC2046
    sample_run "$out/own" $(own_args "$group") --shard "$slice"
    local dir="$out/own/mutants.out"
    local caught timeout unviable missed
    caught=$(count "$dir/caught.txt")
    timeout=$(count "$dir/timeout.txt")
    unviable=$(count "$dir/unviable.txt")
    missed=$(count "$dir/missed.txt")
    t1=$(date +%s)
    echo "    own tests: caught $caught, timeout $timeout, missed $missed, unviable $unviable ($((t1 - t0)) s wall)"
    if [ "$missed" -gt 0 ] && [ "$(own_args "$group")" != "$(group_args "$group")" ]; then
        # The survivors' exact names (file:line:column: mutation), as one
        # anchored alternation of escaped regexes.
        local re
        re=$(sed 's#[][\\.*^$+?(){}|]#\\&#g' "$dir/missed.txt" | paste -sd'|')
        # shellcheck disable=SC2046
        sample_run "$out/full" $(group_args "$group") --re "^($re)\$"
        dir="$out/full/mutants.out"
        caught=$((caught + $(count "$dir/caught.txt")))
        timeout=$((timeout + $(count "$dir/timeout.txt")))
        unviable=$((unviable + $(count "$dir/unviable.txt")))
        missed=$(count "$dir/missed.txt")
        echo "    survivors against the full set: $((t1 - t0)) s -> $(($(date +%s) - t0)) s wall"
    fi
    echo "==> sample $group $slice: tested $((caught + timeout + missed)), caught $caught, timeout $timeout (caught), missed $missed, unviable $unviable; $(($(date +%s) - t0)) s wall"
    check_survivors "$dir"
}

# count FILE: its line count (0 when missing).
count() { if [ -f "$1" ]; then wc -l <"$1"; else echo 0; fi; }

# sample_run OUT ARGS...: one in-place cargo mutants run of ARGS into OUT.
sample_run() {
    local out=$1 status=0
    shift
    mkdir -p "$out"
    echo "==> cargo mutants $* (results in $out/mutants.out)"
    nice -n 10 cargo mutants "${common[@]}" --output "$out" --in-place --baseline skip "$@" \
        "${extra[@]}" "${test_args[@]}" || status=$?
    case $status in
        0 | 2 | 3) ;;
        *) echo "mutants.sh: cargo mutants failed (status $status)" >&2; return 1 ;;
    esac
}

case $mode in
    sample)
        install
        sample "${groups[0]}" "$shard"
        ;;
    list)
        for g in "${groups[@]}"; do
            # shellcheck disable=SC2046
            cargo mutants --list $(group_args "$g") "${extra[@]}"
        done
        ;;
    which)
        k=$(shard_of "$rev")
        echo "$rev selects slice $k/$SHARDS (scripts/mutants.sh --shard $k runs it):"
        for g in "${groups[@]}"; do
            # shellcheck disable=SC2046
            cargo mutants --list $(group_args "$g") --shard "$(group_shard "$g" "$k")/$SHARDS" "${extra[@]}"
        done
        ;;
    ci)
        install
        # In place (the tree is restored after each mutant; the build reuses
        # target/ from the host tests), no baseline (the host tests just
        # passed). Each crate's own tests first, and only their survivors
        # against the larger set (sample's two passes): a pil, robot or core
        # mutant its crate's tests catch costs no rebuild of host-sim's or
        # gearbot-tests' test binaries (measured: a pil mutant 1 min 49 s
        # against host-sim's tests, seconds against its own).
        k=$(shard_of HEAD)
        shard=$k
        echo "==> mutation slice $k/$SHARDS"
        bad=0
        for g in "${groups[@]}"; do
            sample "$g" "$(group_shard "$g" "$k")/$SHARDS" || bad=1
        done
        exit $bad
        ;;
    shard)
        install
        run_slice "$shard" --baseline skip -j 1
        ;;
    groups)
        install
        bad=0
        for g in "${groups[@]}"; do run "$g" -j 1 || bad=1; done
        exit $bad
        ;;
esac
