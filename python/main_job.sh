#!/usr/bin/env bash
# The main job: set up the Python environment, build the MaizeLab FMU, and run the
# verification scenarios through fmpy against their analytic answers (report in
# out/verification/). Installs what it needs (cargo builds, .venv from pinned requirements).
set -euo pipefail
cd "$(dirname "$0")/.."
bash python/setup_venv.sh
PYTHONPATH=python .venv/bin/python -m maizedem.verify "$@"
