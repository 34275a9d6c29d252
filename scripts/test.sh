#!/usr/bin/env bash
# The whole test suite (the README's test command, which .ci/run runs): the Python user package
# and the packages of the pandas example in python/.venv, the binaries, every test including
# the long ones, and at the end which tests were skipped and why (a skipped test reports `ok`).
set -euo pipefail
cd "$(dirname "$0")/.."
python3 -m venv python/.venv
python/.venv/bin/pip install -q ./python pandas==3.1.2 matplotlib==3.11.2
cargo build --release --workspace --bins
mkdir -p target
log=target/test-output.log
status=0
cargo test --release --workspace -- --include-ignored 2>&1 | tee "$log" || status=$?
skipped=$(grep -o 'SKIPPED .*' "$log" | sort -u || true)
if [ -n "$skipped" ]; then
  echo "== $(printf '%s\n' "$skipped" | wc -l) tests were skipped: they report ok but did not run"
  printf '%s\n' "$skipped"
else
  echo "== no test was skipped"
fi
exit "$status"
