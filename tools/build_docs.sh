#!/bin/sh
# Build the documentation site into docs/_build/html; every warning is an error.
# Needs the docs extra: pip install ".[docs]"
set -e
cd "$(dirname "$0")/.."
exec python -m sphinx -W --keep-going -b html docs docs/_build/html "$@"
