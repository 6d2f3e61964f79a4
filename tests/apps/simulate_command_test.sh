#!/usr/bin/env bash
# End-to-end checks of `knitcal simulate` and `knitcal bench step`.
set -u
KNITCAL=$1
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail=0
check() { if ! eval "$2"; then echo "FAIL: $1"; fail=1; else echo "ok: $1"; fi; }

"$KNITCAL" simulate --scene hang --courses 4 --wales 4 --duration 0.01 --frame-every 5 --json -o "$tmp/h.h5" >"$tmp/h.json"; rc=$?
check "hang exits 0" "[ $rc -eq 0 ]"
check "hang file renamed into place" "[ -s '$tmp/h.h5' ] && [ ! -e '$tmp/h.h5.tmp' ]"
check "hang json" "grep -q '\"steps\": 10' '$tmp/h.json' && grep -q '\"converged\": true' '$tmp/h.json'"
if command -v h5ls >/dev/null; then
  check "frames at 0, 5, 10 steps" "[ \$(h5ls '$tmp/h.h5/frames' | wc -l) -eq 3 ]"
  check "step statistics" "h5ls '$tmp/h.h5/steps' | grep -q newton_iterations && h5ls '$tmp/h.h5/steps' | grep -q wall_time && h5ls '$tmp/h.h5/steps' | grep -q retries"
  check "energy per term" "h5dump -a /energy/per_term/columns '$tmp/h.h5' | grep -q stretch"
  check "effects recorded" "h5dump -a /effects/active '$tmp/h.h5' | grep -q gravity"
fi

"$KNITCAL" simulate --scene hang --courses 4 --wales 4 --duration 0.01 --consistent-friction --json -o "$tmp/c.h5" >"$tmp/c.json"; rc=$?
check "hang with consistent friction" "[ $rc -eq 0 ] && grep -q '\"converged\": true' '$tmp/c.json'"
if command -v h5dump >/dev/null; then
  check "consistent friction recorded" "h5dump -a /config '$tmp/c.h5' | grep -q 'consistent_friction = true' && h5dump -a /config '$tmp/h.h5' | grep -q 'consistent_friction = false'"
fi

"$KNITCAL" simulate --scene relax --pattern garter --courses 3 --wales 3 --json -o "$tmp/r.h5" >"$tmp/r.json"; rc=$?
check "relax converges" "[ $rc -eq 0 ] && grep -q '\"converged\": true' '$tmp/r.json' && grep -q '\"effects\": \"stretch,bending,jamming,wrapping,sliding\"' '$tmp/r.json'"

"$KNITCAL" simulate --scene spin -o "$tmp/bad.h5" 2>"$tmp/err"; rc=$?
check "unknown scene" "[ $rc -ne 0 ] && grep -q spin '$tmp/err' && [ ! -e '$tmp/bad.h5' ] && [ ! -e '$tmp/bad.h5.tmp' ]"
"$KNITCAL" simulate --scene hang --duration -1 -o "$tmp/bad.h5" 2>"$tmp/err"; rc=$?
check "negative duration" "[ $rc -ne 0 ] && grep -q duration '$tmp/err' && [ ! -e '$tmp/bad.h5' ]"
"$KNITCAL" simulate --scene hang --effects -inertia -o "$tmp/bad.h5" 2>"$tmp/err"; rc=$?
check "hang without inertia" "[ $rc -ne 0 ] && grep -q inertia '$tmp/err' && [ ! -e '$tmp/bad.h5' ]"
"$KNITCAL" simulate --scene relax --linear-solver lu 2>"$tmp/err"; rc=$?
check "unknown linear solver" "[ $rc -ne 0 ] && grep -q lu '$tmp/err'"

"$KNITCAL" bench step --loops 16 --warmup 1 --steps 2 --json >"$tmp/b.json" 2>"$tmp/b.err"; rc=$?
check "bench step json" "[ $rc -eq 0 ] && [ \$(wc -l <'$tmp/b.json') -eq 2 ] && grep -q us_per_dof_step '$tmp/b.json' && grep -q peak_rss_mb '$tmp/b.json'"
check "bench step progress" "grep -q 'step 3/3 (timed).*left' '$tmp/b.err' && grep -q 'step 1/3 (warm-up)' '$tmp/b.err'"
"$KNITCAL" bench step --loops ten 2>"$tmp/err"; rc=$?
check "bench bad loops" "[ $rc -ne 0 ] && grep -q ten '$tmp/err'"
exit $fail
