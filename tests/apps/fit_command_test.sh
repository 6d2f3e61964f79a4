#!/usr/bin/env bash
# End-to-end checks of `knitcal fit`: exit codes, messages and no output on
# bad input.
KNITCAL=$1
source "$(dirname "$0")/check.sh"

printf 'strain,force_N_per_m\n0.05,0.5\n0.1,1.0\n0.15,1.5\n0.2,2.0\n' >"$tmp/course.csv"
# The acrylic garter's geometry on 3 × 3 loops.
swatch='[swatch]
pattern = "garter"
courses = 3
wales = 3
loop_width_mm = 2.4
loop_height_mm = 2.0
yarn_radius_mm = 0.54
yarn_length_per_stitch_mm = 10.55

[material]
preset = "sweater"
wrapping_stiffness_N = 0.1
'
kb='[[parameters]]
name = "k_b"
lower = 1e-9
upper = 1e-6
start = 7e-8
'
course() {  # SET: the target's set array
  printf '[[targets]]\nname = "course"\nprotocol = "tensile"\ndirection = "course"\neffects = "-friction"\nset = %s\ncurve = "course.csv"\n' "$1"
}

# That swatch's course pull fails to mount at every k_b (tests/fit/fit_run_test.cpp).
printf '%s\n%s\n%s\n[fit]\nmax_iterations = 2\n' "$swatch" "$kb" \
  "$(course '["load_steps=3", "max_strain=0.2", "max_force_N_per_m=10"]')" >"$tmp/fails.toml"
"$KNITCAL" fit "$tmp/fails.toml" -o "$tmp/f.h5" >"$tmp/out" 2>"$tmp/err"; rc=$?
check "a start that cannot be simulated exits 3" "[ $rc -eq 3 ]"
check "it says once which target failed at the start and why" \
  "[ \$(grep -c 'start point' '$tmp/err') -eq 1 ] && grep -q 'target course' '$tmp/err' && grep -q 'mounting the swatch' '$tmp/err'"
check "it does not suggest resuming, nor print Ceres' termination" "! grep -qi -- 'resume' '$tmp/err' && ! grep -q 'Terminating' '$tmp/err'"
check "no output and no checkpoint" "[ ! -e '$tmp/f.h5' ] && [ ! -e '$tmp/f.h5.tmp' ] && [ ! -e '$tmp/f.h5.checkpoint' ]"

printf '%s\n%s\n%s\n' "$swatch" "$kb" "$(course '["load_steps=3", "max_strain=0.15"]')" >"$tmp/beyond.toml"
cp "$tmp/course.csv" "$tmp/course_keep.csv"
"$KNITCAL" fit "$tmp/fails.toml" -o "$tmp/course.csv" 2>"$tmp/err"; rc=$?
check "an output onto a target curve is refused, the curve kept" "[ $rc -eq 2 ] && grep -q 'also an input' '$tmp/err' && cmp -s '$tmp/course.csv' '$tmp/course_keep.csv'"
"$KNITCAL" fit "$tmp/fails.toml" -o "$tmp/f.h5" --checkpoint "$tmp/f.h5" 2>"$tmp/err"; rc=$?
check "the checkpoint onto the output is refused" "[ $rc -eq 2 ] && grep -q -- '--checkpoint' '$tmp/err' && grep -q 'also the -o output' '$tmp/err' && [ ! -e '$tmp/f.h5' ]"
"$KNITCAL" fit "$tmp/beyond.toml" -o "$tmp/f.h5" 2>"$tmp/err"; rc=$?
check "a curve beyond max_strain names the fit file, target, curve and strain" \
  "[ $rc -eq 2 ] && grep -q \"beyond.toml: key 'targets\\[0\\].curve'\" '$tmp/err' && grep -q 'target \"course\"' '$tmp/err' && grep -q 'course.csv, strain 0.2' '$tmp/err' && grep -q 'max_strain = 0.15' '$tmp/err' && [ ! -e '$tmp/f.h5' ]"

printf '%s\n[[parameters]]\nname = "k_b"\nlog = false\nlower = -1e-9\nupper = 1e-6\nstart = 7e-8\n\n%s\n' "$swatch" \
  "$(course '["load_steps=3"]')" >"$tmp/linear.toml"
"$KNITCAL" fit "$tmp/linear.toml" -o "$tmp/f.h5" 2>"$tmp/err"; rc=$?
check "a negative lower bound with log = false is refused when the file is read" \
  "[ $rc -eq 2 ] && grep -q \"linear.toml: key 'parameters\\[0\\].lower'\" '$tmp/err' && grep -q 'bending_stiffness_N_m2: must be positive' '$tmp/err' && grep -q '(got -1e-09)' '$tmp/err' && [ ! -e '$tmp/f.h5' ]"

"$KNITCAL" fit "$tmp/beyond.toml" -o "$tmp/f.h5" --max-iterations -1 2>"$tmp/err"; rc=$?
check "--max-iterations -1 gives the range 0 to 10000 (as [fit] max_iterations), not a 300-digit bound" \
  "[ $rc -ne 0 ] && grep -q -- '--max-iterations: Value -1 not in range 0 to 10000' '$tmp/err' && ! grep -q '[0-9]\\{30\\}' '$tmp/err' && [ ! -e '$tmp/f.h5' ]"

exit $fail
