#!/usr/bin/env bash
# Creates (or refreshes) the peers virtual environment `.venv-peers/` at the repository root with the
# pinned packages of tests/peers/requirements.txt. Idempotent: when the venv already holds exactly
# these requirements it returns at once.
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
venv="$root/.venv-peers"
req="$root/tests/peers/requirements.txt"
stamp="$venv/.requirements.sha256"
want=$(sha256sum "$req" | cut -d' ' -f1)
if [ -x "$venv/bin/python" ] && [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$want" ]; then
  echo "peers venv up to date: $venv"
  exit 0
fi
python3 -m venv "$venv"
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check --upgrade pip
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check -r "$req"
echo "$want" > "$stamp"
echo "peers venv ready: $venv"
