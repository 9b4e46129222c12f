#!/usr/bin/env bash
# Call-graph check of a Cortex-M ELF: walks direct calls and tail calls
# (bl / b / b.w / b<cond>.w to a symbol) from the functions whose names match
# ROOTS, and fails if any function whose name matches FORBID is reachable.
# Prints the call chain to each offender. Indirect calls (blx rN) cannot be
# followed; they are listed so a reviewer can see them.
#
#   scripts/target-callgraph.sh ELF ROOTS_REGEX FORBID_REGEX [LABEL]
#
# Needs llvm-objdump (llvm-objdump-22 from Debian's llvm-22, or OBJDUMP=...).
set -euo pipefail
elf=$1 roots=$2 forbid=$3 label=${4:-forbidden}
objdump=${OBJDUMP:-llvm-objdump-22}
"$objdump" -d --no-show-raw-insn "$elf" | awk -v roots="$roots" -v forbid="$forbid" -v label="$label" '
/^[0-9a-f]+ <[^>]+>:$/ {
    cur = $2; sub(/^</, "", cur); sub(/>:$/, "", cur); fn[cur] = 1; next
}
cur != "" && /<[^>]+>/ {
    # the mnemonic is the first field after the address
    m = $2
    if (m !~ /^(bl|blx|b|b\.w|b\.n|b(eq|ne|cs|hs|cc|lo|mi|pl|vs|vc|hi|ls|ge|lt|gt|le)(\.w|\.n)?|cbz|cbnz)$/) next
    t = $0; sub(/^[^<]*</, "", t); sub(/>.*$/, "", t); sub(/\+0x[0-9a-f]+$/, "", t)
    if (t != cur && !((cur SUBSEP t) in edge)) { edge[cur SUBSEP t] = 1; succ[cur] = succ[cur] " " t }
    next
}
cur != "" && $2 ~ /^blx$/ && $3 ~ /^r[0-9]+|^lr|^ip/ { indirect[cur] = 1 }
END {
    n = 0
    for (f in fn) if (f ~ roots) { queue[n++] = f; seen[f] = 1; parent[f] = "" }
    if (n == 0) { printf "callgraph: no root function matches /%s/\n", roots; exit 2 }
    nroots = n
    for (i = 0; i < n; i++) {
        f = queue[i]; k = split(succ[f], s, " ")
        for (j = 1; j <= k; j++) if (!(s[j] in seen)) { seen[s[j]] = 1; parent[s[j]] = f; queue[n++] = s[j] }
    }
    bad = 0
    for (i = 0; i < n; i++) {
        f = queue[i]
        if (f ~ forbid) {
            chain = f; p = parent[f]
            while (p != "") { chain = p " -> " chain; p = parent[p] }
            printf "  %s reachable: %s\n", label, chain; bad++
        }
        if (f in indirect) printf "  note: indirect call in %s (not followed)\n", f
    }
    printf "callgraph: %d roots, %d reachable functions, %d %s\n", nroots, n, bad, label
    exit bad > 0 ? 1 : 0
}'
