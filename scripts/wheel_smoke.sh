#!/usr/bin/env bash
# What a user installs: build the sdist and the wheel (from the sdist), install the wheel,
# not editable, in a fresh venv, and run the tool from a folder outside the checkout.
set -euo pipefail
top=$(cd "$(dirname "$0")/.." && pwd)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
"$top/.venv/bin/python" -m build -q --no-isolation --outdir "$work/dist" "$top" >/dev/null
python3 -m venv "$work/venv"
"$work/venv/bin/pip" install --quiet --upgrade pip
"$work/venv/bin/pip" install --quiet "$work"/dist/*.whl
mkdir "$work/outside" && cd "$work/outside"
export PATH="$work/venv/bin:$PATH"
set -x
certify --version
certify example oscillators > o.toml
certify run o.toml --out o
certify check o/certificate.json
certify report o
python -c "import certify, sets, protocols, reports; print(certify.__file__)"
python -c "import certify, sys; sys.exit(0 if '$work/venv' in certify.__file__ else 'not the wheel')"
