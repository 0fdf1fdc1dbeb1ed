#!/usr/bin/env bash
# Build the documentation site with warnings as errors; the gallery's examples are executed.
#   bash docs/build.sh            (after: python -m pip install -e ".[docs]")
# Output: docs/_build/html/index.html. The runs the examples share are cached in
# docs/_build/cache (delete it, or docs/_build, to make them again).
set -euo pipefail
cd "$(dirname "$0")/.."
python -m sphinx -W --keep-going -b html docs docs/_build/html "$@"
