# Shared by the end-to-end command tests (sourced): a scratch folder removed
# on exit, and check NAME CONDITION, which prints ok/FAIL and remembers a
# failure in $fail (each test ends with `exit $fail`).
set -u
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail=0
check() { if ! eval "$2"; then echo "FAIL: $1"; fail=1; else echo "ok: $1"; fi; }
