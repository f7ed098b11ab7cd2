#!/usr/bin/env bash
# Creates (once) the Python virtual environment that benchmarks and cross-check
# scripts use: Open3D 0.20, gtsam, evo, pyniryo, python-socketio. Never a runtime
# dependency of fit2ear. Usage: source "$(bench/venv.sh)" or bench/venv.sh && bench/.venv/bin/python ...
# Set F2E_VENV_MINIMAL=1 to install only the small packages CI needs.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
venv="${F2E_VENV:-$here/.venv}"
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv" >&2
fi
pkgs=(numpy "evo==1.38.*" "pyniryo==1.2.*" "python-socketio[client]>=5" websocket-client requests)
if [ "${F2E_VENV_MINIMAL:-0}" != "1" ]; then
  pkgs+=("open3d==0.20.*" "gtsam==4.3.*")
  if ! ldconfig -p | grep -q libusb-1.0; then
    (apt-get update -qq && apt-get install -y -qq libusb-1.0-0) >&2 || true
  fi
fi
stamp="$venv/.installed-$(echo "${pkgs[*]}" | md5sum | cut -c1-8)"
if [ ! -f "$stamp" ]; then
  "$venv/bin/pip" install -q --disable-pip-version-check "${pkgs[@]}" >&2
  touch "$stamp"
fi
echo "$venv/bin/activate"
