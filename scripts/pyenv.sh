#!/usr/bin/env bash
# The Python reference environment (Pinocchio 4.x from PyPI, with numpy):
# creates target/pyenv once, installs what is missing, and prints the path of
# its python on standard output. Tests that hold gearbot against Pinocchio
# run their scripts with it:
#
#   py=$(bash scripts/pyenv.sh) && "$py" tests/python/SCRIPT.py
#
# Progress goes to standard error; takes about 15 s the first time.
set -euo pipefail
cd "$(dirname "$0")/.."
venv=target/pyenv
# A venv copied from another checkout keeps that checkout's paths in its
# scripts' first lines: made again when its pip does not start.
if ! "$venv/bin/python" -c pass 2>/dev/null || ! "$venv/bin/pip" --version >/dev/null 2>&1; then
    echo "pyenv: creating $venv (Pinocchio from PyPI, about 15 s)" >&2
    rm -rf "$venv"
    python3 -m venv "$venv" >&2
fi
if ! "$venv/bin/python" -c 'import pinocchio, numpy' 2>/dev/null; then
    "$venv/bin/pip" install -q --disable-pip-version-check "pin>=4,<5" numpy >&2
fi
echo "$PWD/$venv/bin/python"
