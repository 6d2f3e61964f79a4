#!/usr/bin/env bash
# End-to-end checks of `knitcal simulate` and `knitcal bench step`.
KNITCAL=$1
source "$(dirname "$0")/check.sh"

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
"$KNITCAL" bench step --loops 2000000000 2>"$tmp/err"; rc=$?
check "bench loops beyond the swatch limit" "[ $rc -eq 2 ] && grep -q 2000000000 '$tmp/err'"
"$KNITCAL" bench step --loops 16 --warmup -1 2>"$tmp/err"; rc=$?
check "bench negative warm-up names --warmup" "[ $rc -eq 2 ] && grep -q -- --warmup '$tmp/err'"
"$KNITCAL" bench step --loops 16 --schemes "" 2>"$tmp/err"; rc=$?
check "bench empty scheme list" "[ $rc -eq 2 ] && grep -q schemes '$tmp/err'"
"$KNITCAL" simulate --scene hang --courses 3 --wales 3 --dt 0 -o "$tmp/bad.h5" 2>"$tmp/err"; rc=$?
check "zero time step names --dt" "[ $rc -eq 2 ] && grep -q -- --dt '$tmp/err' && [ ! -e '$tmp/bad.h5' ]"
"$KNITCAL" simulate --scene relax --courses 3 --wales 3 --duration nan 2>"$tmp/err"; rc=$?
check "non-finite duration refused for relax too" "[ $rc -eq 2 ] && grep -q duration '$tmp/err'"
mkdir "$tmp/folder"
"$KNITCAL" simulate --scene hang --courses 3 --wales 3 --duration 0.002 -o "$tmp/folder" 2>"$tmp/err"; rc=$?
check "output that is a folder: refused before the run, no temporary left" "[ $rc -eq 2 ] && grep -q 'is a folder' '$tmp/err' && [ ! -e '$tmp/folder.tmp' ]"
"$KNITCAL" export "$tmp/h.h5" -o "$tmp/h.h5" 2>"$tmp/err"; rc=$?
check "export onto its own input refused, input kept" "[ $rc -eq 2 ] && grep -q 'also an input' '$tmp/err' && h5ls '$tmp/h.h5' >/dev/null 2>&1"
# A hang whose first step fails even at the smallest retry (one Newton
# iteration allowed, 50 ms steps): exit 3 with the message, and the file
# keeps what was simulated, marked incomplete.
"$KNITCAL" simulate --scene hang --courses 4 --wales 4 --duration 0.5 --dt 0.05 --max-newton 1 -o "$tmp/f.h5" 2>"$tmp/err"; rc=$?
check "failed step: exit 3, message, file kept" "[ $rc -eq 3 ] && grep -q 'time step failed' '$tmp/err' && grep -q 'marked complete = 0' '$tmp/err' && [ -s '$tmp/f.h5' ] && [ ! -e '$tmp/f.h5.tmp' ]"
if command -v h5dump >/dev/null; then
  check "failed step: complete = 0 and the reason in the file" "h5dump -a /complete '$tmp/f.h5' | grep -q '(0): 0' && h5dump -a /stop_reason '$tmp/f.h5' | grep -q 'time step failed'"
  check "a finished hang is complete = 1" "h5dump -a /complete '$tmp/h.h5' | grep -q '(0): 1'"
fi
"$KNITCAL" simulate --scene hang --courses 4 --wales 4 --linear-forcing 2 -o "$tmp/lf.h5" 2>"$tmp/err"; rc=$?
check "simulate: a forcing term above 0.5 names --linear-forcing, writes nothing" "[ $rc -eq 2 ] && grep -q -- \"--linear-forcing: key 'linear_forcing': must be in\" '$tmp/err' && [ ! -e '$tmp/lf.h5' ]"
"$KNITCAL" bench step --loops 16 --linear-forcing 0.6 >"$tmp/b.out" 2>"$tmp/err"; rc=$?
check "bench step: a forcing term above 0.5 names --linear-forcing before the header" "[ $rc -eq 2 ] && grep -q -- \"--linear-forcing: key 'linear_forcing': must be in\" '$tmp/err' && [ ! -s '$tmp/b.out' ]"

exit $fail
