#!/usr/bin/env bash
# End-to-end checks of `knitcal study`: each study runs with its defaults
# (--quick), writes its table, and refuses bad flags with no output.
KNITCAL=$1
source "$(dirname "$0")/check.sh"

for study in accuracy effects stability; do
  "$KNITCAL" study "$study" --quick -o "$tmp/$study" >"$tmp/out" 2>"$tmp/err"; rc=$?
  check "study $study runs without --step-factor" "[ $rc -eq 0 ] && [ -s '$tmp/$study/$study.csv' ] && [ -s '$tmp/$study/$study.md' ]"
done
"$KNITCAL" study stability --quick --step-factor 0 -o "$tmp/bad" >/dev/null 2>"$tmp/err"; rc=$?
check "--step-factor 0 is refused" "[ $rc -eq 2 ] && grep -q 'step-factor' '$tmp/err' && [ ! -e '$tmp/bad/stability.csv' ]"
"$KNITCAL" study stability --quick --step-factor nan -o "$tmp/bad" >/dev/null 2>"$tmp/err"; rc=$?
check "--step-factor nan is refused" "[ $rc -ne 0 ] && [ ! -e '$tmp/bad/stability.csv' ]"
"$KNITCAL" study effects --quick --size 2 -o "$tmp/bad" >/dev/null 2>"$tmp/err"; rc=$?
check "--size 2 is refused" "[ $rc -eq 2 ] && grep -q -- '--size' '$tmp/err' && [ ! -e '$tmp/bad/effects.csv' ]"
exit $fail
