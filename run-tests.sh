#!/usr/bin/env bash
# Installs dcc with its test dependencies (if needed) and runs the whole test suite.
set -euo pipefail
cd "$(dirname "$0")"
python3 -m pip install -q -e '.[test]' 2>&1 | grep -v -E "WARNING: Running pip as|^$" || true
exec python3 -m pytest -q -p no:cacheprovider "$@"
