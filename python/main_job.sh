#!/usr/bin/env bash
# The main job: set up the Python environment, build the MaizeLab FMU, then through fmpy
#  1. run the verification scenarios against their analytic answers (out/verification/),
#  2. run the virtual laboratory (every experiment, every internode, default resolution)
#     against the thesis's measurements (out/validation/report.json, report.md, plots).
# Installs what it needs (cargo builds, .venv from pinned requirements). Options after the
# command go to the validation step (e.g. --set calibrated-thesis, --only SC,TB).
set -euo pipefail
cd "$(dirname "$0")/.."
t0=$SECONDS
phase() { echo; echo "== $* ($((SECONDS - t0)) s)"; }
phase "Python environment"
bash python/setup_venv.sh
export PYTHONPATH=python
phase "FMU build and verification scenarios"
.venv/bin/python -m maizedem.verify
phase "virtual laboratory (validation against the thesis's measurements)"
.venv/bin/python -m maizedem.validate --fmu out/fmu/MaizeLab.fmu "$@"
phase "main job done: out/verification/report.md, out/validation/report.md"
