#!/usr/bin/env bash
# Set up fetch-tidy from nothing and run one job.
#
#   scripts/quickstart.sh demo [fetch-tidy demo options]     # the robot imagines a tidy table and makes it; MP4
#   scripts/quickstart.sh test [pytest options]              # the test suite
#
# Installs what is missing: Debian's Mesa EGL and venv packages (apt-get, as root or
# through sudo), a virtual environment in .venv, torch, then fetch-tidy with its extras
# (the test job adds the ray extra, which the ray backend's tests need).
# Environment: FETCH_TIDY_VENV (default .venv), PYTHON (default python3),
# FETCH_TIDY_TORCH (torch requirement to install when torch is missing; default torch==2.13.0),
# FETCH_TIDY_CONSTRAINTS (pip constraints file; default constraints.txt, the tested versions; empty: none).
set -euo pipefail
cd "$(dirname "$0")/.."

job=${1:-}
case "$job" in
  demo|test) shift ;;
  *) echo "usage: $0 demo|test [options]" >&2; exit 2 ;;
esac

venv=${FETCH_TIDY_VENV:-.venv}
python=${PYTHON:-python3}

missing=()
have_lib() { /sbin/ldconfig -p 2>/dev/null | grep -q "$1" || ldconfig -p 2>/dev/null | grep -q "$1"; }
have_lib libEGL.so.1 || missing+=(libegl1)
have_lib libEGL_mesa.so.0 || missing+=(libegl-mesa0)
have_lib libOpenGL.so.0 || missing+=(libopengl0)
[ -e /usr/lib/x86_64-linux-gnu/dri/swrast_dri.so ] || ls /usr/lib/*/dri/swrast_dri.so >/dev/null 2>&1 || missing+=(libgl1-mesa-dri)
"$python" -c "import ensurepip, venv" 2>/dev/null || missing+=(python3-venv)
if [ ${#missing[@]} -gt 0 ]; then
  echo "installing system packages: ${missing[*]}"
  if [ "$(id -u)" = 0 ]; then sudo_=""; elif command -v sudo >/dev/null; then sudo_=sudo; else
    echo "please install as root: apt-get install ${missing[*]}" >&2; exit 1
  fi
  $sudo_ apt-get update -qq && $sudo_ apt-get install -y -qq "${missing[@]}"
fi

[ -x "$venv/bin/python" ] || "$python" -m venv "$venv"
pip=("$venv/bin/python" -m pip --disable-pip-version-check -q)
if ! "$venv/bin/python" -c "import torch" 2>/dev/null; then
  echo "installing ${FETCH_TIDY_TORCH:-torch==2.13.0}"
  # shellcheck disable=SC2086  # the requirement may carry pip options such as --index-url
  "${pip[@]}" install ${FETCH_TIDY_TORCH:-torch==2.13.0}
fi
stamp="$venv/.fetch-tidy-installed"
want=$(cat pyproject.toml setup.py constraints.txt | sha256sum | cut -c1-16)
if [ ! -f "$stamp" ] || [ "$(cat "$stamp")" != "$want" ]; then
  echo "installing fetch-tidy and its dependencies into $venv"
  # constraints.txt pins the versions benchmarks/RESULTS.md was made with (FETCH_TIDY_CONSTRAINTS= to skip).
  constraints=${FETCH_TIDY_CONSTRAINTS-constraints.txt}
  "${pip[@]}" install ${constraints:+-c "$constraints"} -e ".[dev]"
  echo "$want" > "$stamp"
fi

export MUJOCO_GL=${MUJOCO_GL:-egl}
if [ "$job" = demo ]; then
  # Runs offline: without a YCB folder the env uses the compact copy of the objects shipped in the package.
  exec "$venv/bin/fetch-tidy" demo "$@"
fi
# The ray backend's tests need Ray, an optional extra that the package itself does not install.
if ! "$venv/bin/python" -c "import ray" 2>/dev/null; then
  echo "installing the ray extra for its tests"
  constraints=${FETCH_TIDY_CONSTRAINTS-constraints.txt}
  "${pip[@]}" install ${constraints:+-c "$constraints"} -e ".[ray]"
fi
exec "$venv/bin/python" -m pytest "$@"
