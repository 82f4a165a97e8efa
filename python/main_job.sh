#!/usr/bin/env bash
# The main job: set up the Python environment, build the MaizeLab FMU, then through fmpy
#  1. run the verification scenarios against their analytic answers (out/verification/),
#  2. run the virtual laboratory (every experiment, every internode, default resolution)
#     against the thesis's measurements (out/validation/report.json, report.md, plots).
# Installs what it needs (cargo builds, .venv from pinned requirements). Options after the
# command go to the validation step (e.g. --set calibrated-thesis, --only SC,TB).
set -euo pipefail
cd "$(dirname "$0")/.."
bash python/setup_venv.sh
export PYTHONPATH=python
.venv/bin/python -m maizedem.verify
.venv/bin/python -m maizedem.validate --fmu out/fmu/MaizeLab.fmu "$@"
