#!/usr/bin/env bash
# Builds the Python package (crates/sinew-py, with maturin) into a virtual environment under
# target/ and runs its pytest suite. Needs python3 (>= 3.9, with venv) and the package index
# (maturin, numpy and pytest come from PyPI); the Rust build shares target/ with cargo.
#
#   bash scripts/test-python.sh            # every Python test
#   bash scripts/test-python.sh -k batch   # arguments go to pytest
#
# SINEW_VENV chooses the environment's folder (default target/python-venv), PYTHON the
# interpreter that creates it (default python3).
set -euo pipefail

cd "$(dirname "${BASH_SOURCE[0]}")/.."
venv=${SINEW_VENV:-target/python-venv}
python=${PYTHON:-python3}

if [[ ! -x "$venv/bin/python" ]]; then
    echo "== creating the virtual environment $venv ($("$python" --version 2>&1))"
    "$python" -m venv "$venv"
fi
py="$venv/bin/python"
echo "== installing maturin, numpy and pytest into $venv"
"$py" -m pip install --quiet --disable-pip-version-check "maturin>=1.9,<2" "numpy>=1.21" "pytest>=7"
echo "== pip install crates/sinew-py (built by maturin)"
"$py" -m pip install --quiet --disable-pip-version-check --force-reinstall --no-deps crates/sinew-py
echo "== pytest crates/sinew-py/tests"
"$py" -m pytest crates/sinew-py/tests "$@"
