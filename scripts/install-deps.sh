#!/usr/bin/env bash
# Installs the system packages softbead needs at run time, if they are missing:
#   gmsh               the tetrahedral mesher (run as a program)
#   fonts-dejavu-core  the font used for the text in the PNG plots
#   python3-vtk9, python3-numpy   VTK's readers, for the test that loads the VTU/PVD
#                      files in VTK (tests/readers_vtk.rs, scripts/check_vtk_outputs.py)
# Then builds the Python module into .venv (scripts/install-python.sh).
# Needs root (or sudo) only when something is missing. Safe to run again.
set -euo pipefail
need=()
command -v gmsh >/dev/null 2>&1 || need+=(gmsh)
[ -f /usr/share/fonts/truetype/dejavu/DejaVuSans.ttf ] || need+=(fonts-dejavu-core)
# Debian's interpreter, where apt installs the VTK module (a pyenv or venv
# python3 earlier on PATH does not see it; the test looks here first).
/usr/bin/python3 -c 'import numpy' >/dev/null 2>&1 || need+=(python3-numpy)
/usr/bin/python3 -c 'import vtk' >/dev/null 2>&1 || need+=(python3-vtk9)
if [ ${#need[@]} -gt 0 ]; then
  sudo=""; [ "$(id -u)" -eq 0 ] || sudo="sudo"
  echo "installing: ${need[*]}" >&2
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${need[@]}" >/dev/null
fi
# The Python module, built into .venv (its own script: PyPI's maturin, numpy, pytest).
bash "$(dirname "$0")/install-python.sh"
