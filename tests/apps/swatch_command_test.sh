#!/usr/bin/env bash
# End-to-end checks of `knitcal swatch`: output file, JSON summary, bad input.
KNITCAL=$1
DATA=$2
source "$(dirname "$0")/check.sh"

"$KNITCAL" swatch --pattern garter --courses 6 --wales 5 --preset sweater --json -o "$tmp/s.h5" >"$tmp/out.json"
check "exit 0 and file written" "[ -s '$tmp/s.h5' ] && [ ! -e '$tmp/s.h5.tmp' ]"
check "json has the keys" "grep -q '\"loops\": 30' '$tmp/out.json' && grep -q '\"nodes\": 120' '$tmp/out.json' && grep -q '\"dofs\": ' '$tmp/out.json' && grep -q '\"segments\": ' '$tmp/out.json' && grep -q '\"stitch_contacts\": 50' '$tmp/out.json' && grep -q '\"hessian_nonzero_blocks\": ' '$tmp/out.json' && grep -q '\"max_blocks_per_row\": ' '$tmp/out.json'"
check "dofs = 20N - 8W - 2C" "grep -q '\"dofs\": 548' '$tmp/out.json'"
if command -v h5ls >/dev/null; then
  check "groups present" "h5ls '$tmp/s.h5' | grep -q topology && h5ls '$tmp/s.h5' | grep -q state && h5ls '$tmp/s.h5' | grep -q parameters && h5ls '$tmp/s.h5' | grep -q effects"
  check "units attribute" "h5dump -a /state/x/units '$tmp/s.h5' | grep -q '\"m\"'"
fi

"$KNITCAL" swatch --pattern twill --preset sweater -o "$tmp/bad.h5" 2>"$tmp/err"; rc=$?
check "unknown pattern exits non-zero" "[ $rc -ne 0 ]"
check "unknown pattern names the value" "grep -q twill '$tmp/err'"
check "no partial output" "[ ! -e '$tmp/bad.h5' ] && [ ! -e '$tmp/bad.h5.tmp' ]"

"$KNITCAL" swatch --material "$tmp/missing.toml" -o "$tmp/bad.h5" 2>"$tmp/err"; rc=$?
check "missing material file exits non-zero and names it" "[ $rc -ne 0 ] && grep -q missing.toml '$tmp/err'"

printf '[material]\npreset = "sweater"\nyoungs_modulus_Pa = -3\n' >"$tmp/neg.toml"
"$KNITCAL" swatch --material "$tmp/neg.toml" -o "$tmp/bad.h5" 2>"$tmp/err"; rc=$?
check "negative modulus names key and value" "[ $rc -ne 0 ] && grep -q youngs_modulus_Pa '$tmp/err' && grep -q -- '-3' '$tmp/err'"

"$KNITCAL" swatch --courses 1 -o "$tmp/bad.h5" 2>"$tmp/err"; rc=$?
check "too few courses" "[ $rc -ne 0 ] && grep -q courses '$tmp/err' && [ ! -e '$tmp/bad.h5' ]"

"$KNITCAL" swatch --preset sweater -o "$tmp/no/such/dir/s.h5" 2>"$tmp/err"; rc=$?
check "unwritable output folder" "[ $rc -ne 0 ] && grep -q 'no/such/dir' '$tmp/err'"
"$KNITCAL" swatch --courses 46341 --wales 46341 2>"$tmp/err"; rc=$?
check "a loop count past the limit is an error, not an abort" "[ $rc -eq 2 ] && grep -q 'at most 1000000' '$tmp/err'"
printf '[swatch]\npattern = "garter"\ncourses = 2147483647\nwales = 3\nloop_width_mm = 3\nloop_height_mm = 3\nyarn_radius_mm = 0.75\n' >"$tmp/huge.toml"
"$KNITCAL" swatch --swatch "$tmp/huge.toml" 2>"$tmp/err"; rc=$?
check "a swatch file past the limit names the file" "[ $rc -eq 2 ] && grep -q huge.toml '$tmp/err' && grep -q courses '$tmp/err'"
"$KNITCAL" swatch --swatch "$tmp/huge.toml" -o "$tmp/huge.toml" 2>"$tmp/err"; rc=$?
check "an output onto the swatch file is refused" "[ $rc -eq 2 ] && grep -q 'also an input' '$tmp/err' && grep -q 2147483647 '$tmp/huge.toml'"

printf '[swatch]\npattern = "garter"\ncourses = 4\nwales = 4\nloop_width_mm = 1e-300\nloop_height_mm = 3\nyarn_radius_mm = 0.75\n' >"$tmp/tiny.toml"
"$KNITCAL" swatch --swatch "$tmp/tiny.toml" -o "$tmp/bad.h5" 2>"$tmp/err"; rc=$?
check "a loop width of 1e-300 mm says it is too small" "[ $rc -eq 2 ] && grep -q 'tiny.toml' '$tmp/err' && grep -q \"swatch.loop_width_mm': must be at least 0.01 mm\" '$tmp/err' && grep -q '(got 1e-300)' '$tmp/err' && [ ! -e '$tmp/bad.h5' ]"
printf '[swatch]\npattern = "garter"\ncourses = 4\nwales = 4\nloop_width_mm = 2.4\nloop_height_mm = 2.0\nyarn_radius_mm = 1.5\n' >"$tmp/thick.toml"
"$KNITCAL" swatch --swatch "$tmp/thick.toml" -o "$tmp/bad.h5" 2>"$tmp/err"; rc=$?
check "a yarn thicker than the loop height names the radius and the height" "[ $rc -eq 2 ] && grep -q 'thick.toml' '$tmp/err' && grep -q 'yarn_radius_mm' '$tmp/err' && grep -q 'loop height 2 mm' '$tmp/err' && grep -q '(got 1.5)' '$tmp/err' && [ ! -e '$tmp/bad.h5' ]"
printf '[swatch]\npattern = "garter"\ncourses = 4\nwales = 4\nloop_width_mm = 3\nloop_height_mm = 3\nyarn_radius_mm = 0.75\nyarn_length_per_stitch_mm = 0.001\n' >"$tmp/short.toml"
"$KNITCAL" swatch --swatch "$tmp/short.toml" -o "$tmp/bad.h5" 2>"$tmp/err"; rc=$?
check "a tiny yarn length per stitch names the key and the least length" "[ $rc -eq 2 ] && grep -q 'yarn_length_per_stitch_mm' '$tmp/err' && grep -q '6.708 mm' '$tmp/err' && grep -q '(got 0.001)' '$tmp/err' && [ ! -e '$tmp/bad.h5' ]"

mkfifo "$tmp/pipe"
"$KNITCAL" swatch --courses 2 --wales 2 -o "$tmp/pipe" 2>"$tmp/err"; rc=$?
check "an output that is a pipe is refused, the pipe kept" "[ $rc -eq 2 ] && grep -q 'not a regular file' '$tmp/err' && [ -p '$tmp/pipe' ]"
printf 'head = [[0.5, 0.2, 0.0], [0.3, 0.8, 0.5], [0.7, 0.8, 0.5], [0.5, 0.2, 0.0]]\n' >"$tmp/shape.toml"
cp "$tmp/shape.toml" "$tmp/shape_keep.toml"
printf '[swatch]\npreset = "sweater"\npattern = "garter"\ncourses = 4\nwales = 4\nloop_shape_file = "shape.toml"\n' >"$tmp/shaped.toml"
"$KNITCAL" swatch --swatch "$tmp/shaped.toml" -o "$tmp/shape.toml" 2>"$tmp/err"; rc=$?
check "an output onto the swatch's loop-shape file is refused, the file kept" "[ $rc -eq 2 ] && grep -q 'also an input' '$tmp/err' && cmp -s '$tmp/shape.toml' '$tmp/shape_keep.toml'"

"$KNITCAL" swatch --swatch "$DATA/swatches/default.toml" --json >"$tmp/out2.json"; rc=$?
check "bundled swatch file" "[ $rc -eq 0 ] && grep -q '\"loops\": 64' '$tmp/out2.json'"

exit $fail
