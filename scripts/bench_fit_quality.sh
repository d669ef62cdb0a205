#!/usr/bin/env bash
# The scan-fit quality bar (docs/scansim.md, "Benchmark"): builds the
# fit_quality program in the build folder (default build/) and runs it on
# random ICT heads scanned with the `typical` preset (300,000 points), their
# rotated and metre variants, and the peers' "Realistic scan" of identity005.
# Extra arguments go to the program (e.g. --heads 3, --no-variants,
# --json out.json). Needs ../shared/data/ict (or $HEADFORGE_DATA/ict).
set -euo pipefail
cd "$(dirname "$0")/.."
build_dir=${BUILD_DIR:-build}
[ -d "$build_dir" ] || { echo "no $build_dir/: run scripts/setup.sh first" >&2; exit 1; }
cmake --build "$build_dir" -j2 --target fit_quality
exe="$build_dir/bin/fit_quality"
[ -x "$exe" ] || { echo "fit_quality was not built" >&2; exit 1; }
exec "$exe" "$@"
