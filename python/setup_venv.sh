#!/usr/bin/env bash
# Create/refresh the project-local virtual environment (.venv, git-ignored) from the pinned
# requirements: python/requirements-lock.txt pins every package (the top-level choices are
# python/requirements.txt). Re-installs only when the lock file changed.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
  echo "creating the Python environment .venv ($("$PY" --version))"
  "$PY" -m venv .venv
fi
stamp=.venv/.requirements.sha
want=$(sha256sum python/requirements-lock.txt | cut -d' ' -f1)
if [ "$(cat "$stamp" 2>/dev/null)" != "$want" ]; then
  echo "installing the pinned Python packages of python/requirements-lock.txt into .venv (a minute or two the first time) ..."
  # One line per package (no progress bars: the output may be a log file).
  # (pipefail: a failing pip fails this script; grep finding nothing does not).
  .venv/bin/python -m pip install --disable-pip-version-check --progress-bar off -r python/requirements-lock.txt \
    | { grep --line-buffered -E '^(Collecting|Installing|Successfully)' || true; }
  echo "$want" > "$stamp"
else
  echo "Python environment .venv is up to date"
fi
