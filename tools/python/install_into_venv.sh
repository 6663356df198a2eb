#!/usr/bin/env bash
# Installs the carm Python package (this folder) into a virtual environment, with its
# pinned build tools (no build isolation: nothing is downloaded). Rebuilds only when the
# package's or the runtime's sources changed since the last install. tools/setup runs it.
#   tools/python/install_into_venv.sh VENV
set -euo pipefail
if [ $# -ne 1 ] || [ ! -x "$1/bin/pip" ]; then
  echo "usage: $0 VENV   (VENV/bin/pip must exist: tools/setup creates .venv)" >&2
  exit 2
fi
venv="$1"
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"
stamp="$venv/.carm-python-sources"
sources_hash="$(cd "$root" && sha256sum tools/python/pyproject.toml tools/python/CMakeLists.txt \
  tools/python/src/* tools/python/carm/*.py runtime/*.c runtime/*.h include/carm/*.h | sha256sum)"
if [ "$(cat "$stamp" 2>/dev/null)" = "$sources_hash" ] && "$venv/bin/python" -c "import carm" 2>/dev/null; then
  echo "setup: carm Python package up to date in $venv"
  exit 0
fi
echo "setup: building and installing the carm Python package into $venv"
"$venv/bin/pip" install -q --disable-pip-version-check --no-build-isolation "$here"
echo "$sources_hash" > "$stamp"
