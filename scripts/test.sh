#!/usr/bin/env bash
# Quick start, second command: install what is missing, build, and run the whole test suite; then
# the core and model suites again under AddressSanitizer + UndefinedBehaviorSanitizer with their
# asserts (scripts/sanitize.sh runs every suite that way).
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
"$root/scripts/install-deps.sh"
"$root/scripts/build.sh"
(cd "$root/build" && ctest --output-on-failure -j "${BTFKIT_JOBS:-2}" "$@")
BTFKIT_SANITIZE_TARGETS="test_core test_model" "$root/scripts/sanitize.sh" -R "^(core|model):"
