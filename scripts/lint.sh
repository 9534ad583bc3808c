#!/usr/bin/env bash
# make lint (and make test): ruff's lint and format check on the whole tree, then mypy on the
# installed package's layout.
#
# mypy finds modules by folder, and the repository's folders core/ and service/ are installed as
# smoothpath.core and smoothpath.service (pyproject's package-dir): it checks a mirror of that
# layout made of symbolic links, build/typecheck/smoothpath (removed and made again each run).
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
PY=${PY:-.venv/bin/python}

"$PY" -m ruff check .
"$PY" -m ruff format --check .

mirror=build/typecheck
rm -rf "$mirror"
mkdir -p "$mirror/smoothpath"
for file in smoothpath/*.py; do ln -s "../../../$file" "$mirror/smoothpath/"; done
for pair in $(sed -n 's/^"smoothpath\.\([a-z_]*\)" *= *"\([a-z_]*\)"$/\1:\2/p' pyproject.toml); do
  ln -s "../../../${pair#*:}" "$mirror/smoothpath/${pair%%:*}"
done
(cd "$mirror" && "../../$PY" -m mypy --config-file ../../pyproject.toml --cache-dir ../mypy_cache -p smoothpath)
