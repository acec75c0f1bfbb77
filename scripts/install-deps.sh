#!/usr/bin/env bash
# Installs the system packages softbead needs at run time, if they are missing:
#   gmsh               the tetrahedral mesher (run as a program)
#   fonts-dejavu-core  the font used for the text in the PNG plots
# Needs root (or sudo) only when something is missing. Safe to run again.
set -euo pipefail
need=()
command -v gmsh >/dev/null 2>&1 || need+=(gmsh)
[ -f /usr/share/fonts/truetype/dejavu/DejaVuSans.ttf ] || need+=(fonts-dejavu-core)
if [ ${#need[@]} -gt 0 ]; then
  sudo=""; [ "$(id -u)" -eq 0 ] || sudo="sudo"
  echo "installing: ${need[*]}" >&2
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${need[@]}" >/dev/null
fi
