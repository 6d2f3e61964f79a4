#!/usr/bin/env bash
# End-to-end checks of `knitcal run`: outputs, exit codes and bad input.
KNITCAL=$1
source "$(dirname "$0")/check.sh"

"$KNITCAL" run tensile --courses 4 --wales 4 --effects=-friction --set max_force_N_per_m=1 --set load_steps=4 \
  -o "$tmp/t.h5" --csv "$tmp/t.csv" --json >"$tmp/t.json" 2>"$tmp/err"; rc=$?
check "tensile exits 0" "[ $rc -eq 0 ]"
check "tensile file renamed into place" "[ -s '$tmp/t.h5' ] && [ ! -e '$tmp/t.h5.tmp' ]"
check "csv has unit-named columns" "head -1 '$tmp/t.csv' | grep -q '^strain,force_N_per_m,branch'"
check "csv has both branches" "grep -q ',load' '$tmp/t.csv' && grep -q ',unload' '$tmp/t.csv'"
check "json has the KES figures, effects, load steps and wall time" \
  "grep -q '\"EMT\"' '$tmp/t.json' && grep -q '\"RT\"' '$tmp/t.json' && grep -q '\"effects\": \"stretch,bending,jamming,wrapping,sliding\"' '$tmp/t.json' && grep -q '\"load_steps\": ' '$tmp/t.json' && grep -q '\"wall_s\": ' '$tmp/t.json'"

"$KNITCAL" run tensile --courses 4 --wales 4 --effects=-friction --set max_force_N_per_m=1e6 --set max_strain=0.05 \
  --set load_steps=3 -o "$tmp/i.h5" >/dev/null 2>"$tmp/err"; rc=$?
check "unreachable force exits 4 and says why" "[ $rc -eq 4 ] && grep -q 'did not reach the target force' '$tmp/err'"
check "unreachable force keeps the partial curve" "[ -s '$tmp/i.h5' ]"

"$KNITCAL" run twist -o "$tmp/x.h5" 2>"$tmp/err"; rc=$?
check "unknown protocol" "[ $rc -eq 2 ] && grep -q twist '$tmp/err' && [ ! -e '$tmp/x.h5' ]"
"$KNITCAL" run tensile --direction diagonal -o "$tmp/x.h5" 2>"$tmp/err"; rc=$?
check "unknown direction" "[ $rc -eq 2 ] && grep -q diagonal '$tmp/err' && [ ! -e '$tmp/x.h5' ]"
"$KNITCAL" run tensile --set loadsteps=3 -o "$tmp/x.h5" 2>"$tmp/err"; rc=$?
check "unknown key" "[ $rc -eq 2 ] && grep -q loadsteps '$tmp/err' && [ ! -e '$tmp/x.h5' ]"
"$KNITCAL" run shear --set shear_angle_deg=90 -o "$tmp/x.h5" 2>"$tmp/err"; rc=$?
check "angle out of range" "[ $rc -eq 2 ] && grep -q shear_angle_deg '$tmp/err' && [ ! -e '$tmp/x.h5' ]"
"$KNITCAL" run tensile --courses 4 --wales 4 -o "$tmp/no/such/dir/x.h5" 2>"$tmp/err"; rc=$?
check "unwritable output folder" "[ $rc -eq 2 ] && grep -q 'no/such/dir' '$tmp/err'"
printf '[protocol]\nload_steps = "many"\n' >"$tmp/bad.toml"
"$KNITCAL" run tensile --config "$tmp/bad.toml" 2>"$tmp/err"; rc=$?
check "bad protocol file names file and key" "[ $rc -eq 2 ] && grep -q bad.toml '$tmp/err' && grep -q load_steps '$tmp/err'"
"$KNITCAL" run tensile --set consistent_friction=maybe -o "$tmp/x.h5" 2>"$tmp/err"; rc=$?
check "bad boolean names key and value" "[ $rc -eq 2 ] && grep -q consistent_friction '$tmp/err' && grep -q maybe '$tmp/err' && [ ! -e '$tmp/x.h5' ]"
printf '[protocol]\nprotocol = "shear"\n' >"$tmp/shear.toml"
"$KNITCAL" run tensile --config "$tmp/shear.toml" --courses 3 --wales 3 -o "$tmp/x.h5" 2>"$tmp/err"; rc=$?
check "a shear file for run tensile is refused" "[ $rc -eq 2 ] && grep -q shear.toml '$tmp/err' && grep -q protocol '$tmp/err' && [ ! -e '$tmp/x.h5' ]"
"$KNITCAL" run tensile --courses 3 --wales 3 -o "$tmp/x" --csv "$tmp/x" 2>"$tmp/err"; rc=$?
check "the same file for -o and --csv is refused before the run" "[ $rc -eq 2 ] && grep -q -- '--csv' '$tmp/err' && [ ! -e '$tmp/x' ]"
cp "$tmp/shear.toml" "$tmp/keep.toml"
"$KNITCAL" run shear --config "$tmp/keep.toml" --courses 3 --wales 3 -o "$tmp/keep.toml" 2>"$tmp/err"; rc=$?
check "an output onto the protocol file is refused, the file kept" "[ $rc -eq 2 ] && grep -q 'also an input' '$tmp/err' && cmp -s '$tmp/shear.toml' '$tmp/keep.toml'"
"$KNITCAL" run tensile --courses 3 --wales 3 --set protocol=shear -o "$tmp/x.h5" 2>"$tmp/err"; rc=$?
check "--set protocol= another protocol is refused" "[ $rc -eq 2 ] && grep -q \"key 'protocol'\" '$tmp/err' && grep -q shear '$tmp/err' && [ ! -e '$tmp/x.h5' ]"
"$KNITCAL" run tensile --courses 3 --wales 3 --effects none -o "$tmp/x.h5" --csv "$tmp/x.csv" 2>"$tmp/err"; rc=$?
check "no elastic term is refused before the run" "[ $rc -eq 2 ] && grep -q 'no elastic term' '$tmp/err' && [ ! -e '$tmp/x.h5' ] && [ ! -e '$tmp/x.csv' ]"
"$KNITCAL" run tensile --courses 3 --wales 3 --set max_strain=1e6 -o "$tmp/x.h5" 2>"$tmp/err"; rc=$?
check "a max_strain past 10 is refused" "[ $rc -eq 2 ] && grep -q max_strain '$tmp/err' && grep -q 1e+06 '$tmp/err' && [ ! -e '$tmp/x.h5' ]"
"$KNITCAL" run relax --courses 6 --wales 6 --rate 1 -o "$tmp/x.h5" 2>"$tmp/err"; rc=$?
check "relax refuses a rate" "[ $rc -eq 2 ] && grep -q 'static equilibrium; rate is not used' '$tmp/err' && [ ! -e '$tmp/x.h5' ]"
"$KNITCAL" run relax --courses 6 --wales 6 --direction wale -o "$tmp/x.h5" 2>"$tmp/err"; rc=$?
check "relax refuses a direction" "[ $rc -eq 2 ] && grep -q 'has no direction' '$tmp/err' && [ ! -e '$tmp/x.h5' ]"
"$KNITCAL" run relax --courses 6 --wales 6 --effects=-sliding -o "$tmp/x.h5" 2>"$tmp/err"; rc=$?
check "relax refuses --effects, which it would ignore" "[ $rc -eq 2 ] && grep -q 'does not apply to it' '$tmp/err' && [ ! -e '$tmp/x.h5' ]"
"$KNITCAL" run tensile --courses 3 --wales 3 --direction course --set direction=wale -o "$tmp/x.h5" 2>"$tmp/err"; rc=$?
check "--direction and --set direction= together are refused" "[ $rc -eq 2 ] && grep -q 'also given as --direction course' '$tmp/err' && [ ! -e '$tmp/x.h5' ]"
"$KNITCAL" run tensile --courses 3 --wales 3 --set shear_angle_deg=8 -o "$tmp/x.h5" 2>"$tmp/err"; rc=$?
check "a shear key for run tensile is refused, not ignored" "[ $rc -eq 2 ] && grep -q \"key 'shear_angle_deg': only the shear protocol uses this key\" '$tmp/err' && [ ! -e '$tmp/x.h5' ]"
printf '[protocol]\nload_steps = 3\n[protocol.kes]\nhb_at_per_m = 5\n' >"$tmp/kes.toml"
"$KNITCAL" run shear --courses 3 --wales 3 --config "$tmp/kes.toml" -o "$tmp/x.h5" 2>"$tmp/err"; rc=$?
check "a bending KES key in a file for run shear is refused" "[ $rc -eq 2 ] && grep -q \"kes.toml: key 'protocol.kes.hb_at_per_m': only the bend protocol\" '$tmp/err' && [ ! -e '$tmp/x.h5' ]"
printf '[protocol]\nload_steps = 3\n' >"$tmp/steps.toml"
"$KNITCAL" run tensile --courses 2 --wales 3 --config "$tmp/steps.toml" -o "$tmp/x.h5" 2>"$tmp/err"; rc=$?
check "a swatch too short for the pull is not blamed on a protocol file that does not set it" "[ $rc -eq 2 ] && grep -q \"knitcal run: key 'direction'\" '$tmp/err'"
printf '[protocol]\nbend_gauge_m = 1.0\n' >"$tmp/gauge.toml"
"$KNITCAL" run bend --courses 3 --wales 3 --config "$tmp/gauge.toml" -o "$tmp/x.h5" 2>"$tmp/err"; rc=$?
check "a gauge this swatch cannot hold names the protocol file and key" "[ $rc -eq 2 ] && grep -q \"gauge.toml: key 'protocol.bend_gauge_m'\" '$tmp/err' && [ ! -e '$tmp/x.h5' ]"
"$KNITCAL" run bend --courses 3 --wales 3 --set bend_gauge_m=1 -o "$tmp/x.h5" 2>"$tmp/err"; rc=$?
check "the same from --set names --set" "[ $rc -eq 2 ] && grep -q \"^knitcal: error: --set: key 'bend_gauge_m'\" '$tmp/err'"
mkdir "$tmp/folder"
"$KNITCAL" run relax --courses 6 --wales 6 --loop-shape-out "$tmp/folder" 2>"$tmp/err"; rc=$?
check "a loop-shape output that is a folder is refused before the run" "[ $rc -eq 2 ] && grep -q 'is a folder' '$tmp/err' && [ ! -e '$tmp/folder.tmp' ]"
"$KNITCAL" run tensile --courses 3 --wales 3 --set exact_below=-5 2>"$tmp/err"; rc=$?
check "negative exact_below" "[ $rc -eq 2 ] && grep -q exact_below '$tmp/err'"
"$KNITCAL" run shear --courses 3 --wales 3 --set kes.g_to_deg=0.1 2>"$tmp/err"; rc=$?
check "a bad KES range names its kes. key" "[ $rc -eq 2 ] && grep -q 'kes.g_to_deg' '$tmp/err'"
"$KNITCAL" run relax --courses 5 --wales 6 -o "$tmp/x.h5" 2>"$tmp/err"; rc=$?
check "relax on too few courses names --courses, not the internal patch key" "[ $rc -eq 2 ] && grep -q -- \"--courses: key 'courses'\" '$tmp/err' && grep -q 'at least 6 courses (got 5)' '$tmp/err' && ! grep -q patch_ '$tmp/err' && [ ! -e '$tmp/x.h5' ]"
printf '[swatch]\npreset = "sweater"\ncourses = 6\nwales = 4\n' >"$tmp/narrow.toml"
"$KNITCAL" run relax --swatch "$tmp/narrow.toml" -o "$tmp/x.h5" 2>"$tmp/err"; rc=$?
check "relax on a swatch file with too few wales names the file" "[ $rc -eq 2 ] && grep -q \"narrow.toml: key 'wales'\" '$tmp/err' && [ ! -e '$tmp/x.h5' ]"
"$KNITCAL" run bend --courses 5 --wales 5 --set bend_gauge_m=0.05 -o "$tmp/x.h5" 2>"$tmp/err"; rc=$?
check "a bending gauge the swatch cannot give is refused with the allowed range" "[ $rc -eq 2 ] && grep -q \"bend_gauge_m'\" '$tmp/err' && grep -q '(got 0.05)' '$tmp/err' && grep -q '6 to 12 mm' '$tmp/err' && [ ! -e '$tmp/x.h5' ]"
"$KNITCAL" run bend --courses 4 --wales 4 --effects=-friction --set load_steps=2 --set max_curvature_per_m=100 \
  --set unload=false -o "$tmp/b.h5" --json >"$tmp/b.json" 2>"$tmp/err"; rc=$?
check "bending records the free length it used (1 cm asked, 3 loops of 3 mm given)" "[ $rc -eq 0 ] && grep -q '\"bend_gauge_m_effective\": 0.00' '$tmp/b.json'"
if command -v h5dump >/dev/null; then
  check "bending's free length is a root attribute" "h5dump -a /bend_gauge_m_effective '$tmp/b.h5' | grep -q 0.00"
fi

# `bench protocols` refuses before printing its table's header.
"$KNITCAL" bench protocols --load-steps 1 >"$tmp/bp.out" 2>"$tmp/err"; rc=$?
check "bench protocols: too few load steps names --load-steps, prints nothing" "[ $rc -eq 2 ] && grep -q -- \"--load-steps: key 'load_steps'\" '$tmp/err' && [ ! -s '$tmp/bp.out' ]"
"$KNITCAL" bench protocols --protocols tensile,bend --courses 3 --wales 4 >"$tmp/bp.out" 2>"$tmp/err"; rc=$?
check "bench protocols: a swatch one protocol cannot bend is refused before any run" "[ $rc -eq 2 ] && grep -q 'bench protocols bend' '$tmp/err' && grep -q bend_gauge_m '$tmp/err' && [ ! -s '$tmp/bp.out' ]"
for p in relax swing; do
  "$KNITCAL" bench protocols --protocols "$p" >"$tmp/bp.out" 2>"$tmp/err"; rc=$?
  check "bench protocols: $p has nothing to compare and is refused" "[ $rc -eq 2 ] && grep -q '(got $p)' '$tmp/err' && [ ! -s '$tmp/bp.out' ]"
done

exit $fail
